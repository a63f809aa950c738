#include "config/algorithm_config.h"

#include <charconv>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace ratem::config {
namespace {

// A default value as the key table shows it (shortest round trip).
std::string NumberText(double value) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  if (ec != std::errc())
    return "?";
  std::string text(buffer, end);
  if (text.find_first_of(".eEn") == std::string::npos)
    text += ".0";
  return text;
}

// A key whose value is one of the names `parse` knows, spelled back by `name`.
template <typename E>
void BindChoice(Schema& s, std::string key, E* target, std::optional<E> (*parse)(std::string_view),
                const char* (*name)(E), std::string choices, std::string help) {
  s.BindCustom(
      std::move(key),
      [target, parse, choices](const Value& v) {
        const std::optional<E> value =
            v.kind == Value::Kind::kString ? parse(v.string) : std::nullopt;
        if (!value)
          throw std::invalid_argument("must be " + choices);
        *target = *value;
      },
      std::move(help), "string", std::string("\"") + name(*target) + "\"");
}

// A key that takes a number, which sets *number and clears *automatic, or
// "auto", which sets *automatic.
void BindNumberOrAuto(Schema& s, std::string key, double* number, bool* automatic,
                      std::string problem, std::string help) {
  s.BindCustom(
      std::move(key),
      [number, automatic, problem](const Value& v) {
        if (v.kind == Value::Kind::kString && v.string == "auto") {
          *automatic = true;
        } else if (v.kind == Value::Kind::kFloat || v.kind == Value::Kind::kInteger) {
          *number = v.kind == Value::Kind::kFloat ? v.number : static_cast<double>(v.integer);
          *automatic = false;
        } else {
          throw std::invalid_argument(problem);
        }
      },
      std::move(help), "float or \"auto\"",
      *automatic ? std::string("\"auto\"") : NumberText(*number));
}

}  // namespace

void BindClusteringOptions(Schema& s, clustering::ClusteringOptions* o) {
  s.Bind("clustering.alpha0", &o->alpha0, "adaptation parameter of a new cell, alpha_0 (2)(8)");
  s.Bind("clustering.lambda", &o->lambda, "rank decay lambda of (9)-(11)");
  BindNumberOrAuto(s, "clustering.precision", &o->precision, &o->precision_auto,
                   "must be a distance > 0 or \"auto\"",
                   "precision p: a sample farther than this from every cell inserts one (feature "
                   "units); \"auto\": chosen from the first clustering.auto_samples samples and "
                   "logged");
  s.Bind("clustering.epsilon", &o->epsilon, "the scan stops at m cells within p * epsilon (6)");
  s.Bind("clustering.neighbours", &o->neighbours, "m of (6): cells within p * epsilon to find");
  s.Bind("clustering.h_alpha", &o->h_alpha, "samples for the winner's alpha to halve (11)");
  s.Bind("clustering.h_edge", &o->h_edge,
         "departures (times n_E) for an edge weight to halve (12)");
  s.Bind("clustering.t_edge", &o->t_edge, "edges below this weight are removed (12)");
  s.Bind("clustering.hysteresis", &o->hysteresis,
         "switch the winner only to a cell closer than this times the winner's distance; 1: off");
  s.Bind("clustering.alpha_min", &o->alpha_min,
         "floor of a cell's adaptation rate alpha, so that a cell that keeps winning keeps "
         "adapting; [0, alpha0]");
  s.Bind("clustering.max_cells", &o->max_cells,
         "cell budget: a cell inserted beyond it evicts the cell that won least recently, >= 16");
  BindChoice(s, "clustering.features", &o->features, clustering::ParseFeatures,
             clustering::FeaturesName, clustering::FeaturesChoices(),
             "front end before the clustering: \"raw\" (the samples), \"sorted\" (ranges sorted, "
             "as feature_bins quantiles), \"histogram\" (share of beams per range bin), \"fft\" "
             "(Fourier magnitudes), \"pairs\" (lengths and turn-free direction harmonics of the "
             "segments between the scan's points), \"signed_pairs\" (pairs, and which way each "
             "length's segments lean: a mirror image differs), \"scan_match\" (registration to "
             "keyframes: a cell is a place), \"foreground\" (a fixed sensor: where what moved "
             "against the static scene is); docs/design.md 3c");
  s.Bind("clustering.feature_bins", &o->feature_bins,
         "values per sample of the sorted, histogram and fft front ends; pairs: length bins "
         "(3 harmonics each; signed_pairs 5 values each), [2, 4096]");
  s.Bind("clustering.feature_range", &o->feature_range,
         "histogram: ranges are binned over [0, this]; (signed_)pairs: beams beyond it are no "
         "return and segments are binned over [0, this] (sample units), > 0");
  s.Bind("clustering.scan_fov_deg", &o->scan_fov_deg,
         "pairs and signed_pairs: the angle the beams span, first to last (360: a full circle), "
         "degrees in (0, 360]");
  s.Bind(
      "clustering.auto_samples", &o->auto_samples,
      "precision = \"auto\": samples whose steps choose p (their events come once it is chosen), "
      "[10, 10000]");
  s.Bind("clustering.auto_factor", &o->auto_factor,
         "precision = \"auto\": p is this times the mean of the larger half of the steps "
         "between consecutive samples, > 0");
  BindChoice(s, "clustering.search", &o->search, clustering::ParseSearch, clustering::SearchName,
             "\"partial\" or \"exact\"",
             "\"partial\" (realtime ordering, E7) or \"exact\" (reference)");
  s.Bind("clustering.place_radius_m", &o->place_radius_m,
         "scan_match: a scan joins a cell whose keyframe it aligns to within this translation, "
         "metres in (0, 10] (the place radius; clustering.precision is not used)");
  s.Bind("clustering.match_window_m", &o->match_window_m,
         "scan_match: translations searched, +- metres, [place_radius_m, 5]");
  s.Bind("clustering.match_window_deg", &o->match_window_deg,
         "scan_match: rotations searched, +- degrees, (0, 180]");
  BindNumberOrAuto(s, "clustering.match_inliers", &o->match_inliers, &o->match_inliers_auto,
                   "must be a share in [0, 1] or \"auto\"",
                   "scan_match: a match must leave at least this share of the scan's points within "
                   "0.1 m of the keyframe; \"auto\": match_auto_factor times the median share of "
                   "the first match_auto_scans scans' matches to the scan before, logged");
  s.Bind("clustering.match_auto_scans", &o->match_auto_scans,
         "scan_match, match_inliers = \"auto\": scans that choose the floor (their events come "
         "once it is chosen), [3, 10000]");
  s.Bind("clustering.match_auto_factor", &o->match_auto_factor,
         "scan_match, match_inliers = \"auto\": the floor is this times the median, (0, 1]");
  s.Bind("clustering.match_free_space", &o->match_free_space,
         "scan_match: at least this share of both scans' judged returns agree with the other's "
         "ranges (not seen through), overall and along the weakest direction, [0, 1]");
  s.Bind("clustering.match_ambiguity", &o->match_ambiguity,
         "scan_match: a search without continuity is refused when an offset 0.6 m or more from "
         "the best scores more than this share of it, (0, 1]");
  s.Bind("clustering.match_candidates", &o->match_candidates,
         "scan_match: cells taken from the descriptor index per search, [1, 100]");
  s.Bind("clustering.match_cache", &o->match_cache,
         "scan_match: keyframes whose search structures are kept (the others are rebuilt when "
         "used), [4, 100000]");
  const auto geometry_key = [&](const char* key, double* target, const char* help) {
    s.BindCustom(
        key,
        [target](const Value& v) {
          if (v.kind == Value::Kind::kFloat)
            *target = v.number;
          else if (v.kind == Value::Kind::kInteger)
            *target = static_cast<double>(v.integer);
          else
            throw std::invalid_argument("must be a number");
        },
        help, "float", "unset");
  };
  geometry_key(
      "clustering.scan_first_angle_deg", &o->scan_first_angle_deg,
      "scan_match, foreground: the first beam's angle, degrees (x ahead, counter-clockwise; "
      "unset: each sample carries its geometry; set all three scan_ keys or none)");
  geometry_key("clustering.scan_increment_deg", &o->scan_increment_deg,
               "scan_match, foreground: the angle between consecutive beams, degrees, nonzero");
  geometry_key("clustering.scan_max_range_m", &o->scan_max_range_m,
               "scan_match, foreground: a range at or beyond this is no return, metres");
  s.Bind("clustering.foreground_margin_m", &o->foreground_margin_m,
         "foreground: a beam nearer than the background by more than this is foreground, metres");
  s.Bind("clustering.foreground_adopt_samples", &o->foreground_adopt_samples,
         "foreground: a foreground beam that holds one range this many samples becomes "
         "background, [1, 1000000]");
}

void BindMappingOptions(Schema& s, mapping::MappingOptions* m, mapping::FusionOptions* f) {
  s.Bind("mapping.c_a", &m->c_a, "amplification factor c_a of (16), > 1");
  s.Bind("mapping.epsilon", &m->epsilon, "self-activation epsilon of (16)");
  s.Bind("mapping.alpha_high", &m->alpha_high, "activity that counts as recognition");
  s.Bind("mapping.alpha_low", &m->alpha_low, "activity below which a receptor is inactive");
  s.Bind("mapping.lambda0", &m->lambda0, "learning rate of a new edge");
  s.Bind("mapping.c_lambda", &m->c_lambda, "learning-rate decay per adaptation (23)");
  s.Bind("mapping.lambda_min", &m->lambda_min, "floor of an edge's learning rate (E12)");
  s.Bind("mapping.c_d", &m->c_d, "decay of sibling output edges (24)");
  s.Bind("mapping.t_pmax_s", &m->t_pmax_s, "floor of an edge's tolerance sigma, seconds (21)");
  s.Bind("mapping.sigma0_factor", &m->sigma0_factor,
         "a new edge's sigma is max(t_pmax_s, sigma0_factor * delay)");
  s.Bind("mapping.c_t", &m->c_t, "speed of the time-warp adaptation");
  s.Bind("mapping.tau_min", &m->tau_min,
         "lower bound of the time-warp factor tau (a stream up to 1/tau_min times slower), (0, 1]");
  s.Bind("mapping.tau_max", &m->tau_max,
         "upper bound of the time-warp factor tau (a stream up to tau_max times faster), [1, 100]");
  s.Bind("mapping.predict_strongest_wave", &m->predict_strongest_wave,
         "predict the receptor of the predicted event with the strongest wave (docs/design.md 3a)");
  s.Bind("mapping.predict_fallback", &m->predict_fallback,
         "when the winner knows no successor, predict from the other receptors of its event, or "
         "keep a prediction whose wave can still arrive (docs/design.md 3a)");
  s.Bind("mapping.repair_chains", &m->repair_chains,
         "decay and predict from every receptor at alpha_high, and link the previous winner to a "
         "winner it had no edge to, so that one late event does not cost predictions for good "
         "(docs/design.md 3a)");
  s.Bind("mapping.edge_min_weight", &m->edge_min_weight,
         "internal and cross edges whose weight falls below this are removed, [0, 1)");
  s.Bind("mapping.max_receptors", &m->max_receptors,
         "receptor budget: beyond it the least recently active receptor is evicted, >= 16");
  s.Bind("mapping.max_edges", &m->max_edges,
         "edge budget (internal and cross): beyond it the least recently used edge is evicted, "
         ">= 16");
  s.Bind("mapping.consolidate", &m->consolidate,
         "merge receptors of one event that fire in the same context, and let an existing one "
         "take an event instead of a new duplicate (docs/design.md 3a)");
  s.Bind("mapping.context_depth", &m->context_depth,
         "high-order context: how many receptors back a chain may be split so that what follows "
         "a receptor depends on what led to it; 0: first-order, [0, 64] (docs/design.md 3b)");
  s.Bind("mapping.forecast_practice", &m->forecast_practice,
         "the forecast of the next event is the predicted receptor's once the winner's most "
         "practised output edge was adapted this often, before that the event the winner's "
         "event's receptors support most; 0: always the predicted receptor's, [0, 64] "
         "(docs/design.md 3e)");
  s.Bind("fusion.c_l", &f->c_l, "limit of the cross-edge support gamma (19)");
  s.Bind("fusion.c_m", &f->c_m, "modalities at which the cross-edge support saturates (19)");
  s.Bind("fusion.max_modalities", &f->max_modalities,
         "remote modalities kept; a new one beyond this evicts the one heard least recently, "
         "[1, 1024]");
}

}  // namespace ratem::config
