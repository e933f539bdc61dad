#include "core/pattern/synthetic_pose.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/geometry/mesh_normals.h"

namespace tryon::pattern {
namespace {

enum class Part { kOther, kTorso, kLeftSleeve, kRightSleeve };

// A panel's width coordinate: UV layouts rotate panels freely, so "across the panel" is the UV
// direction along which the draped 3D x grows (a least-squares fit x ~ a u + b v + c over the
// panel's vertices), normalised to [0, 1] over the panel.
struct PanelWidth {
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();  // of the fit
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  Eigen::Vector2d direction = Eigen::Vector2d::UnitX();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  void AddFit(const Eigen::Vector2d& uv, double x) {
    const Eigen::Vector3d row(uv.x(), uv.y(), 1.0);
    normal += row * row.transpose();
    rhs += row * x;
  }
  void Solve() {
    const Eigen::Vector3d abc = normal.ldlt().solve(rhs);
    if (abc.head<2>().norm() > 0) direction = abc.head<2>().normalized();
  }
  void AddRange(const Eigen::Vector2d& uv) {
    lo = std::min(lo, uv.dot(direction));
    hi = std::max(hi, uv.dot(direction));
  }
  double Normalise(const Eigen::Vector2d& uv) const {
    return (uv.dot(direction) - lo) / std::max(1e-12, hi - lo);
  }
  double width() const { return hi - lo; }
};

double Radians(double degrees) { return degrees * std::numbers::pi / 180.0; }

}  // namespace

absl::StatusOr<mesh::Positions> SyntheticGarmentPose(const mesh::TriMesh& g,
                                                     const SyntheticPoseOptions& options) {
  if (!g.has_uvs() || !g.has_face_labels()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", g.name, "': a synthetic pose needs UVs and face labels"));
  }
  const int nv = g.num_vertices(), nf = g.num_faces(), nl = static_cast<int>(g.label_names.size());

  // Per label: its part (sleeve sides from the centroid's x).
  std::vector<Eigen::Vector3d> label_sum(nl, Eigen::Vector3d::Zero());
  std::vector<int> label_count(nl, 0);
  for (int f = 0; f < nf; ++f) {
    const int l = g.face_labels[f];
    if (l < 0 || l >= nl) continue;
    for (int k = 0; k < 3; ++k) label_sum[l] += g.positions.row(g.faces(f, k)).transpose();
    label_count[l] += 3;
  }
  std::vector<Part> part(nl, Part::kOther);
  for (int l = 0; l < nl; ++l) {
    const std::string& name = g.label_names[l];
    if (absl::StrContains(name, "sleeve")) {
      const double x = label_count[l] > 0 ? label_sum[l].x() / label_count[l] : 0.0;
      part[l] = x >= 0 ? Part::kLeftSleeve : Part::kRightSleeve;
    } else if (absl::StrContains(name, "front") || absl::StrContains(name, "back")) {
      part[l] = Part::kTorso;
    }
  }

  // Per vertex: a label (its first face's), and a UV (its first wedge's).
  std::vector<int> vertex_label(nv, -1), vertex_uv(nv, -1);
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = g.faces(f, k);
      if (vertex_label[v] < 0) {
        vertex_label[v] = g.face_labels[f];
        vertex_uv[v] = g.uv_faces(f, k);
      }
    }
  }
  auto part_of = [&](int v) {
    const int l = vertex_label[v];
    return l < 0 || l >= nl ? Part::kOther : part[l];
  };

  // Normalisations: torso height, each sleeve's |x| range, each panel's UV box.
  double torso_lo = std::numeric_limits<double>::infinity(), torso_hi = -torso_lo;
  double x_root[2] = {torso_lo, torso_lo}, x_tip[2] = {0, 0};
  Eigen::Vector2d torso_axis = Eigen::Vector2d::Zero();  // (x, z) of the twist axis
  int torso_n = 0;
  std::vector<PanelWidth> panel_width(nl);
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d p = g.positions.row(v).transpose();
    const Part pv = part_of(v);
    if (pv == Part::kTorso) {
      torso_lo = std::min(torso_lo, p.y());
      torso_hi = std::max(torso_hi, p.y());
      torso_axis += Eigen::Vector2d(p.x(), p.z());
      ++torso_n;
    } else if (pv == Part::kLeftSleeve || pv == Part::kRightSleeve) {
      const int side = pv == Part::kLeftSleeve ? 0 : 1;
      x_root[side] = std::min(x_root[side], std::abs(p.x()));
      x_tip[side] = std::max(x_tip[side], std::abs(p.x()));
    }
    if (vertex_label[v] >= 0 && vertex_label[v] < nl && vertex_uv[v] >= 0) {
      panel_width[vertex_label[v]].AddFit(g.uvs.row(vertex_uv[v]).transpose(), p.x());
    }
  }
  for (PanelWidth& w : panel_width) w.Solve();
  for (int v = 0; v < nv; ++v) {
    if (vertex_label[v] >= 0 && vertex_label[v] < nl && vertex_uv[v] >= 0) {
      panel_width[vertex_label[v]].AddRange(g.uvs.row(vertex_uv[v]).transpose());
    }
  }
  if (torso_n == 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", g.name, "': a synthetic pose needs a torso panel (a label with front or back)"));
  }
  torso_axis /= torso_n;
  // Each sleeve's pivot: the mean of its vertices near the root (the first 10% of its length).
  Eigen::Vector3d pivot[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  int pivot_n[2] = {0, 0};
  for (int v = 0; v < nv; ++v) {
    const Part pv = part_of(v);
    if (pv != Part::kLeftSleeve && pv != Part::kRightSleeve) continue;
    const int side = pv == Part::kLeftSleeve ? 0 : 1;
    const double s =
        (std::abs(g.positions(v, 0)) - x_root[side]) / std::max(1e-12, x_tip[side] - x_root[side]);
    if (s < 0.1) {
      pivot[side] += g.positions.row(v).transpose();
      ++pivot_n[side];
    }
  }
  for (int side = 0; side < 2; ++side) {
    if (pivot_n[side] > 0) pivot[side] /= pivot_n[side];
  }

  const mesh::Positions normals = geometry::VertexNormals(g.positions, g.faces);  // for the folds
  mesh::Positions out = g.positions;
  const Eigen::Vector3d axis_point(torso_axis.x(), 0, torso_axis.y());
  for (int v = 0; v < nv; ++v) {
    Eigen::Vector3d p = g.positions.row(v).transpose();
    const Part pv = part_of(v);
    // Folds down the torso panels (and along the sleeves when asked), varying across the
    // panel's width only (see the header) and zero at its side seams.
    const bool torso_folds =
        pv == Part::kTorso &&
        (options.wrinkle_label.empty() ||
         absl::StrContains(g.label_names[vertex_label[v]], options.wrinkle_label));
    const bool sleeve_folds = (pv == Part::kLeftSleeve || pv == Part::kRightSleeve) &&
                              options.sleeve_wrinkle_amplitude != 0;
    if ((torso_folds || sleeve_folds) && vertex_uv[v] >= 0 && normals.row(v).squaredNorm() > 0) {
      const PanelWidth& width = panel_width[vertex_label[v]];
      const double u = width.Normalise(g.uvs.row(vertex_uv[v]).transpose());
      const double share =
          torso_folds ? options.wrinkle_amplitude : options.sleeve_wrinkle_amplitude;
      const double folds = torso_folds ? options.wrinkle_folds : options.sleeve_wrinkle_folds;
      const double fold = share * width.width() * std::sin(2 * std::numbers::pi * folds * u) *
                          std::sin(std::numbers::pi * u);
      p += fold * normals.row(v).transpose();
    }
    // Sleeves bend down about the shoulder pivot, around the front axis (+Z).
    if (pv == Part::kLeftSleeve || pv == Part::kRightSleeve) {
      const int side = pv == Part::kLeftSleeve ? 0 : 1;
      const double s = std::clamp(
          (std::abs(p.x()) - x_root[side]) / std::max(1e-12, x_tip[side] - x_root[side]), 0.0, 1.0);
      const double e = std::min(1.0, s / std::max(1e-6, options.sleeve_bend_span));
      const double ease = e * e * (3 - 2 * e);
      const double angle = Radians(options.sleeve_bend_degrees) * ease * (side == 0 ? -1 : 1);
      p = pivot[side] + Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()) * (p - pivot[side]);
    }
    // Optional twist about the torso's vertical axis, most at the hem; then the rigid turn.
    const double t =
        std::clamp((g.positions(v, 1) - torso_lo) / std::max(1e-12, torso_hi - torso_lo), 0.0, 1.0);
    const double twist = Radians(options.torso_twist_degrees) * (1 - t) * (1 - t);
    p = axis_point + Eigen::AngleAxisd(twist, Eigen::Vector3d::UnitY()) * (p - axis_point);
    // The turn is about the world's vertical axis, so that it is the same rigid motion on every
    // garment (about each garment's own axis it would differ by a translation).
    p = Eigen::AngleAxisd(Radians(options.turn_degrees), Eigen::Vector3d::UnitY()) * p;
    out.row(v) = p.transpose();
  }
  return out;
}

}  // namespace tryon::pattern
