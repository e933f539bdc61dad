#include "client/demo_meshes.h"

#include <algorithm>
#include <cmath>

#include "core/geometry/primitives.h"

namespace tryon::client {
namespace {

constexpr double kPi = 3.14159265358979323846;

double SmoothStep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Bends everything above the elbow (half the length) by up to 70 degrees about the Z axis
// through the elbow, smoothly over the upper half.
mesh::Positions Bend(const mesh::Positions& p, double length) {
  const double elbow = 0.5 * length;
  mesh::Positions out = p;
  for (int i = 0; i < p.rows(); ++i) {
    const double y = p(i, 1);
    if (y <= elbow) continue;
    const double angle = (70.0 * kPi / 180.0) * SmoothStep((y - elbow) / (0.5 * length));
    const double c = std::cos(angle), s = std::sin(angle);
    const double dx = p(i, 0), dy = y - elbow;
    out(i, 0) = c * dx - s * dy;
    out(i, 1) = elbow + s * dx + c * dy;
  }
  return out;
}

// Radial folds around the elbow on the inside of the bend (-X side), as a sculptor would add.
mesh::Positions AddWrinkles(const mesh::Positions& p, double radius, double length) {
  mesh::Positions out = p;
  const double elbow = 0.5 * length;
  for (int i = 0; i < p.rows(); ++i) {
    const double x = p(i, 0), y = p(i, 1), z = p(i, 2);
    const double r = std::hypot(x, z);
    if (r <= 0) continue;
    const double inside = std::max(0.0, -x / r);  // 1 on the inside of the bend
    const double band = std::exp(-std::pow((y - elbow) / (0.12 * length), 2));
    const double fold = 0.08 * radius * std::sin(2 * kPi * y / (0.04 * length));
    const double scale = 1 + inside * band * fold / r;
    out(i, 0) = x * scale;
    out(i, 2) = z * scale;
  }
  return out;
}

// A sleeve is one sewing-pattern panel: one label for all faces (MakeTube's front/back halves
// would make the pattern mode pair half-panels).
void OnePanel(mesh::TriMesh& m) {
  m.label_names = {"sleeve"};
  m.face_labels.assign(m.num_faces(), 0);
}

}  // namespace

DemoMeshes MakeDemoMeshes(int around, int along) {
  DemoMeshes d;
  const double length = 600, radius = 55;
  d.source_reference = geometry::MakeTube(around, along, radius, length);
  d.source_reference.name = "source_reference";
  d.source_reference.metadata["units"] = "mm";
  OnePanel(d.source_reference);
  d.source_deformed = d.source_reference;
  d.source_deformed.name = "source_deformed";
  d.source_deformed.positions =
      Bend(AddWrinkles(d.source_reference.positions, radius, length), length);
  d.source_deformed.normals.resize(0, 3);
  // A larger size graded from the same mesh: 20% wider, 10% longer.
  d.target = geometry::MakeTube(around, along, 1.2 * radius, 1.1 * length);
  d.target.name = "target";
  d.target.metadata["units"] = "mm";
  OnePanel(d.target);
  d.target_bent = d.target;
  d.target_bent.name = "target_bent";
  d.target_bent.positions = Bend(d.target.positions, 1.1 * length);
  d.target_bent.normals.resize(0, 3);
  d.other_target = geometry::MakeTube(std::max(3, around * 3 / 4 + 1),
                                      std::max(1, along * 3 / 4 + 1), 1.2 * radius, 1.1 * length);
  d.other_target.name = "other_target";
  d.other_target.metadata["units"] = "mm";
  OnePanel(d.other_target);
  d.other_target_bent = d.other_target;
  d.other_target_bent.name = "other_target_bent";
  d.other_target_bent.positions = Bend(d.other_target.positions, 1.1 * length);
  d.other_target_bent.normals.resize(0, 3);
  return d;
}

}  // namespace tryon::client
