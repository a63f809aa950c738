#include "clustering/front_end.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace ratem::clustering {

FrontEnd::FrontEnd(const ClusteringOptions& options)
    : options_(options), foreground_((Validate(options), options)) {}

void FrontEnd::Apply(const Eigen::VectorXd& raw, const scan::Geometry* geometry,
                     Eigen::VectorXd* out) {
  const auto n = static_cast<std::size_t>(raw.size());
  if (n == 0)
    throw std::invalid_argument("empty sample");
  if (!raw.allFinite())
    throw std::invalid_argument("sample has a non-finite value");
  if (raw_dimension_ != 0 && n != raw_dimension_) {
    throw std::invalid_argument("sample of dimension " + std::to_string(n) + ", expected " +
                                std::to_string(raw_dimension_));
  }
  if (options_.features == Features::kForeground && !geometry)
    throw std::invalid_argument("the foreground front end needs the beam geometry");
  const bool first = raw_dimension_ == 0;
  raw_dimension_ = n;
  const auto bins = static_cast<Eigen::Index>(options_.feature_bins);
  switch (options_.features) {
    case Features::kRaw:
    case Features::kScanMatch:
      *out = raw;
      return;
    case Features::kForeground:
      foreground_.Apply(raw, *geometry, out);
      return;
    case Features::kSorted: {
      sorted_.assign(raw.data(), raw.data() + raw.size());
      std::sort(sorted_.begin(), sorted_.end());
      out->resize(bins);
      // Quantile i of bins - 1 by linear interpolation between order statistics.
      const double last = static_cast<double>(n - 1);
      for (Eigen::Index i = 0; i < bins; ++i) {
        const double x =
            bins == 1 ? 0.5 * last : last * static_cast<double>(i) / static_cast<double>(bins - 1);
        const auto lo = static_cast<std::size_t>(std::floor(x));
        const std::size_t hi = std::min(lo + 1, n - 1);
        const double f = x - static_cast<double>(lo);
        (*out)(i) = sorted_[lo] + f * (sorted_[hi] - sorted_[lo]);
      }
      return;
    }
    case Features::kHistogram: {
      out->setZero(bins);
      const double scale = static_cast<double>(bins - 1) / options_.feature_range;
      const double share = 1.0 / static_cast<double>(n);
      for (Eigen::Index i = 0; i < raw.size(); ++i) {
        const double x = std::clamp(raw(i) * scale, 0.0, static_cast<double>(bins - 1));
        const auto lo = static_cast<Eigen::Index>(std::floor(x));
        const Eigen::Index hi = std::min(lo + 1, bins - 1);
        const double f = x - static_cast<double>(lo);
        (*out)(lo) += share * (1.0 - f);
        (*out)(hi) += share * f;
      }
      return;
    }
    case Features::kFft: {
      if (first) {
        cos_.resize(static_cast<std::size_t>(bins) * n);
        sin_.resize(cos_.size());
        for (std::size_t k = 0; k < static_cast<std::size_t>(bins); ++k) {
          for (std::size_t i = 0; i < n; ++i) {
            // k * i mod n keeps the angle small, so that cos and sin stay exact.
            const double angle =
                2.0 * std::numbers::pi * static_cast<double>((k * i) % n) / static_cast<double>(n);
            cos_[k * n + i] = std::cos(angle);
            sin_[k * n + i] = std::sin(angle);
          }
        }
      }
      out->resize(bins);
      for (std::size_t k = 0; k < static_cast<std::size_t>(bins); ++k) {
        double re = 0.0;
        double im = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
          re += raw(static_cast<Eigen::Index>(i)) * cos_[k * n + i];
          im -= raw(static_cast<Eigen::Index>(i)) * sin_[k * n + i];
        }
        (*out)(static_cast<Eigen::Index>(k)) = std::hypot(re, im) / static_cast<double>(n);
      }
      return;
    }
    case Features::kPairs:
    case Features::kSignedPairs: {
      PairFeatures(raw, first, options_.features == Features::kSignedPairs, out);
      return;
    }
  }
}

void FrontEnd::PairFeatures(const Eigen::VectorXd& raw, bool first, bool leaning,
                            Eigen::VectorXd* out) {
  const auto n = static_cast<std::size_t>(raw.size());
  if (first) {
    points_.reserve(kMaxPairPoints);  // no allocation per scan after the first
    cos_.resize(n);
    sin_.resize(n);
    // Evenly over scan_fov_deg, centred on the heading; a full circle leaves
    // out the repeat of the first beam.
    const double fov = options_.scan_fov_deg * std::numbers::pi / 180.0;
    const double full = options_.scan_fov_deg >= 360.0 ? 1.0 : 0.0;
    const double steps = static_cast<double>(n) - 1.0 + full;
    for (std::size_t i = 0; i < n; ++i) {
      const double phi = n == 1 ? 0.0 : fov * (static_cast<double>(i) / steps - 0.5);
      cos_[i] = std::cos(phi);
      sin_[i] = std::sin(phi);
    }
  }
  // The scan's points: every beam that returned within [0, feature_range), at
  // most kMaxPairPoints of them, evenly spread over the scan. A negative range
  // is no return either: no scanner measures one, and a point from a huge
  // negative value would overflow the segments.
  const auto returned = [this](double r) { return r >= 0.0 && r < options_.feature_range; };
  points_.clear();
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i)
    valid += returned(raw(static_cast<Eigen::Index>(i))) ? 1 : 0;
  const std::size_t stride =
      std::max<std::size_t>(1, (valid + kMaxPairPoints - 1) / kMaxPairPoints);
  std::size_t seen = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = raw(static_cast<Eigen::Index>(i));
    if (!returned(r))
      continue;
    if (seen++ % stride == 0)
      points_.push_back({r * cos_[i], r * sin_[i]});
  }
  const auto bins = static_cast<Eigen::Index>(options_.feature_bins);
  out->setZero((leaning ? kPairHarmonics + kLeaningHarmonics : kPairHarmonics) * bins);
  if (points_.size() < 2)
    return;
  // For each pair: its length, binned linearly over [0, feature_range] (longer
  // ones in the last bin), and the harmonics e^{i 2 k theta} of its direction
  // theta (mod pi). A turn by delta multiplies harmonic k by e^{i 2 k delta},
  // so their magnitudes do not change; a small move changes few pairs.
  accum_.assign(static_cast<std::size_t>(2 * kPairHarmonics * bins), 0.0);
  const double scale = static_cast<double>(bins - 1) / options_.feature_range;
  const double last = static_cast<double>(bins - 1);
  const auto nbins = static_cast<std::size_t>(bins);
  const std::size_t top = nbins - 1;
  static_assert(kPairHarmonics == 3, "the loop below writes harmonics 0, 1 and 2");
  for (std::size_t a = 0; a < points_.size(); ++a) {
    for (std::size_t b = a + 1; b < points_.size(); ++b) {
      const double dx = points_[b][0] - points_[a][0];
      const double dy = points_[b][1] - points_[a][1];
      const double rho2 = dx * dx + dy * dy;
      if (!(rho2 > 0.0))
        continue;
      const double rho = std::sqrt(rho2);
      const double c2 = (dx * dx - dy * dy) / rho2;  // cos 2 theta
      const double s2 = 2.0 * dx * dy / rho2;        // sin 2 theta
      const double x = std::min(rho * scale, last);
      const auto lo = static_cast<std::size_t>(x);  // x >= 0: the cast is the floor
      const std::size_t hi = std::min(lo + 1, top);
      const double f = x - static_cast<double>(lo);
      const double g = 1.0 - f;
      // Harmonics 0, 1 and 2: (1, 0), (c2, s2) and their square, as
      // e^{i 2 k theta} = e^{i 2 (k - 1) theta} e^{i 2 theta}.
      const double c4 = c2 * c2 - s2 * s2;
      const double s4 = c2 * s2 + s2 * c2;
      double* h0 = accum_.data();
      double* h1 = h0 + 2 * nbins;
      double* h2 = h1 + 2 * nbins;
      h0[2 * lo] += g;
      h0[2 * hi] += f;
      h1[2 * lo] += g * c2;
      h1[2 * lo + 1] += g * s2;
      h1[2 * hi] += f * c2;
      h1[2 * hi + 1] += f * s2;
      h2[2 * lo] += g * c4;
      h2[2 * lo + 1] += g * s4;
      h2[2 * hi] += f * c4;
      h2[2 * hi + 1] += f * s4;
    }
  }
  const double pairs =
      0.5 * static_cast<double>(points_.size()) * static_cast<double>(points_.size() - 1);
  for (Eigen::Index j = 0; j < kPairHarmonics * bins; ++j) {
    const auto u = static_cast<std::size_t>(2 * j);
    (*out)(j) = std::hypot(accum_[u], accum_[u + 1]) / pairs;
  }
  if (!leaning)
    return;
  // How each length bin's segments lean against the scan's own direction:
  // for harmonics 1 and 2, the part of the bin's sum H(b) across the sum G of
  // all bins, Im(H(b) conj(G)) / |G|. A turn multiplies H(b) and G by the
  // same phase and leaves it as it is; a mirror image conjugates both and
  // flips its sign (the magnitudes above cannot tell a place from its mirror
  // image, which a robot's laser never sees: it is another place). 0 where G
  // is 0.
  for (Eigen::Index k = 1; k <= kLeaningHarmonics; ++k) {
    const double* h = accum_.data() + 2 * static_cast<std::size_t>(k) * nbins;
    double gr = 0.0;
    double gi = 0.0;
    for (std::size_t b = 0; b < nbins; ++b) {
      gr += h[2 * b];
      gi += h[2 * b + 1];
    }
    const double g = std::hypot(gr, gi);
    if (!(g > 0.0))
      continue;
    const Eigen::Index base = (kPairHarmonics + k - 1) * bins;
    for (std::size_t b = 0; b < nbins; ++b) {
      (*out)(base + static_cast<Eigen::Index>(b)) =
          (h[2 * b + 1] * gr - h[2 * b] * gi) / (g * pairs);
    }
  }
}

std::optional<double> ChoosePrecision(const std::vector<Eigen::VectorXd>& samples, double factor) {
  std::vector<double> steps;
  steps.reserve(samples.size());
  for (std::size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].size() != samples[i - 1].size())
      throw std::invalid_argument("samples of unequal dimension");
    steps.push_back((samples[i] - samples[i - 1]).norm());
  }
  // The larger half: a robot that stands still for part of the calibration
  // (steps of sensor noise only) does not shrink p to the noise.
  const auto half = static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), steps.begin() + half, steps.end());
  double sum = 0.0;
  for (auto it = steps.begin() + half; it != steps.end(); ++it)
    sum += *it;
  const auto count = static_cast<double>(steps.end() - (steps.begin() + half));
  if (count == 0.0 || !(sum > 0.0))
    return std::nullopt;
  return factor * sum / count;
}

}  // namespace ratem::clustering
