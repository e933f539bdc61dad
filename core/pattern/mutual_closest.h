#pragma once
// Mutually closest point pairs between two 2D point sets: (i, j) where j is the nearest of `b`
// to a_i and i the nearest of `a` to b_j. The pairs are one-to-one by construction, which is
// what a marker set for deformation transfer needs.

#include <utility>
#include <vector>

#include "core/pattern/pattern.h"

namespace tryon::pattern {

// Pairs (index into a, index into b) in increasing order of a.
std::vector<std::pair<int, int>> MutualClosestPairs(const Points2& a, const Points2& b);

}  // namespace tryon::pattern
