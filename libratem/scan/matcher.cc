#include "scan/matcher.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/enum_names.h"

namespace ratem::scan {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr std::size_t kCoarsePoints = 50;
constexpr std::size_t kFinePoints = 120;
constexpr std::size_t kVerifyPoints = 360;
constexpr std::size_t kDescriptorPoints = 64;
// A point's normal comes from its neighbours in beam order within this many
// beams and this distance.
constexpr int kNormalSpan = 2;
constexpr double kNormalReach = 0.3;
// Search lattices: coarse (no prior), tracked (around a prior), fine.
constexpr double kCoarseAngleStep = 3.0 * kDeg;
constexpr int kCoarseStepCells = 4;  // 0.2 m
constexpr double kTrackAngleStep = 2.0 * kDeg;
constexpr int kTrackStepCells = 2;  // 0.1 m
constexpr double kFineAngleStep = 1.0 * kDeg;
constexpr int kFineAngles = 2;
constexpr int kFineSteps = 3;  // +- 0.15 m in cells
// Kernel widths of the levels, metres.
constexpr double kCoarseSigma = 0.15;
constexpr double kTrackSigma = 0.1;
constexpr double kFineSigma = 0.05;
// A tracked match pays for leaving its prior (a prediction of the motion):
// score - kTranslationCost * |t - t_prior|^2 - kRotationCost * (theta - theta_prior)^2,
// so that along a direction the scan cannot pin the estimate follows the
// prediction instead of sliding.
constexpr double kTranslationCost = 2.0;  // per m^2
constexpr double kRotationCost = 1.0;     // per rad^2
constexpr double kAbandon = 0.75;

void PickEvenly(const std::vector<std::uint32_t>& from, std::size_t most,
                std::vector<std::uint32_t>* out) {
  out->clear();
  const std::size_t n = from.size();
  if (n <= most) {
    out->assign(from.begin(), from.end());
    return;
  }
  for (std::size_t j = 0; j < most; ++j)
    out->push_back(from[(j * n) / most]);
}

std::array<float, 256> Kernel(double sigma) {
  std::array<float, 256> k{};
  for (std::size_t code = 0; code < 255; ++code) {
    const double d = static_cast<double>(code) * DistanceGrid::kDistanceUnit;
    k[code] = d >= DistanceGrid::kGridReach
                  ? 0.0F
                  : static_cast<float>(std::exp(-0.5 * (d / sigma) * (d / sigma)));
  }
  k[255] = 0.0F;
  return k;
}

double Wrap(double a) {
  while (a > kPi)
    a -= 2.0 * kPi;
  while (a <= -kPi)
    a += 2.0 * kPi;
  return a;
}

}  // namespace

double MatchResult::distance() const {
  return std::hypot(offset.x, offset.y);
}

const char* RefusalName(Refusal refusal) {
  using enum Refusal;
  static constexpr EnumName<Refusal> kNames[] = {
      {kNone, "accepted"},        {kTooFew, "too few returns"}, {kInliers, "inliers"},
      {kFreeSpace, "free space"}, {kWeakAxis, "weak axis"},     {kAmbiguous, "ambiguous"}};
  return NameIn(kNames, refusal);
}

Pose2 Inverse(const Pose2& pose) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  return Pose2{-(c * pose.x + s * pose.y), -(-s * pose.x + c * pose.y), -pose.theta};
}

void PreparedScan::Prepare(const float* ranges, std::size_t n, const Geometry& geometry) {
  ranges_.assign(ranges, ranges + n);
  geometry_ = geometry;
  points_.clear();
  near_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const double r = ranges[i];
    if (!(r > kMinRange && r < geometry.max_range_m))
      continue;
    const double a = BeamAngle(geometry, i);
    if (r < kMatchRange)
      near_.push_back(static_cast<std::uint32_t>(points_.size()));
    points_.push_back(
        Point{static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a))});
  }
  // Normals: the minor axis of the neighbours' scatter, where they make a line.
  const std::size_t m = points_.size();
  normals_.assign(m, Point{});
  for (std::size_t k = 0; k < m; ++k) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    int count = 0;
    const std::size_t lo = k >= kNormalSpan ? k - kNormalSpan : 0;
    const std::size_t hi = std::min(m - 1, k + kNormalSpan);
    // Within kNormalReach, or the span of the neighbouring beams at this range.
    const double range = std::hypot(points_[k].x, points_[k].y);
    const double reach =
        std::max(kNormalReach, 1.5 * kNormalSpan * range * std::abs(geometry.increment_rad));
    for (std::size_t j = lo; j <= hi; ++j) {
      const double dx = points_[j].x - points_[k].x, dy = points_[j].y - points_[k].y;
      if (dx * dx + dy * dy > reach * reach)
        continue;
      sx += points_[j].x;
      sy += points_[j].y;
      sxx += static_cast<double>(points_[j].x) * points_[j].x;
      sxy += static_cast<double>(points_[j].x) * points_[j].y;
      syy += static_cast<double>(points_[j].y) * points_[j].y;
      ++count;
    }
    if (count < 3)
      continue;
    const double mx = sx / count, my = sy / count;
    const double a = sxx / count - mx * mx, b = sxy / count - mx * my, c = syy / count - my * my;
    const double mean = 0.5 * (a + c), spread = std::hypot(0.5 * (a - c), b);
    const double major = mean + spread, minor = mean - spread;
    if (!(major > 0.0) || minor > 0.1 * major)
      continue;  // not a line: a corner or noise
    const double phi = 0.5 * std::atan2(2.0 * b, a - c);
    normals_[k] = Point{static_cast<float>(-std::sin(phi)), static_cast<float>(std::cos(phi))};
  }
  PickEvenly(near_, kCoarsePoints, &coarse_);
  PickEvenly(near_, kFinePoints, &fine_);
  std::vector<std::uint32_t> all(m);
  for (std::size_t k = 0; k < m; ++k)
    all[k] = static_cast<std::uint32_t>(k);
  PickEvenly(all, kVerifyPoints, &verify_);

  // The descriptor: lengths between evenly picked near returns.
  descriptor_.fill(0.0F);
  std::vector<std::uint32_t> picked;
  PickEvenly(near_, kDescriptorPoints, &picked);
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < picked.size(); ++i) {
    for (std::size_t j = i + 1; j < picked.size(); ++j) {
      const Point& p = points_[picked[i]];
      const Point& q = points_[picked[j]];
      const double length = std::hypot(p.x - q.x, p.y - q.y);
      const auto bin = std::min<std::size_t>(
          kDescriptorSize - 1,
          static_cast<std::size_t>(static_cast<double>(kDescriptorSize) *
                                   std::sqrt(std::min(1.0, length / kMatchRange))));
      descriptor_[bin] += 1.0F;
      ++pairs;
    }
  }
  if (pairs > 0) {
    for (float& v : descriptor_)
      v /= static_cast<float>(pairs);
  }
}

void DistanceGrid::Build(const PreparedScan& keyframe) {
  const std::vector<Point>& points = keyframe.points();
  double min_x = 0, max_x = 0, min_y = 0, max_y = 0;
  bool any = false;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const Point& p = points[k];
    if (std::hypot(p.x, p.y) >= kMatchRange)
      continue;
    if (!any) {
      min_x = max_x = p.x;
      min_y = max_y = p.y;
      any = true;
    }
    min_x = std::min<double>(min_x, p.x);
    max_x = std::max<double>(max_x, p.x);
    min_y = std::min<double>(min_y, p.y);
    max_y = std::max<double>(max_y, p.y);
  }
  const double margin = kGridReach + 2.0 * kGridResolution;
  origin_x_ = min_x - margin;
  origin_y_ = min_y - margin;
  width_ = any ? static_cast<int>(std::ceil((max_x - min_x + 2.0 * margin) / kGridResolution)) : 0;
  height_ = any ? static_cast<int>(std::ceil((max_y - min_y + 2.0 * margin) / kGridResolution)) : 0;
  codes_.assign(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_), 255);
  const int reach = static_cast<int>(std::ceil(kGridReach / kGridResolution));
  // Returns closer than a fifth of a cell to the last one brushed add nothing
  // the grid can show (dense scans have many).
  double last_x = 1e300, last_y = 1e300;
  constexpr double kSkip2 = (0.2 * kGridResolution) * (0.2 * kGridResolution);
  for (const Point& p : points) {
    if (std::hypot(p.x, p.y) >= kMatchRange)
      continue;
    if ((p.x - last_x) * (p.x - last_x) + (p.y - last_y) * (p.y - last_y) < kSkip2)
      continue;
    last_x = p.x;
    last_y = p.y;
    const double fx = (p.x - origin_x_) / kGridResolution;
    const double fy = (p.y - origin_y_) / kGridResolution;
    const int cx = static_cast<int>(std::floor(fx)), cy = static_cast<int>(std::floor(fy));
    for (int iy = std::max(0, cy - reach); iy <= std::min(height_ - 1, cy + reach); ++iy) {
      const double dy = (iy + 0.5 - fy) * kGridResolution;
      std::uint8_t* row = &codes_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(width_)];
      for (int ix = std::max(0, cx - reach); ix <= std::min(width_ - 1, cx + reach); ++ix) {
        const double dx = (ix + 0.5 - fx) * kGridResolution;
        const double d = std::sqrt(dx * dx + dy * dy);
        if (d >= kGridReach)
          continue;
        const auto code = static_cast<std::uint8_t>(std::lround(d / kDistanceUnit));
        row[ix] = std::min(row[ix], code);
      }
    }
  }
}

double DistanceGrid::DistanceAt(double x, double y) const {
  const double fx = (x - origin_x_) / kGridResolution - 0.5;
  const double fy = (y - origin_y_) / kGridResolution - 0.5;
  const int ix = static_cast<int>(std::floor(fx)), iy = static_cast<int>(std::floor(fy));
  const double tx = fx - ix, ty = fy - iy;
  const auto metres = [&](int cx, int cy) {
    const std::uint8_t code = At(cx, cy);
    return code == 255 ? kGridReach : static_cast<double>(code) * kDistanceUnit;
  };
  const double top = metres(ix, iy) * (1.0 - tx) + metres(ix + 1, iy) * tx;
  const double bottom = metres(ix, iy + 1) * (1.0 - tx) + metres(ix + 1, iy + 1) * tx;
  return top * (1.0 - ty) + bottom * ty;
}

Matcher::Matcher(const MatchOptions& options)
    : options_(options),
      coarse_kernel_(Kernel(kCoarseSigma)),
      track_kernel_(Kernel(kTrackSigma)),
      fine_kernel_(Kernel(kFineSigma)) {}

Pose2 Matcher::Search(const PreparedScan& scan, const DistanceGrid& grid, const Level& level,
                      const Pose2& centre, double* best_score, std::vector<float>* peaks) {
  const std::vector<std::uint32_t>& indices = *level.points;
  const std::vector<Point>& points = scan.points();
  const std::array<float, 256>& kernel = *level.kernel;
  const int side = 2 * level.steps + 1;
  const auto cells = static_cast<std::size_t>(side) * static_cast<std::size_t>(side);
  constexpr double kRes = DistanceGrid::kGridResolution;
  const int centre_x = static_cast<int>(std::lround(centre.x / kRes));
  const int centre_y = static_cast<int>(std::lround(centre.y / kRes));
  cell_x_.resize(indices.size());
  cell_y_.resize(indices.size());
  scores_.resize(cells);
  if (peaks)
    peaks->assign(cells, 0.0F);
  const float scale = indices.empty() ? 0.0F : 1.0F / static_cast<float>(indices.size());
  double best = -1.0;
  Pose2 best_pose = centre;
  for (int a = -level.angles; a <= level.angles; ++a) {
    const double theta = centre.theta + a * level.angle_step;
    const double c = std::cos(theta), s = std::sin(theta);
    for (std::size_t i = 0; i < indices.size(); ++i) {
      const Point& p = points[indices[i]];
      const double x = c * p.x - s * p.y, y = s * p.x + c * p.y;
      cell_x_[i] = static_cast<int>(std::floor((x - grid.origin_x()) / kRes)) + centre_x -
                   level.steps * level.step_cells;
      cell_y_[i] = static_cast<int>(std::floor((y - grid.origin_y()) / kRes)) + centre_y -
                   level.steps * level.step_cells;
    }
    std::fill(scores_.begin(), scores_.end(), 0.0F);
    const int step = level.step_cells;
    for (std::size_t i = 0; i < indices.size(); ++i) {
      // The offsets kx whose cell lies in the grid: cell_x + kx * step in [0, width).
      const int x0 = cell_x_[i];
      const int kx_lo = x0 >= 0 ? 0 : (-x0 + step - 1) / step;
      const int kx_hi = std::min(side, x0 < grid.width() ? (grid.width() - 1 - x0) / step + 1 : 0);
      if (kx_lo >= kx_hi)
        continue;
      for (int ky = 0; ky < side; ++ky) {
        const int iy = cell_y_[i] + ky * step;
        if (static_cast<unsigned>(iy) >= static_cast<unsigned>(grid.height()))
          continue;
        const std::uint8_t* codes = grid.Row(iy) + x0;
        float* row = &scores_[static_cast<std::size_t>(ky) * static_cast<std::size_t>(side)];
        for (int kx = kx_lo; kx < kx_hi; ++kx)
          row[kx] += kernel[codes[kx * step]];
      }
    }
    for (std::size_t t = 0; t < cells; ++t) {
      const float raw = scores_[t] * scale;
      if (peaks)
        (*peaks)[t] = std::max((*peaks)[t], raw);
      const int kx = static_cast<int>(t % static_cast<std::size_t>(side)) - level.steps;
      const int ky = static_cast<int>(t / static_cast<std::size_t>(side)) - level.steps;
      const Pose2 pose{(centre_x + kx * level.step_cells) * kRes,
                       (centre_y + ky * level.step_cells) * kRes, theta};
      const double score = raw - Penalty(pose);
      if (score > best) {
        best = score;
        best_pose = pose;
      }
    }
  }
  *best_score = best;
  return best_pose;
}

Pose2 Matcher::Refine(const PreparedScan& scan, const DistanceGrid& grid, const Pose2& pose,
                      double* score) {
  const std::vector<Point>& points = scan.points();
  const std::vector<std::uint32_t>& fine = scan.fine();
  const auto evaluate = [&](const Pose2& q) {
    const double c = std::cos(q.theta), s = std::sin(q.theta);
    double sum = 0.0;
    for (const std::uint32_t idx : fine) {
      const Point& p = points[idx];
      const double d = grid.DistanceAt(c * p.x - s * p.y + q.x, s * p.x + c * p.y + q.y);
      const auto code = static_cast<std::size_t>(d * (1.0 / DistanceGrid::kDistanceUnit) + 0.5);
      sum += fine_kernel_[std::min<std::size_t>(code, 255)];
    }
    return fine.empty() ? 0.0 : sum / static_cast<double>(fine.size());
  };
  // Coordinate by coordinate, at half then a quarter of the fine lattice.
  Pose2 best = pose;
  double best_score = evaluate(best) - Penalty(best);
  double step = 0.5 * DistanceGrid::kGridResolution;
  double angle = 0.5 * kDeg;
  for (int round = 0; round < 2; ++round, step *= 0.5, angle *= 0.5) {
    for (int axis = 0; axis < 3; ++axis) {
      const Pose2 centre = best;
      for (const int sign : {-1, 1}) {
        Pose2 q = centre;
        (axis == 0 ? q.x : axis == 1 ? q.y : q.theta) += sign * (axis == 2 ? angle : step);
        const double v = evaluate(q) - Penalty(q);
        if (v > best_score) {
          best_score = v;
          best = q;
        }
      }
    }
  }
  *score = best_score + Penalty(best);
  return best;
}

double Matcher::Penalty(const Pose2& pose) const {
  if (!penalty_centre_)
    return 0.0;
  const double dx = pose.x - penalty_centre_->x, dy = pose.y - penalty_centre_->y;
  const double da = pose.theta - penalty_centre_->theta;
  return kTranslationCost * (dx * dx + dy * dy) + kRotationCost * da * da;
}

double Matcher::Agreement(const PreparedScan& from, const PreparedScan& to, const Pose2& pose,
                          std::size_t* judged, const Point* direction) const {
  const Geometry& g = to.geometry();
  const std::vector<float>& ranges = to.ranges();
  const auto n = static_cast<int>(ranges.size());
  const bool full_circle = std::abs(g.increment_rad) * n >= 2.0 * kPi - 1e-6;
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  std::size_t agree = 0, contradict = 0;
  for (const std::uint32_t idx : from.verify()) {
    if (direction) {
      const Point& nl = from.normals()[idx];
      const double nx = c * nl.x - s * nl.y, ny = s * nl.x + c * nl.y;
      if (std::abs(nx * direction->x + ny * direction->y) < std::numbers::sqrt2 / 2.0)
        continue;
    }
    const Point& p = from.points()[idx];
    const double qx = c * p.x - s * p.y + pose.x, qy = s * p.x + c * p.y + pose.y;
    const double rho = std::hypot(qx, qy);
    if (rho <= kMinRange)
      continue;
    double u = std::atan2(qy, qx) - g.first_angle_rad;
    if (g.increment_rad > 0.0) {
      u = std::fmod(u, 2.0 * kPi);
      if (u < 0.0)
        u += 2.0 * kPi;
    } else {
      u = std::fmod(u, 2.0 * kPi);
      if (u > 0.0)
        u -= 2.0 * kPi;
    }
    double j = u / g.increment_rad;
    if (full_circle && j > n - 0.5)
      j -= n;
    if (j < -0.5 || j > n - 0.5)
      continue;  // outside the other scan's view
    const int centre = static_cast<int>(std::lround(j));
    const double tolerance = 0.1 + 0.01 * rho;
    bool agreed = false, any = false, through = true;
    for (int k = centre - 2; k <= centre + 2 && !agreed; ++k) {
      int beam = k;
      if (full_circle)
        beam = ((k % n) + n) % n;
      else if (k < 0 || k >= n)
        continue;
      const double r = ranges[static_cast<std::size_t>(beam)];
      if (!(r > kMinRange))
        continue;
      if (r >= g.max_range_m) {
        if (rho >= g.max_range_m - tolerance) {
          through = false;  // beyond what the other scan can see
        } else {
          any = true;  // it saw free space out to its maximum
        }
        continue;
      }
      any = true;
      if (std::abs(r - rho) <= tolerance)
        agreed = true;
      else if (r < rho - tolerance)
        through = false;  // something nearer hides the point from it
    }
    if (agreed)
      ++agree;
    else if (any && through)
      ++contradict;
  }
  *judged = agree + contradict;
  return *judged == 0 ? 0.0 : static_cast<double>(agree) / static_cast<double>(*judged);
}

MatchResult Matcher::Match(const PreparedScan& scan, const PreparedScan& keyframe,
                           const DistanceGrid& grid, const std::optional<Pose2>& prior) {
  MatchResult result;
  if (scan.fine().size() < kMinJudged || keyframe.near_returns() < kMinJudged ||
      grid.width() == 0) {
    result.refusal = Refusal::kTooFew;
    return result;
  }
  constexpr double kRes = DistanceGrid::kGridResolution;
  double score = 0.0;
  Pose2 centre;
  std::vector<float> peaks;
  penalty_centre_ = prior;
  Level first{};
  if (prior) {
    first = Level{
        kTrackAngleStep, static_cast<int>(std::lround(kTrackWindowDeg * kDeg / kTrackAngleStep)),
        kTrackStepCells, static_cast<int>(std::lround(kTrackWindowM / (kTrackStepCells * kRes))),
        &scan.coarse(),  &track_kernel_};
    centre = Search(scan, grid, first, *prior, &score, nullptr);
  } else {
    first =
        Level{kCoarseAngleStep,
              static_cast<int>(std::floor(options_.window_deg * kDeg / kCoarseAngleStep + 1e-9)),
              kCoarseStepCells,
              static_cast<int>(std::floor(options_.window_m / (kCoarseStepCells * kRes) + 1e-9)),
              &scan.coarse(),
              &coarse_kernel_};
    centre = Search(scan, grid, first, Pose2{}, &score, &peaks);
  }
  result.coarse = score;
  // Below kAbandon times the inlier floor at the coarse level no match
  // without a prior passes the gates (docs/notes/test-bounds.md): the fine
  // levels and the verification are spared.
  if (!prior && score < kAbandon * options_.min_inliers) {
    result.refusal = Refusal::kInliers;
    result.abandoned = true;
    return result;
  }
  const Level fine{kFineAngleStep, kFineAngles, 1, kFineSteps, &scan.fine(), &fine_kernel_};
  Pose2 pose = Search(scan, grid, fine, centre, &score, nullptr);
  pose = Refine(scan, grid, pose, &score);
  penalty_centre_.reset();
  pose.theta = Wrap(pose.theta);
  result.offset = pose;
  result.score = score;

  // Inliers and the normals of the inliers, in the keyframe's frame.
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  std::size_t inliers = 0;
  double hxx = 0, hxy = 0, hyy = 0;
  for (const std::uint32_t idx : scan.fine()) {
    const Point& p = scan.points()[idx];
    const double d = grid.DistanceAt(c * p.x - s * p.y + pose.x, s * p.x + c * p.y + pose.y);
    if (d > kInlierDistance)
      continue;
    ++inliers;
    const Point& nl = scan.normals()[idx];
    const double nx = c * nl.x - s * nl.y, ny = s * nl.x + c * nl.y;
    hxx += nx * nx;
    hxy += nx * ny;
    hyy += ny * ny;
  }
  result.inliers = static_cast<double>(inliers) / static_cast<double>(scan.fine().size());

  // Ambiguity: the best coarse score kAmbiguityDistance or more from the peak.
  if (!prior) {
    const int side = 2 * first.steps + 1;
    std::size_t peak = 0;
    for (std::size_t t = 1; t < peaks.size(); ++t) {
      if (peaks[t] > peaks[peak])
        peak = t;
    }
    const double step = first.step_cells * kRes;
    const auto px = static_cast<double>(peak % static_cast<std::size_t>(side));
    const auto py = static_cast<double>(peak / static_cast<std::size_t>(side));
    float second = 0.0F;
    for (std::size_t t = 0; t < peaks.size(); ++t) {
      const auto tx = static_cast<double>(t % static_cast<std::size_t>(side));
      const auto ty = static_cast<double>(t / static_cast<std::size_t>(side));
      if (std::hypot(tx - px, ty - py) * step >= kAmbiguityDistance - 1e-9)
        second = std::max(second, peaks[t]);
    }
    result.ambiguity = peaks[peak] > 0.0F ? second / peaks[peak] : 1.0;
  }

  std::size_t judged_scan = 0, judged_key = 0;
  const double forward = Agreement(scan, keyframe, pose, &judged_scan, nullptr);
  const double backward = Agreement(keyframe, scan, Inverse(pose), &judged_key, nullptr);
  result.free_space =
      judged_scan >= kMinJudged && judged_key >= kMinJudged ? std::min(forward, backward) : 0.0;

  // The weakest direction of the inliers' normals, and the returns that pin it.
  const double mean = 0.5 * (hxx + hyy), spread = std::hypot(0.5 * (hxx - hyy), hxy);
  const double phi = 0.5 * std::atan2(2.0 * hxy, hxx - hyy);
  const Point weakest{static_cast<float>(-std::sin(phi)), static_cast<float>(std::cos(phi))};
  std::size_t pinning = 0;
  const double pinned =
      mean - spread > 0.0 || mean > 0.0 ? Agreement(scan, keyframe, pose, &pinning, &weakest) : 0.0;
  // Too few pinning returns to judge: nothing refutes the match along it
  // (a corridor without an end in view), which is the ambiguity gate's case.
  result.weak_axis = pinning >= kMinPinning ? pinned : 1.0;

  if (result.inliers < options_.min_inliers)
    result.refusal = Refusal::kInliers;
  else if (result.free_space < options_.min_free_space)
    result.refusal = Refusal::kFreeSpace;
  else if (!prior && result.weak_axis < options_.min_free_space)
    result.refusal = Refusal::kWeakAxis;
  else if (!prior && result.ambiguity > options_.max_ambiguity)
    result.refusal = Refusal::kAmbiguous;
  else
    result.refusal = Refusal::kNone;
  return result;
}

double Matcher::FreeSpace(const PreparedScan& scan, const PreparedScan& keyframe, const Pose2& pose,
                          std::size_t* judged) const {
  std::size_t forward_judged = 0, backward_judged = 0;
  const double forward = Agreement(scan, keyframe, pose, &forward_judged, nullptr);
  const double backward = Agreement(keyframe, scan, Inverse(pose), &backward_judged, nullptr);
  *judged = std::min(forward_judged, backward_judged);
  return std::min(forward, backward);
}

}  // namespace ratem::scan
