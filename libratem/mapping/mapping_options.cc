#include "mapping/mapping_options.h"

#include <cmath>
#include <iterator>
#include <string>

#include "common/options_error.h"

namespace ratem::mapping {

double Phi(double x) {
  return 1.0 - std::exp(-x);
}

double PhiInverse(double y) {
  return -std::log(1.0 - y);
}

namespace {

using M = MappingOptions;
using F = FusionOptions;

// The budgets (max_receptors, max_edges) and forecast_practice have no
// fingerprint rule: a budget bounds the map without changing what it learned
// (a map restored above a smaller one is evicted down at its next event), and
// the forecast reads the map and changes nothing in it. Formats 1 and 2 did
// not know some keys (Since).
const OptionSpec<M> kMapping[] = {
    {"mapping.c_a", FloatField<M>{&M::c_a}, Range::Above(1), "amplification factor c_a of (16)",
     &Always<M>},
    {"mapping.epsilon", FloatField<M>{&M::epsilon}, Range::Above(0),
     "self-activation epsilon of (16)", &Always<M>},
    {"mapping.alpha_high", FloatField<M>{&M::alpha_high}, Range::Open(0, 1),
     "activity that counts as recognition", &Always<M>},
    {"mapping.alpha_low", FloatField<M>{&M::alpha_low}, Range::Open(0, 1),
     "activity below which a receptor is inactive; below mapping.alpha_high, above phi(c_a * "
     "epsilon)",
     &Always<M>},
    {"mapping.lambda0", FloatField<M>{&M::lambda0}, Range::OpenClosed(0, 1),
     "learning rate of a new edge", &Always<M>},
    {"mapping.c_lambda", FloatField<M>{&M::c_lambda}, Range::OpenClosed(0, 1),
     "learning-rate decay per adaptation (23)", &Always<M>},
    {"mapping.lambda_min", FloatField<M>{&M::lambda_min}, Range::Closed(0, 1),
     "floor of an edge's learning rate (E12); at most mapping.lambda0", &Always<M>},
    {"mapping.c_d", FloatField<M>{&M::c_d}, Range::Closed(0, 1),
     "decay of sibling output edges (24)", &Always<M>},
    {"mapping.t_pmax_s", FloatField<M>{&M::t_pmax_s}, Range::Above(0, "seconds"),
     "floor of an edge's tolerance sigma (21)", &Always<M>},
    {"mapping.sigma0_factor", FloatField<M>{&M::sigma0_factor}, Range::AtLeast(0),
     "a new edge's sigma is max(t_pmax_s, sigma0_factor * delay)", &Always<M>},
    {"mapping.c_t", FloatField<M>{&M::c_t}, Range::Closed(0, 1),
     "speed of the time-warp adaptation", &Always<M>},
    {"mapping.tau_min", FloatField<M>{&M::tau_min}, Range::OpenClosed(0, 1),
     "lower bound of the time-warp factor tau (a stream up to 1/tau_min times slower)",
     &Since<M, 2>},
    {"mapping.tau_max", FloatField<M>{&M::tau_max}, Range::Closed(1, 100),
     "upper bound of the time-warp factor tau (a stream up to tau_max times faster)", &Since<M, 2>},
    {"mapping.predict_strongest_wave", BoolField<M>{&M::predict_strongest_wave}, Range::Any(),
     "predict the receptor of the predicted event with the strongest wave (docs/design.md 3a)",
     &Always<M>},
    {"mapping.predict_fallback", BoolField<M>{&M::predict_fallback}, Range::Any(),
     "when the winner knows no successor, predict from the other receptors of its event, or "
     "keep a prediction whose wave can still arrive (docs/design.md 3a)",
     &Since<M, 2>},
    {"mapping.repair_chains", BoolField<M>{&M::repair_chains}, Range::Any(),
     "decay and predict from every receptor at alpha_high, and link the previous winner to a "
     "winner it had no edge to, so that one late event does not cost predictions for good "
     "(docs/design.md 3a)",
     &Always<M>},
    {"mapping.edge_min_weight", FloatField<M>{&M::edge_min_weight}, Range::ClosedOpen(0, 1),
     "internal and cross edges whose weight falls below this are removed", &Since<M, 2>},
    {"mapping.max_receptors", IntField<M>{&M::max_receptors}, Range::AtLeast(16),
     "receptor budget: beyond it the least recently active receptor is evicted", nullptr},
    {"mapping.max_edges", IntField<M>{&M::max_edges}, Range::AtLeast(16),
     "edge budget (internal and cross): beyond it the least recently used edge is evicted",
     nullptr},
    {"mapping.consolidate", BoolField<M>{&M::consolidate}, Range::Any(),
     "merge receptors of one event that fire in the same context, and let an existing one take "
     "an event instead of a new duplicate (docs/design.md 3a)",
     &Since<M, 2>},
    {"mapping.context_depth", IntField<M>{&M::context_depth}, Range::Closed(0, 64),
     "high-order context: how many receptors back a chain may be split so that what follows a "
     "receptor depends on what led to it; 0: first-order (docs/design.md 3b)",
     &Since<M, 3>},
    {"mapping.forecast_practice", IntField<M>{&M::forecast_practice}, Range::Closed(0, 64),
     "the forecast of the next event is the predicted receptor's once the winner's most "
     "practised output edge was adapted this often, before that the event the winner's event's "
     "receptors support most; 0: always the predicted receptor's (docs/design.md 3e)",
     nullptr},
};

const OptionSpec<F> kFusion[] = {
    {"fusion.c_l", FloatField<F>{&F::c_l}, Range::AtLeast(0),
     "limit of the cross-edge support gamma (19); below phi^-1(alpha_high) / c_a - epsilon (E14)",
     &Always<F>},
    {"fusion.c_m", FloatField<F>{&F::c_m}, Range::Above(0),
     "modalities at which the cross-edge support saturates (19)", &Always<F>},
    {"fusion.max_modalities", IntField<F>{&F::max_modalities}, Range::Closed(1, 1024),
     "remote modalities kept; a new one beyond this evicts the one heard least recently", nullptr},
};

// Name every member, so that a new one fails to compile here until the
// tables above (and these lists) have it.
[[maybe_unused]] void EveryMemberIsInTheTables(const M& m, const F& f) {
  [[maybe_unused]] const auto& [c_a, epsilon, alpha_high, alpha_low, lambda0, c_lambda, lambda_min,
                                c_d, t_pmax_s, sigma0_factor, c_t, tau_min, tau_max,
                                predict_strongest_wave, predict_fallback, repair_chains,
                                edge_min_weight, max_receptors, max_edges, consolidate,
                                context_depth, forecast_practice] = m;
  static_assert(std::size(kMapping) == 22);
  [[maybe_unused]] const auto& [c_l, c_m, max_modalities] = f;
  static_assert(std::size(kFusion) == 3);
}

}  // namespace

OptionTable<MappingOptions> MappingOptionTable() {
  return kMapping;
}

OptionTable<FusionOptions> FusionOptionTable() {
  return kFusion;
}

void Validate(const MappingOptions& m, const FusionOptions& f) {
  ValidateRanges(MappingOptionTable(), m);
  ValidateRanges(FusionOptionTable(), f);
  Require(m.alpha_low < m.alpha_high, "mapping.alpha_low", "must lie in (0, mapping.alpha_high)",
          m.alpha_low);
  const double self_activation = Phi(m.c_a * m.epsilon);
  Require(m.alpha_low > self_activation, "mapping.alpha_low",
          "must exceed the self-activation phi(c_a * epsilon) = " + std::to_string(self_activation),
          m.alpha_low);
  Require(self_activation < m.alpha_high, "mapping.epsilon",
          "self-activation phi(c_a * epsilon) must stay below mapping.alpha_high", m.epsilon);
  Require(m.lambda_min <= m.lambda0, "mapping.lambda_min", "must lie in [0, mapping.lambda0]",
          m.lambda_min);
  const double limit = PhiInverse(m.alpha_high) / m.c_a - m.epsilon;
  Require(f.c_l < limit, "fusion.c_l",
          "must stay below phi^-1(alpha_high) / c_a - epsilon = " + std::to_string(limit) +
              ", or cross-edge support alone could recognise an event (E14)",
          f.c_l);
}

}  // namespace ratem::mapping
