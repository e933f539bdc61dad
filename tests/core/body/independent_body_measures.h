#pragma once
// A body's measurements read off by the tests' own tape (tests/independent_measures.h), at the
// places a MeasurementSet names: the set says WHERE (a girth ring's centre on this body, a
// landmark vertex), the test measures HOW MUCH with code of its own. So a bug in MeasureBody's
// plane cut, its patch, its convex hull or its averaging shows up as a disagreement, and a body
// that was never adapted reads as the template it is.

#include <cmath>
#include <string>
#include <vector>

#include "core/body/measurements.h"
#include "tests/independent_measures.h"

namespace tryon::testing {

// One girth instance: the loop round the ring's centre on `positions`, horizontally for the
// torso girths and in the least-squares plane of the ring's points for the limbs and the neck.
inline double TapeGirthInstance(const mesh::Positions& positions, const mesh::Triangles& faces,
                                const body::GirthInstance& girth) {
  std::vector<Eigen::Vector3d> ring;
  for (const body::EdgePoint& e : girth.ring) ring.push_back(e.Evaluate(positions));
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : ring) centre += p;
  centre /= static_cast<double>(ring.size());
  const Eigen::Vector3d normal =
      girth.horizontal ? Eigen::Vector3d::UnitY() : LeastSquaresPlaneNormal(ring);
  return TapeAt(positions, faces, centre, normal);
}

// Every given measurement as the test reads it (mm): girths by the tape (mean over the sides),
// stature as the highest minus the lowest vertex, other heights as the landmark's height above
// the lowest vertex, lengths as the straight distance, derived ones as the difference. -1 for a
// name the set does not have.
inline double IndependentMeasure(const mesh::Positions& positions, const mesh::Triangles& faces,
                                 const body::MeasurementSet& set, const std::string& name) {
  const int index = set.Find(name);
  if (index < 0) return -1;
  const body::MeasurementDefinition& d = set.definitions[index];
  const double floor = positions.col(1).minCoeff();
  double sum = 0;
  int count = 0;
  switch (d.kind) {
    case body::MeasurementKind::kGirth:
      for (const body::GirthInstance& g : d.girths) sum += TapeGirthInstance(positions, faces, g);
      count = static_cast<int>(d.girths.size());
      break;
    case body::MeasurementKind::kHeight:
      if (name == "stature") return positions.col(1).maxCoeff() - floor;
      for (const body::LengthInstance& l : d.lengths) sum += l.from.Evaluate(positions).y() - floor;
      count = static_cast<int>(d.lengths.size());
      break;
    case body::MeasurementKind::kLength:
      for (const body::LengthInstance& l : d.lengths) {
        sum += (l.to.Evaluate(positions) - l.from.Evaluate(positions)).norm();
      }
      count = static_cast<int>(d.lengths.size());
      break;
    case body::MeasurementKind::kDerived:
      return IndependentMeasure(positions, faces, set, d.minuend) -
             IndependentMeasure(positions, faces, set, d.subtrahend);
  }
  return count > 0 ? sum / count : -1;
}

}  // namespace tryon::testing
