#pragma once
// A body's measurements read off by the tests' own tape (tests/independent_measures.h), at the
// places a MeasurementSet names: the set says WHERE (a girth ring's centre on this body, a
// landmark vertex), the test measures HOW MUCH with code of its own. So a bug in MeasureBody's
// plane cut, its patch, its convex hull or its averaging shows up as a disagreement, and a body
// that was never adapted reads as the template it is.

#include <cmath>
#include <map>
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

// A torso girth taken at an asked height (above the floor), as a tape laid horizontally there:
// the loop of the section round the ring's centre moved to that height, or, where no loop holds
// it (two legs near the crotch), the hull round every loop within 200 mm of that centre.
inline double TapeGirthAtHeight(const mesh::Positions& positions, const mesh::Triangles& faces,
                                const body::GirthInstance& girth, double height) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const body::EdgePoint& e : girth.ring) centre += e.Evaluate(positions);
  centre /= static_cast<double>(girth.ring.size());
  const double y = positions.col(1).minCoeff() + height;
  const std::vector<TapeLoop> loops = HorizontalSection(positions, faces, y);
  const Eigen::Vector2d around(centre.x(), centre.z());
  if (const double around_girth = GirthAround(loops, around); around_girth > 0) {
    return around_girth;
  }
  std::vector<const TapeLoop*> near;
  for (const TapeLoop& loop : loops) {
    if ((loop.centroid - around).norm() < 200.0) near.push_back(&loop);
  }
  return HullPerimeterOfLoops(near);
}

// Every given measurement as the test reads it (mm): girths by the tape (mean over the sides),
// stature as the highest minus the lowest vertex, other heights as the landmark's height above
// the lowest vertex, lengths as the straight distance, derived ones as the difference. -1 for a
// name the set does not have. With `asked`, a torso girth whose landmark height is asked there is
// taken at that height (where the adapter takes it, and ANSUR II).
inline double IndependentMeasure(const mesh::Positions& positions, const mesh::Triangles& faces,
                                 const body::MeasurementSet& set, const std::string& name,
                                 const body::MeasurementMap* asked = nullptr) {
  const int index = set.Find(name);
  if (index < 0) return -1;
  const body::MeasurementDefinition& d = set.definitions[index];
  if (asked != nullptr && d.kind == body::MeasurementKind::kGirth &&
      asked->count(d.height_measurement) != 0) {
    double sum = 0;
    for (const body::GirthInstance& g : d.girths) {
      sum += TapeGirthAtHeight(positions, faces, g, asked->at(d.height_measurement));
    }
    return sum / static_cast<double>(d.girths.size());
  }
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
