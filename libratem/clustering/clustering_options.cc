#include "clustering/clustering_options.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <string>

#include "common/options_error.h"

namespace ratem::clustering {
namespace {

constexpr Features kAllFeatures[] = {Features::kRaw, Features::kSorted, Features::kHistogram,
                                     Features::kFft, Features::kPairs,  Features::kSignedPairs};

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
