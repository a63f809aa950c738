#include "mapping/mapping_options.h"

#include <cmath>

#include "common/options_error.h"

namespace ratem::mapping {

double Phi(double x) {
  return 1.0 - std::exp(-x);
}

double PhiInverse(double y) {
  return -std::log(1.0 - y);
}

void Validate(const MappingOptions& m, const FusionOptions& f) {
  Require(std::isfinite(m.c_a) && m.c_a > 1.0, "mapping.c_a", "must be > 1", m.c_a);
  Require(std::isfinite(m.epsilon) && m.epsilon > 0.0, "mapping.epsilon", "must be > 0", m.epsilon);
  Require(m.alpha_high > 0.0 && m.alpha_high < 1.0, "mapping.alpha_high", "must lie in (0, 1)",
          m.alpha_high);
  Require(m.alpha_low > 0.0 && m.alpha_low < m.alpha_high, "mapping.alpha_low",
          "must lie in (0, mapping.alpha_high)", m.alpha_low);
  const double self_activation = Phi(m.c_a * m.epsilon);
  Require(m.alpha_low > self_activation, "mapping.alpha_low",
          "must exceed the self-activation phi(c_a * epsilon) = " + std::to_string(self_activation),
          m.alpha_low);
  Require(self_activation < m.alpha_high, "mapping.epsilon",
          "self-activation phi(c_a * epsilon) must stay below mapping.alpha_high", m.epsilon);
  Require(m.lambda0 > 0.0 && m.lambda0 <= 1.0, "mapping.lambda0", "must lie in (0, 1]", m.lambda0);
  Require(m.c_lambda > 0.0 && m.c_lambda <= 1.0, "mapping.c_lambda", "must lie in (0, 1]",
          m.c_lambda);
  Require(m.lambda_min >= 0.0 && m.lambda_min <= m.lambda0, "mapping.lambda_min",
          "must lie in [0, mapping.lambda0]", m.lambda_min);
  Require(m.c_d >= 0.0 && m.c_d <= 1.0, "mapping.c_d", "must lie in [0, 1]", m.c_d);
  Require(std::isfinite(m.t_pmax_s) && m.t_pmax_s > 0.0, "mapping.t_pmax_s", "must be > 0 seconds",
          m.t_pmax_s);
  Require(std::isfinite(m.sigma0_factor) && m.sigma0_factor >= 0.0, "mapping.sigma0_factor",
          "must be >= 0", m.sigma0_factor);
  Require(m.c_t >= 0.0 && m.c_t <= 1.0, "mapping.c_t", "must lie in [0, 1]", m.c_t);
  Require(m.tau_min > 0.0 && m.tau_min <= 1.0, "mapping.tau_min", "must lie in (0, 1]", m.tau_min);
  Require(m.tau_max >= 1.0 && m.tau_max <= 100.0, "mapping.tau_max", "must lie in [1, 100]",
          m.tau_max);
  Require(m.edge_min_weight >= 0.0 && m.edge_min_weight < 1.0, "mapping.edge_min_weight",
          "must lie in [0, 1)", m.edge_min_weight);
  Require(m.max_receptors >= 16, "mapping.max_receptors", "must be >= 16", m.max_receptors);
  Require(m.context_depth >= 0 && m.context_depth <= 64, "mapping.context_depth",
          "must lie in [0, 64]", m.context_depth);
  Require(m.forecast_practice >= 0 && m.forecast_practice <= 64, "mapping.forecast_practice",
          "must lie in [0, 64]", m.forecast_practice);
  Require(m.max_edges >= 16, "mapping.max_edges", "must be >= 16", m.max_edges);

  Require(std::isfinite(f.c_m) && f.c_m > 0.0, "fusion.c_m", "must be > 0", f.c_m);
  Require(std::isfinite(f.c_l) && f.c_l >= 0.0, "fusion.c_l", "must be >= 0", f.c_l);
  Require(f.max_modalities >= 1 && f.max_modalities <= 1024, "fusion.max_modalities",
          "must lie in [1, 1024]", f.max_modalities);
  const double limit = PhiInverse(m.alpha_high) / m.c_a - m.epsilon;
  Require(f.c_l < limit, "fusion.c_l",
          "must stay below phi^-1(alpha_high) / c_a - epsilon = " + std::to_string(limit) +
              ", or cross-edge support alone could recognise an event (E14)",
          f.c_l);
}

}  // namespace ratem::mapping
