#pragma once

#include <limits>
#include <optional>
#include <string>
#include <string_view>

#include "common/enum_names.h"
#include "common/option_table.h"

namespace ratem::clustering {

// How the cells are searched for the one closest to a sample (docs/design.md E7).
enum class Search {
  kPartial,  // the realtime partial ordering of the paper, (4)-(7)
  kExact,    // every distance and a full sort: the reference
};

// The front end before the clustering (front_end.h, docs/design.md 3c).
enum class Features {
  kRaw,          // the sample as it came
  kSorted,       // the ranges sorted, as feature_bins quantiles
  kHistogram,    // the share of beams per range bin over [0, feature_range]
  kFft,          // magnitudes of the first feature_bins Fourier coefficients
  kPairs,        // relations between the scan's points: length x direction harmonics
  kSignedPairs,  // pairs, and which way each length's segments lean: a mirror image differs
  kScanMatch,    // registration to keyframes: a cell is a place (place_clustering.h)
  kForeground,   // a fixed sensor: where what moved against the static background is
};

}  // namespace ratem::clustering

namespace ratem {

// The config spellings of the front ends and search modes (common/enum_names.h).
template <>
struct EnumNames<clustering::Features> {
  static constexpr EnumName<clustering::Features> kNames[] = {
      {clustering::Features::kRaw, "raw"},
      {clustering::Features::kSorted, "sorted"},
      {clustering::Features::kHistogram, "histogram"},
      {clustering::Features::kFft, "fft"},
      {clustering::Features::kPairs, "pairs"},
      {clustering::Features::kSignedPairs, "signed_pairs"},
      {clustering::Features::kScanMatch, "scan_match"},
      {clustering::Features::kForeground, "foreground"},
  };
};
template <>
struct EnumNames<clustering::Search> {
  static constexpr EnumName<clustering::Search> kNames[] = {
      {clustering::Search::kPartial, "partial"},
      {clustering::Search::kExact, "exact"},
  };
};

}  // namespace ratem

namespace ratem::clustering {

// Parameters of the sensor clustering (paper 2-1). Field names are the config
// keys of section [clustering]; distances are in the units of the samples.
struct ClusteringOptions {
  double alpha0 = 0.1;     // adaptation rate alpha_0 of a new cell, (2) (8); in (0, 1]
  double lambda = 1.0;     // rank decay lambda of (9)-(11); > 0
  double precision = 1.0;  // p: a sample farther than p from every cell makes a new one (7)
  double epsilon = 1.5;    // the scan stops after `neighbours` cells within p * epsilon (6); >= 1
  int neighbours = 3;      // m of (6); >= 1
  double h_alpha = 100.0;  // samples in which the winner's alpha halves (11); > 0
  double h_edge = 20.0;    // h_E of (12): an edge not taken halves in h_E * n_E departures; > 0
  double t_edge = 0.05;    // t_E: edges whose weight drops below it are removed; in (0, 1)
  Search search = Search::kPartial;
  // Not in the paper (docs/notes/reading.md, "What real streams do"): the winner changes
  // only when the new closest cell is closer than hysteresis times the
  // previous winner's distance. 1 = the paper's rule; in (0, 1].
  double hysteresis = 1.0;
  // Floor of a cell's adaptation rate alpha: a cell that keeps winning keeps
  // following its samples instead of decaying to 0 and freezing. In
  // [0, alpha0].
  double alpha_min = 0.001;
  // Cell budget: a cell inserted beyond it evicts the cell that won least
  // recently (never the winner); its events never come again. >= 16.
  int max_cells = 20000;
  // The front end: what the cells are made of. raw = the paper's samples.
  Features features = Features::kRaw;
  int feature_bins = 32;        // values per sample for sorted, histogram, fft (pairs: 3 times
                                // as many, signed_pairs 5 times); [2, 4096]
  double feature_range = 10.0;  // histogram: ranges binned over [0, this]; pairs: farther beams
                                // are no return, segments binned over [0, this]; > 0
  // pairs: the angle the beams span, first to last, in degrees; the beams are
  // evenly spaced over it. 360: a full circle, the last beam one step before
  // the first. (0, 360].
  double scan_fov_deg = 180.0;
  // clustering.precision = "auto": p is chosen from the first `auto_samples`
  // samples' features, `auto_factor` times the mean of the larger half of the
  // steps between consecutive samples (ChoosePrecision); `precision` is then
  // unused.
  bool precision_auto = false;
  int auto_samples = 300;    // [10, 10000]
  double auto_factor = 1.0;  // > 0

  // features = scan_match (docs/design.md, "Places"). A scan joins the cell
  // whose keyframe it aligns to with a translation of at most
  // place_radius_m; `precision` is not used.
  double place_radius_m = 1.0;     // (0, 10]
  double match_window_m = 1.5;     // translation searched, +- metres; [place_radius_m, 5]
  double match_window_deg = 45.0;  // rotation searched, +- degrees; (0, 180]
  // The inlier floor: a match leaves at least this share of the scan's
  // points within scan::kInlierDistance of the keyframe. With
  // match_inliers_auto, match_auto_factor times the median share of the
  // first match_auto_scans scans' matches to their predecessors.
  double match_inliers = 0.7;  // [0, 1]
  bool match_inliers_auto = true;
  int match_auto_scans = 100;      // [3, 10000]
  double match_auto_factor = 0.8;  // (0, 1]
  double match_free_space = 0.9;   // the free-space and weak-axis agreement floor, [0, 1]
  double match_ambiguity = 0.85;   // the second peak's ceiling, (0, 1]
  int match_candidates = 10;       // cells taken from the descriptor index per search, [1, 100]
  int match_cache = 128;           // keyframes whose search structures are kept, [4, 100000]

  // The beam geometry of range scans (scan_match, foreground): beam i at
  // scan_first_angle_deg + i * scan_increment_deg; a range at or beyond
  // scan_max_range_m is no return. NaN (the default, not settable): each
  // sample must carry its geometry. Set all three or none.
  double scan_first_angle_deg = std::numeric_limits<double>::quiet_NaN();
  double scan_increment_deg = std::numeric_limits<double>::quiet_NaN();
  double scan_max_range_m = std::numeric_limits<double>::quiet_NaN();

  // features = foreground: a beam nearer than the background by more than
  // foreground_margin_m is foreground; a foreground beam that stays at one
  // range for foreground_adopt_samples samples becomes background.
  double foreground_margin_m = 0.15;   // (0, 10]
  int foreground_adopt_samples = 150;  // [1, 1000000]
};

// Whether `options` set the beam geometry (all three keys).
bool HasGeometry(const ClusteringOptions& options);

// The keys of section [clustering], one per option (the precision_auto and
// match_inliers_auto flags are the "auto" of their keys), in the order of the
// snapshot fingerprint: the one declaration of each option's key, range, help
// and fingerprint rule (common/option_table.h).
OptionTable<ClusteringOptions> ClusteringOptionTable();

// Returns normally if every parameter is in its range (the table's) and the
// ranges that depend on other parameters hold; otherwise throws
// ratem::OptionsError naming the parameter, e.g. "clustering.precision".
void Validate(const ClusteringOptions& options);

// The config spelling of `features`: "raw", "sorted", "histogram", "fft", "pairs" or
// "signed_pairs".
const char* FeaturesName(Features features);

// The front end spelled `name`; nullopt for any other string.
std::optional<Features> ParseFeatures(std::string_view name);

// Every spelling, quoted, for messages: "\"raw\", \"sorted\", ... or \"signed_pairs\"".
std::string FeaturesChoices();

// The spellings of a Search: NameOf, ParseName<Search> and ChoicesOf<Search>
// (common/enum_names.h).

}  // namespace ratem::clustering
