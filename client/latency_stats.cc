#include "client/latency_stats.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace tryon::client {

double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  const double rank = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(sorted.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double t = rank - static_cast<double>(lo);
  return sorted[lo] + t * (sorted[hi] - sorted[lo]);
}

LatencySummary Summarize(std::vector<double> values) {
  LatencySummary s;
  s.count = values.size();
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.fastest = values.front();
  s.slowest = values.back();
  s.average = std::accumulate(values.begin(), values.end(), 0.0) / static_cast<double>(s.count);
  for (double p : {10.0, 25.0, 50.0, 75.0, 90.0, 95.0, 99.0}) {
    s.percentiles.emplace_back(p, Percentile(values, p));
  }
  return s;
}

}  // namespace tryon::client
