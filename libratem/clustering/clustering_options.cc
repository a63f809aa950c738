#include "clustering/clustering_options.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "common/options_error.h"

namespace ratem::clustering {
namespace {

constexpr Features kAllFeatures[] = {
    Features::kRaw,   Features::kSorted,      Features::kHistogram, Features::kFft,
    Features::kPairs, Features::kSignedPairs, Features::kScanMatch, Features::kForeground};

}  // namespace

void Validate(const ClusteringOptions& options) {
  Require(std::isfinite(options.alpha0) && options.alpha0 > 0.0 && options.alpha0 <= 1.0,
          "clustering.alpha0", "must be in (0, 1]", options.alpha0);
  Require(std::isfinite(options.lambda) && options.lambda > 0.0, "clustering.lambda",
          "must be a finite number > 0", options.lambda);
  Require(std::isfinite(options.precision) && options.precision > 0.0, "clustering.precision",
          "must be a finite distance > 0", options.precision);
  Require(std::isfinite(options.epsilon) && options.epsilon >= 1.0, "clustering.epsilon",
          "must be a finite number >= 1", options.epsilon);
  Require(options.neighbours >= 1, "clustering.neighbours", "must be at least 1",
          options.neighbours);
  Require(std::isfinite(options.h_alpha) && options.h_alpha > 0.0, "clustering.h_alpha",
          "must be a finite number of samples > 0", options.h_alpha);
  Require(std::isfinite(options.h_edge) && options.h_edge > 0.0, "clustering.h_edge",
          "must be a finite number of departures > 0", options.h_edge);
  Require(std::isfinite(options.t_edge) && options.t_edge > 0.0 && options.t_edge < 1.0,
          "clustering.t_edge", "must be in (0, 1)", options.t_edge);
  Require(
      std::isfinite(options.hysteresis) && options.hysteresis > 0.0 && options.hysteresis <= 1.0,
      "clustering.hysteresis", "must be in (0, 1]", options.hysteresis);
  Require(std::isfinite(options.alpha_min) && options.alpha_min >= 0.0 &&
              options.alpha_min <= options.alpha0,
          "clustering.alpha_min", "must be in [0, clustering.alpha0]", options.alpha_min);
  Require(options.max_cells >= 16, "clustering.max_cells", "must be at least 16",
          options.max_cells);
  Require(options.search == Search::kPartial || options.search == Search::kExact,
          "clustering.search", "must be \"partial\" or \"exact\"",
          static_cast<int>(options.search));
  Require(std::find(std::begin(kAllFeatures), std::end(kAllFeatures), options.features) !=
              std::end(kAllFeatures),
          "clustering.features", "must be " + FeaturesChoices(),
          static_cast<int>(options.features));
  Require(options.feature_bins >= 2 && options.feature_bins <= 4096, "clustering.feature_bins",
          "must be in [2, 4096]", options.feature_bins);
  Require(std::isfinite(options.feature_range) && options.feature_range > 0.0,
          "clustering.feature_range", "must be a finite range > 0", options.feature_range);
  Require(std::isfinite(options.scan_fov_deg) && options.scan_fov_deg > 0.0 &&
              options.scan_fov_deg <= 360.0,
          "clustering.scan_fov_deg", "must be an angle in (0, 360] degrees", options.scan_fov_deg);
  Require(options.auto_samples >= 10 && options.auto_samples <= 10000, "clustering.auto_samples",
          "must be in [10, 10000]", options.auto_samples);
  Require(std::isfinite(options.auto_factor) && options.auto_factor > 0.0, "clustering.auto_factor",
          "must be a finite number > 0", options.auto_factor);
  const auto in = [](double v, double lo, double hi) {
    return std::isfinite(v) && v > lo && v <= hi;
  };
  Require(in(options.place_radius_m, 0.0, 10.0), "clustering.place_radius_m",
          "must be in (0, 10] metres", options.place_radius_m);
  Require(std::isfinite(options.match_window_m) &&
              options.match_window_m >= options.place_radius_m && options.match_window_m <= 5.0,
          "clustering.match_window_m", "must be in [clustering.place_radius_m, 5] metres",
          options.match_window_m);
  Require(in(options.match_window_deg, 0.0, 180.0), "clustering.match_window_deg",
          "must be in (0, 180] degrees", options.match_window_deg);
  Require(std::isfinite(options.match_inliers) && options.match_inliers >= 0.0 &&
              options.match_inliers <= 1.0,
          "clustering.match_inliers", "must be a share in [0, 1] or \"auto\"",
          options.match_inliers);
  Require(options.match_auto_scans >= 3 && options.match_auto_scans <= 10000,
          "clustering.match_auto_scans", "must be in [3, 10000]", options.match_auto_scans);
  Require(in(options.match_auto_factor, 0.0, 1.0), "clustering.match_auto_factor",
          "must be in (0, 1]", options.match_auto_factor);
  Require(std::isfinite(options.match_free_space) && options.match_free_space >= 0.0 &&
              options.match_free_space <= 1.0,
          "clustering.match_free_space", "must be a share in [0, 1]", options.match_free_space);
  Require(in(options.match_ambiguity, 0.0, 1.0), "clustering.match_ambiguity", "must be in (0, 1]",
          options.match_ambiguity);
  Require(options.match_candidates >= 1 && options.match_candidates <= 100,
          "clustering.match_candidates", "must be in [1, 100]", options.match_candidates);
  Require(options.match_cache >= 4 && options.match_cache <= 100000, "clustering.match_cache",
          "must be in [4, 100000]", options.match_cache);
  const int set = (std::isnan(options.scan_first_angle_deg) ? 0 : 1) +
                  (std::isnan(options.scan_increment_deg) ? 0 : 1) +
                  (std::isnan(options.scan_max_range_m) ? 0 : 1);
  Require(set == 0 || set == 3, "clustering.scan_increment_deg",
          "the beam geometry needs all of clustering.scan_first_angle_deg, scan_increment_deg "
          "and scan_max_range_m, or none (keys set)",
          set);
  if (set == 3) {
    Require(std::isfinite(options.scan_first_angle_deg) &&
                std::abs(options.scan_first_angle_deg) <= 360.0,
            "clustering.scan_first_angle_deg", "must be an angle in [-360, 360] degrees",
            options.scan_first_angle_deg);
    Require(std::isfinite(options.scan_increment_deg) && options.scan_increment_deg != 0.0 &&
                std::abs(options.scan_increment_deg) <= 360.0,
            "clustering.scan_increment_deg", "must be a nonzero angle in [-360, 360] degrees",
            options.scan_increment_deg);
    Require(in(options.scan_max_range_m, 0.01, 1000.0), "clustering.scan_max_range_m",
            "must be in (0.01, 1000] metres", options.scan_max_range_m);
  }
  Require(in(options.foreground_margin_m, 0.0, 10.0), "clustering.foreground_margin_m",
          "must be in (0, 10] metres", options.foreground_margin_m);
  Require(options.foreground_adopt_samples >= 1 && options.foreground_adopt_samples <= 1000000,
          "clustering.foreground_adopt_samples", "must be in [1, 1000000]",
          options.foreground_adopt_samples);
}

bool HasGeometry(const ClusteringOptions& options) {
  return !std::isnan(options.scan_first_angle_deg) && !std::isnan(options.scan_increment_deg) &&
         !std::isnan(options.scan_max_range_m);
}

const char* FeaturesName(Features features) {
  switch (features) {
    case Features::kRaw:
      return "raw";
    case Features::kSorted:
      return "sorted";
    case Features::kHistogram:
      return "histogram";
    case Features::kFft:
      return "fft";
    case Features::kPairs:
      return "pairs";
    case Features::kSignedPairs:
      return "signed_pairs";
    case Features::kScanMatch:
      return "scan_match";
    case Features::kForeground:
      return "foreground";
  }
  return "unknown";
}

std::optional<Features> ParseFeatures(std::string_view name) {
  for (const Features f : kAllFeatures) {
    if (name == FeaturesName(f))
      return f;
  }
  return std::nullopt;
}

std::string FeaturesChoices() {
  std::string text;
  const std::size_t n = std::size(kAllFeatures);
  for (std::size_t i = 0; i < n; ++i) {
    text += i == 0 ? "" : i + 1 == n ? " or " : ", ";
    text += std::string("\"") + FeaturesName(kAllFeatures[i]) + "\"";
  }
  return text;
}

const char* SearchName(Search search) {
  switch (search) {
    case Search::kPartial:
      return "partial";
    case Search::kExact:
      return "exact";
  }
  return "unknown";
}

std::optional<Search> ParseSearch(std::string_view name) {
  if (name == "partial") {
    return Search::kPartial;
  }
  if (name == "exact") {
    return Search::kExact;
  }
  return std::nullopt;
}

}  // namespace ratem::clustering
