#include "clustering/clustering_options.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <string>

#include "common/options_error.h"

namespace ratem::clustering {

bool HasGeometry(const ClusteringOptions& options) {
  return !std::isnan(options.scan_first_angle_deg) && !std::isnan(options.scan_increment_deg) &&
         !std::isnan(options.scan_max_range_m);
}

const char* FeaturesName(Features features) {
  return NameOf(features);
}

std::optional<Features> ParseFeatures(std::string_view name) {
  return ParseName<Features>(name);
}

std::string FeaturesChoices() {
  return ChoicesOf<Features>();
}

namespace {

using O = ClusteringOptions;

bool IsPairs(const O& o) {
  return o.features == Features::kPairs || o.features == Features::kSignedPairs;
}

// Each rule below says when its key enters the snapshot fingerprint. Format 4
// brought the front end and "auto": raw features keep the format-3
// fingerprint (features implied). scan_fov_deg came after pairs first shipped
// at 180 degrees, so that value is implied. Format 5 brought scan_match and
// foreground, whose keys enter only with them. The keyframes carry their beam
// geometry; a configured one enters, else it is implied for the front ends
// that use it.
Enters NotRaw(const O& o, std::uint32_t) {
  return o.features == Features::kRaw ? Enters::kNo : Enters::kYes;
}
Enters FeaturesRule(const O& o, std::uint32_t) {
  return o.features == Features::kRaw ? Enters::kImplied : Enters::kYes;
}
Enters RangeBinned(const O& o, std::uint32_t) {
  return o.features == Features::kHistogram || IsPairs(o) ? Enters::kYes : Enters::kNo;
}
Enters FieldOfView(const O& o, std::uint32_t) {
  if (!IsPairs(o))
    return Enters::kNo;
  return o.scan_fov_deg == 180.0 ? Enters::kImplied : Enters::kYes;
}
Enters PrecisionAuto(const O& o, std::uint32_t) {
  return o.precision_auto ? Enters::kYes : Enters::kNo;
}
Enters ScanMatch(const O& o, std::uint32_t) {
  return o.features == Features::kScanMatch ? Enters::kYes : Enters::kNo;
}
Enters InliersAuto(const O& o, std::uint32_t) {
  return o.features == Features::kScanMatch && o.match_inliers_auto ? Enters::kYes : Enters::kNo;
}
Enters Foreground(const O& o, std::uint32_t) {
  return o.features == Features::kForeground ? Enters::kYes : Enters::kNo;
}
Enters Geometry(const O& o, std::uint32_t) {
  if (HasGeometry(o))
    return Enters::kYes;
  return o.features == Features::kScanMatch || o.features == Features::kForeground
             ? Enters::kImplied
             : Enters::kNo;
}

constexpr auto& FeaturesOf = MemberName<&O::features>;
constexpr auto& SetFeatures = SetMemberByName<&O::features>;
constexpr auto& SearchOf = MemberName<&O::search>;
constexpr auto& SetSearch = SetMemberByName<&O::search>;
constexpr auto& SearchChoices = ChoicesOf<Search>;

// Budgets (max_cells, match_cache) have no fingerprint rule: they bound what
// is kept, not what is learned. The order is the fingerprint's.
const OptionSpec<O> kTable[] = {
    {"clustering.alpha0", FloatField<O>{&O::alpha0}, Range::OpenClosed(0, 1),
     "adaptation parameter of a new cell, alpha_0 (2)(8)", &Always<O>},
    {"clustering.lambda", FloatField<O>{&O::lambda}, Range::Above(0),
     "rank decay lambda of (9)-(11)", &Always<O>},
    {"clustering.precision", FloatOrAutoField<O>{&O::precision, &O::precision_auto},
     Range::Above(0),
     "precision p: a sample farther than this from every cell inserts one (feature units); "
     "\"auto\": chosen from the first clustering.auto_samples samples and logged",
     &Always<O>},
    {"clustering.epsilon", FloatField<O>{&O::epsilon}, Range::AtLeast(1),
     "the scan stops at m cells within p * epsilon (6)", &Always<O>},
    {"clustering.neighbours", IntField<O>{&O::neighbours}, Range::AtLeast(1),
     "m of (6): cells within p * epsilon to find", &Always<O>},
    {"clustering.h_alpha", FloatField<O>{&O::h_alpha}, Range::Above(0),
     "samples for the winner's alpha to halve (11)", &Always<O>},
    {"clustering.h_edge", FloatField<O>{&O::h_edge}, Range::Above(0),
     "departures (times n_E) for an edge weight to halve (12)", &Always<O>},
    {"clustering.t_edge", FloatField<O>{&O::t_edge}, Range::Open(0, 1),
     "edges below this weight are removed (12)", &Always<O>},
    {"clustering.search", ChoiceField<O>{&SearchOf, &SetSearch, &SearchChoices}, Range::Any(),
     "\"partial\" (realtime ordering, E7) or \"exact\" (reference)", &Always<O>},
    {"clustering.hysteresis", FloatField<O>{&O::hysteresis}, Range::OpenClosed(0, 1),
     "switch the winner only to a cell closer than this times the winner's distance; 1: off",
     &Always<O>},
    {"clustering.alpha_min", FloatField<O>{&O::alpha_min}, Range::Closed(0, 1),
     "floor of a cell's adaptation rate alpha, so that a cell that keeps winning keeps "
     "adapting; at most clustering.alpha0",
     &Since<O, 2>},
    {"clustering.max_cells", IntField<O>{&O::max_cells}, Range::AtLeast(16),
     "cell budget: a cell inserted beyond it evicts the cell that won least recently", nullptr},
    {"clustering.features", ChoiceField<O>{&FeaturesOf, &SetFeatures, &FeaturesChoices},
     Range::Any(),
     "front end before the clustering: \"raw\" (the samples), \"sorted\" (ranges sorted, as "
     "feature_bins quantiles), \"histogram\" (share of beams per range bin), \"fft\" (Fourier "
     "magnitudes), \"pairs\" (lengths and turn-free direction harmonics of the segments between "
     "the scan's points), \"signed_pairs\" (pairs, and which way each length's segments lean: a "
     "mirror image differs), \"scan_match\" (registration to keyframes: a cell is a place), "
     "\"foreground\" (a fixed sensor: where what moved against the static scene is); "
     "docs/design.md 3c",
     &FeaturesRule},
    {"clustering.feature_bins", IntField<O>{&O::feature_bins}, Range::Closed(2, 4096),
     "values per sample of the sorted, histogram and fft front ends; pairs: length bins (3 "
     "harmonics each; signed_pairs 5 values each)",
     &NotRaw},
    {"clustering.feature_range", FloatField<O>{&O::feature_range}, Range::Above(0),
     "histogram: ranges are binned over [0, this]; (signed_)pairs: beams beyond it are no return "
     "and segments are binned over [0, this] (sample units)",
     &RangeBinned},
    {"clustering.scan_fov_deg", FloatField<O>{&O::scan_fov_deg},
     Range::OpenClosed(0, 360, "degrees"),
     "pairs and signed_pairs: the angle the beams span, first to last (360: a full circle)",
     &FieldOfView},
    {"clustering.auto_samples", IntField<O>{&O::auto_samples}, Range::Closed(10, 10000),
     "precision = \"auto\": samples whose steps choose p (their events come once it is chosen)",
     &PrecisionAuto},
    {"clustering.auto_factor", FloatField<O>{&O::auto_factor}, Range::Above(0),
     "precision = \"auto\": p is this times the mean of the larger half of the steps between "
     "consecutive samples",
     &PrecisionAuto},
    {"clustering.place_radius_m", FloatField<O>{&O::place_radius_m},
     Range::OpenClosed(0, 10, "metres"),
     "scan_match: a scan joins a cell whose keyframe it aligns to within this translation (the "
     "place radius; clustering.precision is not used)",
     &ScanMatch},
    {"clustering.match_window_m", FloatField<O>{&O::match_window_m},
     Range::OpenClosed(0, 5, "metres"),
     "scan_match: translations searched, +- metres, at least clustering.place_radius_m",
     &ScanMatch},
    {"clustering.match_window_deg", FloatField<O>{&O::match_window_deg},
     Range::OpenClosed(0, 180, "degrees"), "scan_match: rotations searched, +- degrees",
     &ScanMatch},
    {"clustering.match_inliers", FloatOrAutoField<O>{&O::match_inliers, &O::match_inliers_auto},
     Range::Closed(0, 1),
     "scan_match: a match must leave at least this share of the scan's points within 0.1 m of "
     "the keyframe; \"auto\": match_auto_factor times the median share of the first "
     "match_auto_scans scans' matches to the scan before, logged",
     &ScanMatch},
    {"clustering.match_auto_scans", IntField<O>{&O::match_auto_scans}, Range::Closed(3, 10000),
     "scan_match, match_inliers = \"auto\": scans that choose the floor (their events come once "
     "it is chosen)",
     &InliersAuto},
    {"clustering.match_auto_factor", FloatField<O>{&O::match_auto_factor}, Range::OpenClosed(0, 1),
     "scan_match, match_inliers = \"auto\": the floor is this times the median", &InliersAuto},
    {"clustering.match_free_space", FloatField<O>{&O::match_free_space}, Range::Closed(0, 1),
     "scan_match: at least this share of both scans' judged returns agree with the other's "
     "ranges (not seen through), overall and along the weakest direction",
     &ScanMatch},
    {"clustering.match_ambiguity", FloatField<O>{&O::match_ambiguity}, Range::OpenClosed(0, 1),
     "scan_match: a search without continuity is refused when an offset 0.6 m or more from the "
     "best scores more than this share of it",
     &ScanMatch},
    {"clustering.match_candidates", IntField<O>{&O::match_candidates}, Range::Closed(1, 100),
     "scan_match: cells taken from the descriptor index per search", &ScanMatch},
    {"clustering.match_cache", IntField<O>{&O::match_cache}, Range::Closed(4, 100000),
     "scan_match: keyframes whose search structures are kept (the others are rebuilt when used)",
     nullptr},
    {"clustering.foreground_margin_m", FloatField<O>{&O::foreground_margin_m},
     Range::OpenClosed(0, 10, "metres"),
     "foreground: a beam nearer than the background by more than this is foreground", &Foreground},
    {"clustering.foreground_adopt_samples", IntField<O>{&O::foreground_adopt_samples},
     Range::Closed(1, 1000000),
     "foreground: a foreground beam that holds one range this many samples becomes background",
     &Foreground},
    {"clustering.scan_first_angle_deg", OptionalFloatField<O>{&O::scan_first_angle_deg},
     Range::Closed(-360, 360, "degrees"),
     "scan_match, foreground: the first beam's angle (x ahead, counter-clockwise; unset: each "
     "sample carries its geometry; set all three scan_ keys or none)",
     &Geometry},
    {"clustering.scan_increment_deg", OptionalFloatField<O>{&O::scan_increment_deg},
     Range::Closed(-360, 360, "degrees"),
     "scan_match, foreground: the angle between consecutive beams, nonzero", &Geometry},
    {"clustering.scan_max_range_m", OptionalFloatField<O>{&O::scan_max_range_m},
     Range::OpenClosed(0.01, 1000, "metres"),
     "scan_match, foreground: a range at or beyond this is no return", &Geometry},
};

// Names every member of ClusteringOptions, so that a new one fails to compile
// here until the table above (and this list) has it; the two "auto" flags
// belong to their FloatOrAuto keys.
[[maybe_unused]] void EveryMemberIsInTheTable(const O& o) {
  [[maybe_unused]] const auto& [alpha0, lambda, precision, epsilon, neighbours, h_alpha, h_edge,
                                t_edge, search, hysteresis, alpha_min, max_cells, features,
                                feature_bins, feature_range, scan_fov_deg, precision_auto,
                                auto_samples, auto_factor, place_radius_m, match_window_m,
                                match_window_deg, match_inliers, match_inliers_auto,
                                match_auto_scans, match_auto_factor, match_free_space,
                                match_ambiguity, match_candidates, match_cache,
                                scan_first_angle_deg, scan_increment_deg, scan_max_range_m,
                                foreground_margin_m, foreground_adopt_samples] = o;
  static_assert(std::size(kTable) == 35 - 2);
}

}  // namespace

OptionTable<ClusteringOptions> ClusteringOptionTable() {
  return kTable;
}

void Validate(const ClusteringOptions& options) {
  ValidateRanges(ClusteringOptionTable(), options);
  Require(options.alpha_min <= options.alpha0, "clustering.alpha_min",
          "must be in [0, clustering.alpha0]", options.alpha_min);
  Require(options.match_window_m >= options.place_radius_m, "clustering.match_window_m",
          "must be in [clustering.place_radius_m, 5] metres", options.match_window_m);
  const int set = (std::isnan(options.scan_first_angle_deg) ? 0 : 1) +
                  (std::isnan(options.scan_increment_deg) ? 0 : 1) +
                  (std::isnan(options.scan_max_range_m) ? 0 : 1);
  Require(set == 0 || set == 3, "clustering.scan_increment_deg",
          "the beam geometry needs all of clustering.scan_first_angle_deg, scan_increment_deg "
          "and scan_max_range_m, or none (keys set)",
          set);
  Require(set != 3 || options.scan_increment_deg != 0.0, "clustering.scan_increment_deg",
          "must be a nonzero angle in [-360, 360] degrees", options.scan_increment_deg);
}

}  // namespace ratem::clustering
