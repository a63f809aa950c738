#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "scan/geometry.h"

namespace ratem::scan {

// A point in a sensor's frame, metres.
struct Point {
  float x = 0.0F;
  float y = 0.0F;
};

// A rigid 2-D transform: where a scan's sensor sits in a keyframe's frame
// (translation in metres, rotation in radians, counter-clockwise).
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
};

// Only returns within this range of the sensor take part in the alignment
// and the descriptor (all returns take part in the free-space test).
inline constexpr double kMatchRange = 12.0;

// Values of a Descriptor: the pair-length histogram.
inline constexpr std::size_t kDescriptorSize = 16;
using Descriptor = std::array<float, kDescriptorSize>;

// A range scan prepared for matching: its returns as points in the sensor's
// frame with their surface normals, the evenly picked subsets the search
// levels use, and a descriptor that a turn or a small move of the sensor
// changes little (the histogram of the lengths between the scan's points, on
// a square-root scale over [0, kMatchRange] metres, summing to 1). Reusable:
// Prepare keeps the buffers.
class PreparedScan {
 public:
  // Prepares `n` ranges with `geometry`. The caller has checked
  // GeometryProblem(geometry, n) and that the ranges are finite.
  void Prepare(const float* ranges, std::size_t n, const Geometry& geometry);

  const std::vector<float>& ranges() const { return ranges_; }
  const Geometry& geometry() const { return geometry_; }
  // Every return (kMinRange < r < max range), in beam order.
  const std::vector<Point>& points() const { return points_; }
  // Unit normals of points() (0, 0 where the neighbours do not make a line).
  const std::vector<Point>& normals() const { return normals_; }
  // Indices into points(): returns within kMatchRange, at most 50, 120 and
  // 360 evenly picked (coarse search, fine search, verification).
  const std::vector<std::uint32_t>& coarse() const { return coarse_; }
  const std::vector<std::uint32_t>& fine() const { return fine_; }
  const std::vector<std::uint32_t>& verify() const { return verify_; }
  const Descriptor& descriptor() const { return descriptor_; }
  // Returns within kMatchRange.
  std::size_t near_returns() const { return near_.size(); }

 private:
  std::vector<float> ranges_;
  Geometry geometry_;
  std::vector<Point> points_;
  std::vector<Point> normals_;
  std::vector<std::uint32_t> near_;
  std::vector<std::uint32_t> coarse_;
  std::vector<std::uint32_t> fine_;
  std::vector<std::uint32_t> verify_;
  Descriptor descriptor_{};
};

// The distance from each cell of a grid around a keyframe to its nearest
// return, for the correlative search: cells of kGridResolution metres over
// the bounding box of the returns within kMatchRange plus a margin, each the
// distance from its centre to the nearest such return in units of
// kDistanceUnit metres, 255 for kGridReach or more.
class DistanceGrid {
 public:
  static constexpr double kGridResolution = 0.05;
  static constexpr double kDistanceUnit = 0.002;
  static constexpr double kGridReach = 0.25;

  void Build(const PreparedScan& keyframe);

  // The code of cell (ix, iy); 255 outside the grid.
  std::uint8_t At(int ix, int iy) const {
    if (static_cast<unsigned>(ix) >= static_cast<unsigned>(width_) ||
        static_cast<unsigned>(iy) >= static_cast<unsigned>(height_))
      return 255;
    return codes_[static_cast<std::size_t>(iy) * static_cast<std::size_t>(width_) +
                  static_cast<std::size_t>(ix)];
  }
  // Row iy of the codes, width() of them; iy must be in [0, height()).
  const std::uint8_t* Row(int iy) const {
    return codes_.data() + static_cast<std::size_t>(iy) * static_cast<std::size_t>(width_);
  }
  // The distance at (x, y), interpolated bilinearly between cell centres.
  double DistanceAt(double x, double y) const;
  double origin_x() const { return origin_x_; }
  double origin_y() const { return origin_y_; }
  int width() const { return width_; }
  int height() const { return height_; }
  std::size_t bytes() const { return codes_.capacity(); }

 private:
  double origin_x_ = 0.0;  // the corner of cell (0, 0)
  double origin_y_ = 0.0;
  int width_ = 0;
  int height_ = 0;
  std::vector<std::uint8_t> codes_;
};

// Thresholds of a match (docs/design.md, "Places"): what the search window
// is and which matches are refused.
struct MatchOptions {
  double window_m = 1.5;     // the translation searched, +- metres around the centre
  double window_deg = 45.0;  // the rotation searched, +- degrees
  // At least this share of the fine points within kInlierDistance of a
  // keyframe return at the optimum.
  double min_inliers = 0.0;
  // At least this share of both scans' returns that the other scan can
  // judge agree with its ranges (not seen through).
  double min_free_space = 0.9;
  // The best coarse score kAmbiguityDistance or more from the optimum is at
  // most this share of the peak (a corridor that slides is refused).
  double max_ambiguity = 0.85;
};

inline constexpr double kInlierDistance = 0.1;     // m
inline constexpr double kAmbiguityDistance = 0.6;  // m
inline constexpr double kTrackWindowM = 0.4;       // a tracked match searches +- this
inline constexpr double kTrackWindowDeg = 20.0;    // and +- this around the prior
inline constexpr std::size_t kMinJudged = 10;      // free-space test: returns judged, at least
inline constexpr std::size_t kMinPinning = 6;      // weak-axis test: pinning returns, at least

// Why a match was refused.
enum class Refusal : std::uint8_t {
  kNone = 0,   // accepted
  kTooFew,     // too few returns in either scan to align
  kInliers,    // inlier share below min_inliers
  kFreeSpace,  // a return seen through free space (or too little overlap to judge)
  kWeakAxis,   // the least constrained direction is not pinned by agreeing returns
  kAmbiguous,  // another offset kAmbiguityDistance away scores nearly as well
};

// "accepted", "too few returns", "inliers", "free space", "weak axis", "ambiguous".
const char* RefusalName(Refusal refusal);

// The outcome of aligning a scan to a keyframe.
struct MatchResult {
  Pose2 offset;         // the scan's sensor pose in the keyframe's frame
  double score = 0.0;   // mean fine kernel over the fine points, [0, 1]
  double coarse = 0.0;  // the first level's best score (its kernel over the coarse points)
  // Refused as kInliers after the first level: its score was far below the
  // inlier floor, and the other figures were not computed.
  bool abandoned = false;
  double inliers = 0.0;     // share of fine points within kInlierDistance
  double free_space = 0.0;  // the smaller of the two directions' agreement
  double weak_axis = 0.0;   // agreement of the returns that pin the weakest direction
  double ambiguity = 0.0;   // second coarse peak / peak (0 for a tracked match)
  Refusal refusal = Refusal::kTooFew;
  bool accepted() const { return refusal == Refusal::kNone; }
  double distance() const;  // |offset translation|, metres
};

// Correlative scan matching (after Olson 2009): an exhaustive search over a
// lattice of rotations and translations, coarse then fine, scored by a
// kernel of the distance from each transformed point to the keyframe's
// nearest return, refined at half a grid cell, then verified. Deterministic;
// no allocation once its buffers have grown.
class Matcher {
 public:
  explicit Matcher(const MatchOptions& options);

  // Aligns `scan` to `keyframe` (prepared, with its `grid`). Without a
  // prior, searches the whole window around the identity and applies every
  // gate; with one (the offset of the previous scan to the same keyframe),
  // searches +- kTrackWindowM and kTrackWindowDeg around it and skips the
  // ambiguity and weak-axis gates: continuity has chosen among the offsets a
  // slide allows. A tracked pose pays for leaving the prior (a prediction),
  // so that where the scan pins nothing the estimate follows the prediction.
  MatchResult Match(const PreparedScan& scan, const PreparedScan& keyframe,
                    const DistanceGrid& grid, const std::optional<Pose2>& prior);

  // The free-space agreement of `scan` at `pose` in `keyframe`'s frame: the
  // smaller share of both scans' judged returns that agree with the other's
  // ranges (the free-space gate), and in *judged the smaller count judged.
  double FreeSpace(const PreparedScan& scan, const PreparedScan& keyframe, const Pose2& pose,
                   std::size_t* judged) const;

  const MatchOptions& options() const { return options_; }
  void set_min_inliers(double value) { options_.min_inliers = value; }

 private:
  struct Level {
    double angle_step;  // rad
    int angles;         // each side of the centre
    int step_cells;     // translation step, grid cells
    int steps;          // each side of the centre
    const std::vector<std::uint32_t>* points;
    const std::array<float, 256>* kernel;
  };
  // Scores every pose of the lattice around `centre`; returns the best, and
  // with `peaks` set keeps the best score per translation (over rotations).
  Pose2 Search(const PreparedScan& scan, const DistanceGrid& grid, const Level& level,
               const Pose2& centre, double* best_score, std::vector<float>* peaks);
  // The best pose within half a cell and a quarter degree, bilinearly.
  Pose2 Refine(const PreparedScan& scan, const DistanceGrid& grid, const Pose2& pose,
               double* score);
  // Share of `from`'s verification returns, moved by `pose` into `to`'s
  // frame, that agree with `to`'s ranges among those it can judge; the
  // judged returns' count in *judged. With `direction`, only returns whose
  // normal lies within 45 degrees of it count.
  double Agreement(const PreparedScan& from, const PreparedScan& to, const Pose2& pose,
                   std::size_t* judged, const Point* direction) const;

  // What a tracked match pays for leaving its prior (0 without one).
  double Penalty(const Pose2& pose) const;

  MatchOptions options_;
  std::optional<Pose2> penalty_centre_;
  std::array<float, 256> coarse_kernel_{};
  std::array<float, 256> track_kernel_{};
  std::array<float, 256> fine_kernel_{};
  std::vector<int> cell_x_;
  std::vector<int> cell_y_;
  std::vector<float> scores_;
};

// The inverse transform: `pose` maps a frame A into B; the result maps B into A.
Pose2 Inverse(const Pose2& pose);

}  // namespace ratem::scan
