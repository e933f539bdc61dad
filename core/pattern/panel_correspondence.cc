#include "core/pattern/panel_correspondence.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "core/geometry/point_index.h"
#include "core/pattern/contour.h"
#include "core/pattern/mutual_closest.h"
#include "core/status_macros.h"

namespace tryon::pattern {
namespace {

double PanelArea(const Panel& panel, Eigen::Vector2d* centroid) {
  double area = 0.0;
  Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
  for (int f = 0; f < panel.num_faces(); ++f) {
    const Eigen::Vector2d a = panel.positions.row(panel.faces(f, 0)).transpose();
    const Eigen::Vector2d b = panel.positions.row(panel.faces(f, 1)).transpose();
    const Eigen::Vector2d c = panel.positions.row(panel.faces(f, 2)).transpose();
    const Eigen::Vector2d ab = b - a, ac = c - a;
    const double tri = 0.5 * std::abs(ab.x() * ac.y() - ab.y() * ac.x());
    area += tri;
    weighted += tri * (a + b + c) / 3.0;
  }
  if (centroid != nullptr) *centroid = area > 0 ? Eigen::Vector2d(weighted / area) : weighted;
  return area;
}

// Per-corner scale-free Laplacians and positions of `corners` (vertex ids on `loops`).
CornerSet MakeCornerSet(const Points2& positions, const std::vector<std::vector<int>>& loops,
                        const std::vector<std::vector<int>>& loop_corners, double neighbourhood,
                        std::vector<int>* corner_vertices) {
  CornerSet set;
  std::vector<Eigen::Vector2d> p, d;
  for (size_t l = 0; l < loops.size(); ++l) {
    if (loop_corners[l].empty()) continue;
    const Points2 laplacians = ContourLaplacians(positions, loops[l], neighbourhood);
    std::unordered_map<int, int> position_in_loop;
    for (size_t i = 0; i < loops[l].size(); ++i) position_in_loop.emplace(loops[l][i], i);
    for (int v : loop_corners[l]) {
      corner_vertices->push_back(v);
      p.push_back(positions.row(v).transpose());
      d.push_back(laplacians.row(position_in_loop[v]).transpose());
    }
  }
  set.positions.resize(static_cast<Eigen::Index>(p.size()), 2);
  set.laplacians.resize(static_cast<Eigen::Index>(d.size()), 2);
  for (size_t i = 0; i < p.size(); ++i) {
    set.positions.row(static_cast<Eigen::Index>(i)) = p[i].transpose();
    set.laplacians.row(static_cast<Eigen::Index>(i)) = d[i].transpose();
  }
  return set;
}

std::vector<int> UniqueVertices(const std::vector<std::vector<int>>& loops) {
  std::vector<int> out;
  for (const auto& loop : loops) out.insert(out.end(), loop.begin(), loop.end());
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

absl::Status ValidatePanel(const Panel& panel, const std::string& pattern_name) {
  auto fault = [&](const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat("pattern '", pattern_name, "': panel '", panel.label, "' ", what));
  };
  if (panel.num_vertices() < 3 || panel.num_faces() < 1) {
    return fault(absl::StrCat("is degenerate (", panel.num_vertices(), " vertices, ",
                              panel.num_faces(), " faces)"));
  }
  if (!panel.positions.allFinite()) return fault("has non-finite coordinates");
  if (panel.faces.minCoeff() < 0 || panel.faces.maxCoeff() >= panel.num_vertices()) {
    return fault("has a face index out of range");
  }
  const Eigen::RowVector2d extent =
      panel.positions.colwise().maxCoeff() - panel.positions.colwise().minCoeff();
  const double scale = std::max(1.0, panel.positions.cwiseAbs().maxCoeff());
  if (extent.minCoeff() <= 1e-12 * scale) {
    return fault(absl::StrCat("is degenerate (bounding box ", extent.x(), " x ", extent.y(), ")"));
  }
  if (PanelArea(panel, nullptr) <= 1e-18 * scale * scale) return fault("has zero area");
  return absl::OkStatus();
}

namespace {

// What the scale-and-translation alignment looks at in a panel.
struct Frame {
  Eigen::RowVector2d lo, hi, centroid;
  double area = 0;
};

Frame PanelFrame(const Panel& panel) {
  Frame f;
  f.lo = panel.positions.colwise().minCoeff();
  f.hi = panel.positions.colwise().maxCoeff();
  Eigen::Vector2d c;
  f.area = PanelArea(panel, &c);
  f.centroid = c.transpose();
  return f;
}

// Maps points of a panel with frame `from` into the frame `to`.
Points2 MapFrame(const Points2& p, const Frame& from, const Frame& to, PanelAlignment alignment) {
  const Eigen::RowVector2d ratio = (to.hi - to.lo).cwiseQuotient(from.hi - from.lo);
  switch (alignment) {
    case PanelAlignment::kBoundingBox:
      return ((p.rowwise() - from.lo).array().rowwise() * ratio.array()).matrix().rowwise() + to.lo;
    case PanelAlignment::kUniformBoundingBox: {
      const double s = std::sqrt(ratio.x() * ratio.y());
      return ((p.rowwise() - 0.5 * (from.lo + from.hi)) * s).rowwise() + 0.5 * (to.lo + to.hi);
    }
    case PanelAlignment::kAreaCentroid: {
      const double s = from.area > 0 ? std::sqrt(to.area / from.area) : 1.0;
      return ((p.rowwise() - from.centroid) * s).rowwise() + to.centroid;
    }
  }
  return p;
}

Points2 Gather(const Points2& p, const std::vector<int>& ids) {
  Points2 out(static_cast<Eigen::Index>(ids.size()), 2);
  for (size_t i = 0; i < ids.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = p.row(ids[i]);
  return out;
}

// Step 1 given both contours (vertex ids). The search rotates and scores only the source
// contour: a flat panel's bounding box is its contour's, and the centroid turns with it.
Points2 AlignWithRotation(const Panel& source, const Panel& target,
                          const std::vector<int>& source_contour,
                          const std::vector<int>& target_contour, const PanelMatchOptions& options,
                          double* rotation_degrees) {
  *rotation_degrees = 0.0;
  const Frame from = PanelFrame(source), to = PanelFrame(target);
  const double step = options.rotation_step_degrees;
  if (!(options.max_rotation_degrees > 0) || !(step > 0) || source_contour.empty() ||
      target_contour.empty()) {
    return MapFrame(source.positions, from, to, options.alignment);
  }
  // At most ~500 contour points each score the angles: plenty to rank them.
  auto subsample = [](const std::vector<int>& ids) {
    const size_t stride = std::max<size_t>(1, ids.size() / 500);
    std::vector<int> out;
    for (size_t i = 0; i < ids.size(); i += stride) out.push_back(ids[i]);
    return out;
  };
  const Points2 target_points = Gather(target.positions, subsample(target_contour));
  const Points2 source_points = Gather(source.positions, subsample(source_contour));
  const geometry::PointIndex<2> target_index(target_points);
  const Eigen::RowVector2d centre = 0.5 * (from.lo + from.hi);
  auto rotate = [&](const Points2& p, double degrees) {
    const double a = degrees * std::acos(-1.0) / 180.0;
    Eigen::Matrix2d r;
    r << std::cos(a), std::sin(a), -std::sin(a), std::cos(a);  // row-vector form of R(a)
    return Points2(((p.rowwise() - centre) * r).rowwise() + centre);
  };
  // Symmetric mean closest-point distance between the aligned source contour and the target's.
  auto score = [&](double degrees) {
    const Points2 turned = rotate(source_points, degrees);
    Frame f = from;
    f.lo = turned.colwise().minCoeff();
    f.hi = turned.colwise().maxCoeff();
    f.centroid = rotate(from.centroid, degrees);
    const Points2 aligned = MapFrame(turned, f, to, options.alignment);
    const geometry::PointIndex<2> source_index(aligned);
    double sum = 0.0, sq = 0.0;
    for (Eigen::Index i = 0; i < aligned.rows(); ++i) {
      target_index.Nearest(Eigen::Vector2d(aligned.row(i)), &sq);
      sum += std::sqrt(sq) / static_cast<double>(aligned.rows());
    }
    for (Eigen::Index i = 0; i < target_points.rows(); ++i) {
      source_index.Nearest(Eigen::Vector2d(target_points.row(i)), &sq);
      sum += std::sqrt(sq) / static_cast<double>(target_points.rows());
    }
    return sum;
  };
  // Coarse to fine: every 5 steps over the whole range, then single steps around the best.
  double best_score = score(0.0);
  const int steps = static_cast<int>(std::floor(options.max_rotation_degrees / step + 1e-9));
  const int coarse = std::max(1, std::min(5, steps));
  auto try_step = [&](int k) {
    if (k == 0 || std::abs(k) > steps) return;
    const double candidate = score(k * step);
    if (candidate < best_score - 1e-12) best_score = candidate, *rotation_degrees = k * step;
  };
  for (int k = coarse; k <= steps; k += coarse) try_step(k), try_step(-k);
  const int centre_step = static_cast<int>(std::lround(*rotation_degrees / step));
  for (int k = 1; k < coarse; ++k) try_step(centre_step + k), try_step(centre_step - k);
  Panel turned = source;
  turned.positions = rotate(source.positions, *rotation_degrees);
  return MapFrame(turned.positions, PanelFrame(turned), to, options.alignment);
}

}  // namespace

Points2 AlignPanel(const Panel& source, const Panel& target, PanelAlignment alignment) {
  return MapFrame(source.positions, PanelFrame(source), PanelFrame(target), alignment);
}

Points2 AlignPanelWithRotation(const Panel& source, const Panel& target,
                               const PanelMatchOptions& options, double* rotation_degrees) {
  double degrees = 0.0;
  Points2 out = AlignWithRotation(
      source, target, UniqueVertices(BoundaryLoops(source.positions, source.faces)),
      UniqueVertices(BoundaryLoops(target.positions, target.faces)), options, &degrees);
  if (rotation_degrees != nullptr) *rotation_degrees = degrees;
  return out;
}

absl::StatusOr<PanelMatch> MatchPanels(const Panel& source, const Panel& target,
                                       const PanelMatchOptions& options,
                                       const util::CancelToken& cancel) {
  RETURN_IF_ERROR(ValidatePanel(source, "source"));
  RETURN_IF_ERROR(ValidatePanel(target, "target"));
  PanelMatch match;
  using Clock = std::chrono::steady_clock;
  Clock::time_point mark = Clock::now();
  auto lap = [&mark](double* seconds) {
    const Clock::time_point now = Clock::now();
    *seconds += std::chrono::duration<double>(now - mark).count();
    mark = now;
  };
  // Contours (loop order does not depend on the alignment: it scales all areas alike).
  const std::vector<std::vector<int>> source_loops = BoundaryLoops(source.positions, source.faces);
  const std::vector<std::vector<int>> target_loops = BoundaryLoops(target.positions, target.faces);
  if (source_loops.empty() || target_loops.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("panel '", source.label, "' / '", target.label, "': a panel has no boundary"));
  }
  const std::vector<int> source_contour = UniqueVertices(source_loops);
  const std::vector<int> target_contour = UniqueVertices(target_loops);
  match.aligned_source = AlignWithRotation(source, target, source_contour, target_contour, options,
                                           &match.rotation_degrees);
  const Points2& s = match.aligned_source;
  const Points2& t = target.positions;
  lap(&match.seconds.align);

  // Corners.
  auto corners_of = [&](const Points2& p, const std::vector<std::vector<int>>& loops) {
    std::vector<std::vector<int>> out;
    for (const auto& loop : loops) out.push_back(DetectCorners(p, loop, options.corners));
    return out;
  };
  // Corners in each panel's own frame (angles as cut; the alignment's per-axis scale would
  // change them), their Laplacians in the common frame where they are compared.
  const CornerSet source_set =
      MakeCornerSet(s, source_loops, corners_of(source.positions, source_loops),
                    options.corners.neighbourhood, &match.source_corners);
  const CornerSet target_set = MakeCornerSet(t, target_loops, corners_of(t, target_loops),
                                             options.corners.neighbourhood, &match.target_corners);
  const double diagonal = (t.colwise().maxCoeff() - t.colwise().minCoeff()).norm();
  for (const auto& [i, j] :
       MatchCorners(source_set, target_set, diagonal, options.corner_matching)) {
    match.corner_pairs.emplace_back(match.source_corners[i], match.target_corners[j]);
  }
  lap(&match.seconds.corners);
  RETURN_IF_ERROR(cancel.Check());

  // Contour deformation onto the matched corners, then contour pairs.
  std::unordered_map<int, int> local;
  for (size_t i = 0; i < source_contour.size(); ++i) local.emplace(source_contour[i], i);
  Points2 contour_rest(static_cast<Eigen::Index>(source_contour.size()), 2);
  for (size_t i = 0; i < source_contour.size(); ++i) {
    contour_rest.row(static_cast<Eigen::Index>(i)) = s.row(source_contour[i]);
  }
  Points2 contour_deformed = contour_rest;
  if (!match.corner_pairs.empty()) {
    std::vector<std::vector<int>> local_loops = source_loops;
    for (auto& loop : local_loops) {
      for (int& v : loop) v = local[v];
    }
    std::vector<int> constrained;
    Points2 targets(static_cast<Eigen::Index>(match.corner_pairs.size()), 2);
    for (size_t k = 0; k < match.corner_pairs.size(); ++k) {
      constrained.push_back(local[match.corner_pairs[k].first]);
      targets.row(static_cast<Eigen::Index>(k)) = t.row(match.corner_pairs[k].second);
    }
    ASSIGN_OR_RETURN(
        contour_deformed,
        DeformLaplacian2d(contour_rest,
                          LoopGraph(static_cast<int>(source_contour.size()), local_loops),
                          constrained, targets, options.contour_deformation));
  }
  Points2 target_contour_points(static_cast<Eigen::Index>(target_contour.size()), 2);
  for (size_t i = 0; i < target_contour.size(); ++i) {
    target_contour_points.row(static_cast<Eigen::Index>(i)) = t.row(target_contour[i]);
  }
  std::unordered_set<int> used_source, used_target;
  match.contour_pairs = match.corner_pairs;
  for (const auto& [a, b] : match.corner_pairs) used_source.insert(a), used_target.insert(b);
  for (const auto& [i, j] : MutualClosestPairs(contour_deformed, target_contour_points)) {
    const int a = source_contour[i], b = target_contour[j];
    if (used_source.count(a) || used_target.count(b)) continue;
    used_source.insert(a);
    used_target.insert(b);
    match.contour_pairs.emplace_back(a, b);
  }
  lap(&match.seconds.contour);
  RETURN_IF_ERROR(cancel.Check());

  // Whole-panel deformation with the contour pairs as constraints, then the dense pairs.
  std::vector<int> constrained;
  Points2 targets(static_cast<Eigen::Index>(match.contour_pairs.size()), 2);
  for (size_t k = 0; k < match.contour_pairs.size(); ++k) {
    constrained.push_back(match.contour_pairs[k].first);
    targets.row(static_cast<Eigen::Index>(k)) = t.row(match.contour_pairs[k].second);
  }
  ASSIGN_OR_RETURN(match.deformed_source,
                   DeformLaplacian2d(s, MeshGraph(source.num_vertices(), source.faces), constrained,
                                     targets, options.panel_deformation));
  lap(&match.seconds.panel_deform);
  RETURN_IF_ERROR(cancel.Check());
  if (!options.border_to_border) {
    match.vertex_pairs = MutualClosestPairs(match.deformed_source, t);
    lap(&match.seconds.dense);
    return match;
  }
  // Border vertices pair among border vertices, interior among interior.
  auto split = [](const Points2& p, const std::vector<int>& border, std::vector<int>* interior) {
    std::vector<bool> on_border(p.rows(), false);
    for (int v : border) on_border[v] = true;
    for (int v = 0; v < static_cast<int>(p.rows()); ++v) {
      if (!on_border[v]) interior->push_back(v);
    }
  };
  auto gather = [](const Points2& p, const std::vector<int>& ids) {
    Points2 out(static_cast<Eigen::Index>(ids.size()), 2);
    for (size_t i = 0; i < ids.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = p.row(ids[i]);
    return out;
  };
  std::vector<int> source_interior, target_interior;
  split(match.deformed_source, source_contour, &source_interior);
  split(t, target_contour, &target_interior);
  for (const auto& [i, j] :
       MutualClosestPairs(gather(match.deformed_source, source_contour), target_contour_points)) {
    match.vertex_pairs.emplace_back(source_contour[i], target_contour[j]);
  }
  for (const auto& [i, j] : MutualClosestPairs(gather(match.deformed_source, source_interior),
                                               gather(t, target_interior))) {
    match.vertex_pairs.emplace_back(source_interior[i], target_interior[j]);
  }
  std::sort(match.vertex_pairs.begin(), match.vertex_pairs.end());
  lap(&match.seconds.dense);
  return match;
}

}  // namespace tryon::pattern
