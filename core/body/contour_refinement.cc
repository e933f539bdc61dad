#include "core/body/contour_refinement.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Extent of a set of points along x and z.
struct Extent {
  double x0 = kInf, x1 = -kInf, z0 = kInf, z1 = -kInf;
  bool empty() const { return x0 > x1; }
  void Add(const Eigen::Vector3d& p) {
    x0 = std::min(x0, p.x());
    x1 = std::max(x1, p.x());
    z0 = std::min(z0, p.z());
    z1 = std::max(z1, p.z());
  }
  double width() const { return x1 - x0; }
  double depth() const { return z1 - z0; }
  double center_x() const { return 0.5 * (x0 + x1); }
};

// A horizontal section of the shown triangles: the whole (the union the camera sees) and, at
// leg heights, each leg (x above / below the crotch's).
struct Section {
  Extent all, left, right;
  bool legs = false;
};

Section Cut(const mesh::Positions& p, const mesh::Triangles& faces,
            const std::vector<uint8_t>& shown, double y, bool legs, double split_x) {
  Section s;
  s.legs = legs;
  auto add = [&](const Eigen::Vector3d& q) {
    s.all.Add(q);
    if (legs) (q.x() >= split_x ? s.left : s.right).Add(q);
  };
  for (int f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (!shown[a] || !shown[b] || !shown[c]) continue;
    const int v[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p0 = p.row(v[k]).transpose(), p1 = p.row(v[(k + 1) % 3]).transpose();
      const double d0 = p0.y() - y, d1 = p1.y() - y;
      if (d0 == 0.0) add(p0);
      if ((d0 < 0.0 && d1 > 0.0) || (d0 > 0.0 && d1 < 0.0)) add(p0 + (d0 / (d0 - d1)) * (p1 - p0));
    }
  }
  return s;
}

std::string LevelLabel(const SilhouetteLevel& level) {
  return level.name.empty()
             ? absl::StrCat("silhouette level at ", level.height, " mm")
             : absl::StrCat("silhouette level '", level.name, "' (at ", level.height, " mm)");
}

struct Frame {
  double floor = 0.0;
  double height = 0.0;
  double crotch = -kInf;  // above the floor
  double split_x = 0.0;
};

Frame FrameOf(const mesh::Positions& p, const SilhouetteRegion& region) {
  Frame f;
  f.floor = p.col(1).minCoeff();
  f.height = p.col(1).maxCoeff() - f.floor;
  if (region.crotch_vertex >= 0) {
    f.crotch = p(region.crotch_vertex, 1) - f.floor;
    f.split_x = p(region.crotch_vertex, 0);
  }
  return f;
}

absl::Status CheckRegion(const SilhouetteRegion& region, int num_vertices,
                         const mesh::Triangles& faces) {
  if (static_cast<int>(region.shown.size()) != num_vertices ||
      region.crotch_vertex >= num_vertices ||
      (faces.size() > 0 && (faces.minCoeff() < 0 || faces.maxCoeff() >= num_vertices))) {
    return absl::InvalidArgumentError(absl::StrCat(
        "silhouette: the region (", region.shown.size(), " vertices, crotch ", region.crotch_vertex,
        ") or the faces do not fit a body of ", num_vertices, " vertices"));
  }
  return absl::OkStatus();
}

SilhouetteWidth WidthOf(const Section& s, double height) {
  return {height, s.all.width(), s.all.depth(), s.legs};
}

}  // namespace

absl::StatusOr<std::vector<SilhouetteWidth>> MeasureSilhouette(const mesh::Positions& positions,
                                                               const mesh::Triangles& faces,
                                                               const SilhouetteRegion& region,
                                                               const std::vector<double>& heights) {
  const int n = static_cast<int>(positions.rows());
  RETURN_IF_ERROR(CheckRegion(region, n, faces));
  if (n == 0) return absl::InvalidArgumentError("silhouette: the body has no vertices");
  const Frame frame = FrameOf(positions, region);
  std::vector<SilhouetteWidth> widths;
  for (double h : heights) {
    if (!std::isfinite(h)) {
      return absl::InvalidArgumentError(absl::StrCat("silhouette: height ", h, " is not finite"));
    }
    const Section s =
        Cut(positions, faces, region.shown, frame.floor + h, h < frame.crotch, frame.split_x);
    if (s.all.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("silhouette: the plane ", h,
                                                     " mm above the floor misses the body (height ",
                                                     frame.height, " mm)"));
    }
    widths.push_back(WidthOf(s, h));
  }
  return widths;
}

absl::StatusOr<ContourRefiner> ContourRefiner::Create(
    std::shared_ptr<const RingConstrainedLaplacian> system, const mesh::Triangles& faces,
    SilhouetteRegion region, const ContourRefinementOptions& options) {
  if (system == nullptr) return absl::InvalidArgumentError("contour refiner: no system");
  const int n = system->num_vertices();
  RETURN_IF_ERROR(CheckRegion(region, n, faces));
  if (options.max_iterations < 1 || !(options.tolerance > 0.0) || !(options.fade >= 0.0) ||
      !(options.min_ratio > 0.0) || !(options.max_ratio > options.min_ratio) ||
      !(options.min_separation > 0.0) || options.smoothing_passes < 0) {
    return absl::InvalidArgumentError("contour refiner: bad options");
  }
  ContourRefiner refiner;
  refiner.system_ = std::move(system);
  refiner.faces_ = faces;
  refiner.region_ = std::move(region);
  refiner.options_ = options;
  // The region's weight, smoothed like the adapter's girth maps so the scale blends into the
  // armpits instead of stopping at the part border.
  std::vector<double> w(n), next(n);
  for (int v = 0; v < n; ++v) w[v] = refiner.region_.shown[v] ? 1.0 : 0.0;
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, faces);
  for (int pass = 0; pass < options.smoothing_passes; ++pass) {
    for (int v = 0; v < n; ++v) {
      const int degree = adjacency.degree(v);
      double sum = 0.0;
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        sum += w[adjacency.neighbors[i]];
      }
      next[v] = degree == 0 ? w[v] : 0.5 * w[v] + 0.5 * sum / degree;
    }
    std::swap(w, next);
  }
  refiner.weight_ = std::move(w);
  return refiner;
}

absl::StatusOr<ContourRefinement> ContourRefiner::Refine(const mesh::Positions& body,
                                                         std::vector<SilhouetteLevel> levels,
                                                         const util::CancelToken& cancel) const {
  const int n = system_->num_vertices();
  if (body.rows() != n || !body.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("contour refinement: the body must have ", n,
                                                   " finite vertices, got ", body.rows()));
  }
  ContourRefinement result;
  result.positions = body;
  if (levels.empty()) return result;
  const Frame frame = FrameOf(body, region_);

  // --- Validation.
  for (const SilhouetteLevel& level : levels) {
    if (!std::isfinite(level.front_width) || !std::isfinite(level.side_width) ||
        level.front_width <= 0.0 || level.side_width <= 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(LevelLabel(level), ": the widths must be positive mm, got front ",
                       level.front_width, ", side ", level.side_width));
    }
    if (!std::isfinite(level.height) || level.height <= 0.0 || level.height >= frame.height) {
      return absl::InvalidArgumentError(
          absl::StrCat(LevelLabel(level), ": the height must lie on the body, within (0, ",
                       frame.height, ") mm above the floor"));
    }
  }
  std::stable_sort(levels.begin(), levels.end(),
                   [](const auto& a, const auto& b) { return a.height < b.height; });
  const double separation = options_.min_separation * frame.height;
  for (size_t i = 1; i < levels.size(); ++i) {
    if (levels[i].height - levels[i - 1].height < separation) {
      return absl::InvalidArgumentError(absl::StrCat(LevelLabel(levels[i - 1]), " and ",
                                                     LevelLabel(levels[i]), " are closer than ",
                                                     separation, " mm: give one width per height"));
    }
  }
  const int num_levels = static_cast<int>(levels.size());
  std::vector<double> heights(num_levels);
  for (int i = 0; i < num_levels; ++i) heights[i] = levels[i].height;
  auto cut = [&](const mesh::Positions& p, int i) {
    return Cut(p, faces_, region_.shown, frame.floor + heights[i], heights[i] < frame.crotch,
               frame.split_x);
  };

  // --- The input body's sections, the first scales and the widths' derivatives in them.
  std::vector<double> sx(num_levels), sz(num_levels), dx(num_levels), dz(num_levels);
  // Centres the levels scale about: the section's (x, z) box centre, or at leg levels each
  // leg's (columns: x, z of the left leg; x, z of the right leg).
  Eigen::MatrixXd centers(num_levels, 4);
  std::vector<bool> levels_legs(num_levels, false);
  for (int i = 0; i < num_levels; ++i) {
    const SilhouetteLevel& level = levels[i];
    const Section s = cut(body, i);
    if (s.all.empty() || s.all.width() <= 0.0 || s.all.depth() <= 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat(LevelLabel(level), ": the plane misses the body's silhouette"));
    }
    const SilhouetteWidth now = WidthOf(s, level.height);
    result.target.push_back({level.height, level.front_width, level.side_width, s.legs});
    levels_legs[i] = s.legs;
    result.before.push_back(now);
    for (const auto& [asked, have, what] : {std::tuple{level.front_width, now.front_width, "front"},
                                            std::tuple{level.side_width, now.side_width, "side"}}) {
      const double ratio = asked / have;
      if (ratio < options_.min_ratio || ratio > options_.max_ratio) {
        return absl::InvalidArgumentError(
            absl::StrCat(LevelLabel(level), ": the ", what, " width ", asked, " mm is ", ratio,
                         " times the body's ", have, " mm, outside the accepted [",
                         options_.min_ratio, ", ", options_.max_ratio,
                         "] (mm expected, from the same person's silhouette without "
                         "the arms)"));
      }
    }
    // d(front width)/d(s_x): the section's width, or at leg heights the mean leg width (the gap
    // between the legs' centres stays).
    dx[i] = s.all.width();
    if (s.legs && !s.left.empty() && !s.right.empty()) {
      dx[i] = 0.5 * (s.left.width() + s.right.width());
    }
    dz[i] = s.all.depth();
    const Extent& left = s.legs && !s.left.empty() ? s.left : s.all;
    const Extent& right = s.legs && !s.right.empty() ? s.right : s.all;
    centers.row(i) << left.center_x(), 0.5 * (left.z0 + left.z1), right.center_x(),
        0.5 * (right.z0 + right.z1);
    sx[i] = 1.0 + (level.front_width - now.front_width) / dx[i];
    sz[i] = 1.0 + (level.side_width - now.side_width) / dz[i];
  }
  auto error_of = [&](const std::vector<SilhouetteWidth>& w, double* max, double* rms) {
    double worst = 0.0, sum = 0.0;
    for (int i = 0; i < num_levels; ++i) {
      const double ef = w[i].front_width - result.target[i].front_width;
      const double es = w[i].side_width - result.target[i].side_width;
      worst = std::max({worst, std::abs(ef), std::abs(es)});
      sum += ef * ef + es * es;
    }
    *max = worst;
    *rms = std::sqrt(sum / (2.0 * num_levels));
  };
  error_of(result.before, &result.max_error_before, &result.rms_error_before);

  // --- Newton rounds, each one solve from the input body. Per vertex: its bracket of levels
  // (a, b, t) by height, the fade beyond the outer levels times the region's weight, and its
  // side (1 = left leg, 0 = right leg, blended over `kSideBlend` x height across the crotch's x).
  constexpr double kSideBlend = 0.01;
  const double fade = options_.fade * frame.height;
  const double blend = kSideBlend * frame.height;
  std::vector<int> below(n), above(n);
  std::vector<double> along(n), reach(n), side(n);
  for (int v = 0; v < n; ++v) {
    const double y = body(v, 1) - frame.floor;
    double f = 1.0;
    if (y <= heights[0]) {
      below[v] = above[v] = 0;
      along[v] = 0.0;
      f = fade > 0.0 ? std::clamp(1.0 - (heights[0] - y) / fade, 0.0, 1.0) : 0.0;
    } else if (y >= heights[num_levels - 1]) {
      below[v] = above[v] = num_levels - 1;
      along[v] = 0.0;
      f = fade > 0.0 ? std::clamp(1.0 - (y - heights[num_levels - 1]) / fade, 0.0, 1.0) : 0.0;
    } else {
      int i = 0;
      while (i + 2 < num_levels && heights[i + 1] < y) ++i;
      below[v] = i;
      above[v] = i + 1;
      along[v] = (y - heights[i]) / (heights[i + 1] - heights[i]);
    }
    reach[v] = f * weight_[v];
    side[v] = std::clamp(0.5 + (body(v, 0) - frame.split_x) / (2.0 * blend), 0.0, 1.0);
  }
  mesh::Positions scaled = body;  // the section-scaled body
  for (int round = 1; round <= options_.max_iterations; ++round) {
    RETURN_IF_ERROR(cancel.Check());
    for (int v = 0; v < n; ++v) {
      if (reach[v] <= 0.0) continue;
      const int a = below[v], b = above[v];
      const double t = along[v];
      auto center = [&](int i, int axis) {
        return levels_legs[i] ? side[v] * centers(i, axis) + (1.0 - side[v]) * centers(i, axis + 2)
                              : centers(i, axis);
      };
      const double cx = (1.0 - t) * center(a, 0) + t * center(b, 0);
      const double cz = (1.0 - t) * center(a, 1) + t * center(b, 1);
      const double fx = 1.0 + reach[v] * ((1.0 - t) * sx[a] + t * sx[b] - 1.0);
      const double fz = 1.0 + reach[v] * ((1.0 - t) * sz[a] + t * sz[b] - 1.0);
      scaled(v, 0) = cx + fx * (body(v, 0) - cx);
      scaled(v, 2) = cz + fz * (body(v, 2) - cz);
    }
    // The section-scaled body's own differential coordinates and ring points: the solve keeps
    // it where it is smooth and the rings where the adaptation put their constraints.
    const Eigen::MatrixXd scaled_delta = system_->Delta(scaled);
    const Eigen::MatrixXd targets = system_->ConstraintPoints(scaled);
    ASSIGN_OR_RETURN(result.positions, system_->Solve(scaled_delta, targets, body));
    result.iterations = round;
    result.after.clear();
    for (int i = 0; i < num_levels; ++i) {
      const Section s = cut(result.positions, i);
      if (s.all.empty()) {
        return absl::InternalError(
            absl::StrCat(LevelLabel(levels[i]), ": the refined body lost its section"));
      }
      result.after.push_back(WidthOf(s, heights[i]));
    }
    error_of(result.after, &result.max_error_after, &result.rms_error_after);
    if (result.max_error_after <= options_.tolerance) break;
    for (int i = 0; i < num_levels; ++i) {
      sx[i] = std::clamp(
          sx[i] + (result.target[i].front_width - result.after[i].front_width) / dx[i], 0.3, 3.0);
      sz[i] = std::clamp(sz[i] + (result.target[i].side_width - result.after[i].side_width) / dz[i],
                         0.3, 3.0);
    }
  }
  return result;
}

}  // namespace tryon::body
