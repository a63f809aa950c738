#pragma once

#include "common/option_table.h"
#include "common/time.h"

namespace ratem::mapping {

// Parameters of the temporal map (paper 2-2 and 4). Field names are the
// config keys of section [mapping]; defaults are the values with which the
// paper's section 5 figures were reproduced (docs/design.md, section 3).
struct MappingOptions {
  double c_a = 3.0;            // amplification factor c_a of (16); > 1
  double epsilon = 0.01;       // self-activation epsilon of (16); > 0, close to zero
  double alpha_high = 0.8;     // activity that counts as recognition
  double alpha_low = 0.05;     // activity below which a receptor counts as inactive
  double lambda0 = 0.5;        // learning rate of a new edge
  double c_lambda = 0.95;      // learning-rate decay (23)
  double lambda_min = 0.02;    // floor of an edge's learning rate (E12)
  double c_d = 0.1;            // decay of sibling output edges (24)
  Duration t_pmax_s = 0.1;     // floor of an edge's tolerance sigma (21), seconds (E13)
  double sigma0_factor = 2.0;  // a new edge's sigma is max(t_pmax_s, sigma0_factor * delay)
  double c_t = 0.5;            // speed of the time-warp adaptation
  // Bounds of the time-warp factor tau (17), learned delay over observed
  // delay: the map follows a stream up to 1 / tau_min times slower and
  // tau_max times faster than it learned it. tau_min in (0, 1], tau_max in
  // [1, 100].
  double tau_min = 0.5;
  double tau_max = 2.0;
  // E15 names the target of the winner's best output edge. With this set, the
  // prediction names, among the receptors of that edge's event, the one that
  // would be the most active at the expected time: the one that will win.
  bool predict_strongest_wave = true;
  // When neither the winner nor the rest of the wave front knows a successor
  // (a receptor just created, or an unknown event in a known sequence), E15
  // names nothing. With this set (docs/design.md 3a) the node predicts from
  // the other receptors of the winner's event, stimulated with it, and else
  // keeps a standing prediction that the event did not fulfil while its
  // wave can still arrive (section 7: an unexpected event does not stop a
  // wave).
  bool predict_fallback = true;
  // After a disruption (one late event) a duplicate chain can take over part
  // of a sequence and keep predicting what never comes. With this set
  // (docs/design.md 3a): E12 decays the output edges of every receptor that
  // was at alpha_high at the previous event, not only the best edge's source;
  // E15 predicts from all of them, not the winner alone; and a winner
  // recognised without an edge from the previous winner gets one (E11 (b)
  // does this for a new receptor only).
  bool repair_chains = true;
  // Bounded memory (docs/design.md 3a). An internal or cross edge whose
  // weight falls below edge_min_weight is removed, the analogue of the
  // clustering's t_E; in [0, 1).
  double edge_min_weight = 0.05;
  // Hard budgets: when a new receptor would exceed max_receptors, the least
  // recently active receptor outside the wave front is evicted; when a new
  // edge would exceed max_edges (internal and cross edges together), the
  // least recently created or adapted edge is. Both >= 16.
  int max_receptors = 20000;
  int max_edges = 200000;
  // Consolidation (docs/design.md 3a): two receptors of one event that reach
  // alpha_high at the same event through the same source receptor are merged,
  // and an event that a receptor would be created for is taken by an existing
  // receptor of the event whose input edges from the same sources cover the
  // observed delays.
  bool consolidate = true;
  // High-order context (docs/design.md 3b). When the previous winner meets
  // an event that never followed it, and the chain of winners that led to it
  // joined another chain at most context_depth receptors back, the receptors
  // from that join to the winner are split: copies take the chain of this
  // context, so that what follows them depends on what led to them. 0: the
  // map is first-order. In [0, 64].
  int context_depth = 8;
  // The forecast of the next event (TemporalMap::forecast, docs/design.md
  // 3e) is the predicted receptor's event once the winner's most practised
  // output edge has been adapted this many times (E12's count, from its
  // learning rate); before, the event that the receptors of the winner's
  // event support most. 0: always the predicted receptor's event. In [0, 64];
  // beyond log(lambda_min / lambda0) / log(c_lambda) (62.8 at the defaults)
  // the winner never counts as practised.
  int forecast_practice = 10;
};

// Parameters of sensor fusion by cross edges (paper 3). Config section [fusion].
struct FusionOptions {
  double c_l = 0.3;  // limit of the cross-edge support gamma (19)
  double c_m = 1.0;  // number of modalities at which gamma saturates (19)
  // Remote modalities the map keeps; a new one beyond this evicts the one
  // heard least recently, with its cross edges. In [1, 1024].
  int max_modalities = 16;
};

// The saturating function phi of (16): 1 - exp(-x).
double Phi(double x);

// The inverse of Phi on [0, 1).
double PhiInverse(double y);

// The keys of sections [mapping] and [fusion], one per option, in the order
// of the snapshot fingerprint: the one declaration of each option's key,
// range, help and fingerprint rule (common/option_table.h).
OptionTable<MappingOptions> MappingOptionTable();
OptionTable<FusionOptions> FusionOptionTable();

// Checks every parameter against its table range, and the combinations the paper requires: c_a > 1,
// alpha_low > phi(c_a * epsilon), alpha_low < alpha_high < 1, and
// c_l < PhiInverse(alpha_high) / c_a - epsilon (E14: cross-edge support alone
// never recognises an event). Throws OptionsError naming the parameter.
void Validate(const MappingOptions& mapping, const FusionOptions& fusion);

}  // namespace ratem::mapping
