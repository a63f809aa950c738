#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>
#include <vector>

#include "clustering/clustering_options.h"
#include "clustering/foreground.h"
#include "scan/geometry.h"

namespace ratem::clustering {

// The sensor front end before the clustering (docs/design.md 3c): turns one
// raw sample into the vector the cells are made of. `raw` passes it through;
// the others describe a range scan by what stays put when the robot turns a
// little or its pose is noisy:
//   sorted     the scan's ranges sorted, resampled to `feature_bins`
//              quantiles (metres): the same set of ranges in any order maps
//              to the same vector;
//   histogram  the share of beams per range bin over [0, feature_range]
//              metres, each beam split between its two nearest bins;
//   fft        the magnitudes of the first `feature_bins` coefficients of the
//              scan's discrete Fourier transform, divided by the beam count
//              (exactly invariant to a cyclic shift, so to a turn of a
//              full-circle scan; only in part for a 180-degree one);
//   pairs      the segments between the scan's points (beams evenly over
//              scan_fov_deg, 180 by default; those negative or at or beyond
//              feature_range are no return; at most 64 points, evenly
//              picked): per length bin over
//              [0, feature_range] the magnitudes of the harmonics
//              e^{i 2 k theta}, k = 0, 1, 2, of the segments' directions,
//              divided by the number of pairs. A turn rotates every segment
//              alike and leaves the magnitudes as they are; a small move
//              changes few segments (after GLARE / GLAROT, which bin the
//              direction instead). 3 x feature_bins values.
//   signed_pairs  pairs, and then for harmonics 1 and 2 how each length
//              bin's segments lean against the scan's overall direction
//              (the imaginary part of the bin's sum times the conjugate of
//              the sum over all bins, divided by that sum's magnitude and by
//              the number of pairs): a turn leaves it as it is, a mirror
//              image flips its sign. pairs cannot tell a place from its
//              mirror image, and symmetric buildings have both.
//              5 x feature_bins values.
//   foreground  a fixed sensor watching the robot: where what moved against
//              the static scene is, (x, y) metres (foreground.h); needs the
//              beam geometry.
//   scan_match  the ranges as they came: the place clustering aligns them
//              (place_clustering.h).
class FrontEnd {
 public:
  // Throws ratem::OptionsError if `options` is invalid.
  explicit FrontEnd(const ClusteringOptions& options);

  // The features of `raw` into `out` (resized as needed; no allocation once
  // sized). Throws std::invalid_argument, leaving nothing changed, for an
  // empty sample, a non-finite value, or a dimension other than that of the
  // first sample this front end saw.
  // `geometry` is the sample's beam geometry, which foreground needs
  // (std::invalid_argument without one) and the others ignore.
  void Apply(const Eigen::VectorXd& raw, const scan::Geometry* geometry, Eigen::VectorXd* out);

  // The dimension of the raw samples; 0 before the first.
  std::size_t raw_dimension() const { return raw_dimension_; }

 private:
  static constexpr std::size_t kMaxPairPoints = 64;
  static constexpr Eigen::Index kPairHarmonics = 3;
  static constexpr Eigen::Index kLeaningHarmonics = 2;  // signed_pairs: harmonics 1 and 2
  void PairFeatures(const Eigen::VectorXd& raw, bool first, bool leaning, Eigen::VectorXd* out);

  ClusteringOptions options_;
  Foreground foreground_;
  std::size_t raw_dimension_ = 0;
  std::vector<double> sorted_;
  std::vector<double> cos_;  // cos(2 pi k i / n), k-major, for the fft features
  std::vector<double> sin_;
  std::vector<std::array<double, 2>> points_;  // pairs: the scan's points
  std::vector<double> accum_;                  // pairs: re, im per (harmonic, bin)
};

// The precision that `clustering.precision = "auto"` chooses from the first
// samples' features: `factor` times the mean of the larger half of the
// distances between consecutive samples (the steps the stream takes while it
// moves; the smaller half, which is sensor noise while the robot stands, is
// left out). It lies between `factor` times the median and the largest step.
// nullopt when those steps are all 0 (a stream that has not moved yet).
// Throws std::invalid_argument for samples of unequal dimension.
std::optional<double> ChoosePrecision(const std::vector<Eigen::VectorXd>& samples, double factor);

}  // namespace ratem::clustering
