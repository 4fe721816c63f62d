#include "rstdem/pipeline/effects.hpp"

#include <stdexcept>

namespace rstdem::pipeline {

namespace {
using CV = ConditionVariable;

// One entry per effect. Ranges follow Kalpoe (2024) Tables 4.1/4.2 where the thesis has them.
std::vector<Effect> builtin_table() {
  return {
      {"ageing",
       "contact ageing",
       {{"contact.ageing.surface_energy_gain_J_m2", "J/m2", 0.0, 20.0, 0.0, 5.0, false},
        {"contact.ageing.time_constant_h", "h", 0.05, 5.0, 0.3, 0.3, true}},
       "Contacts held at the storage stress strengthen with time (creep flattening of asperities, solid or hydrate "
       "bridges growing at contacts: Schulze's time consolidation). Modelled as a surface-energy gain that grows "
       "towards a saturation value with storage time, scaled by the storage stress; no effect at t = 0.",
       "cohesion grows and saturates with storage time at fixed stress; the t = 0 locus is unchanged",
       {CV::consolidation_time, CV::storage_stress},
       true},
      {"liquid_bridge",
       "liquid bridges",
       {{"contact.liquid_bridge.surface_tension_N_m", "N/m", 0.0, 0.2, 0.0, 0.072, false},
        {"contact.liquid_bridge.contact_angle_deg", "deg", 0.0, 80.0, 20.0, 20.0, false}},
       "Pendular liquid bridges between particles (adsorbed moisture; NaBH4 is hygroscopic) add a capillary force "
       "F ~ 2 pi R gamma_lv cos(theta) that is nearly independent of the normal load; the bridged-contact fraction "
       "saturates with liquid content (Richefeu et al. 2006), and the dry friction is retained (Badetti et al. 2018).",
       "an intercept shift with unchanged slope, equal at every preshear level, rising and saturating with moisture",
       {CV::moisture},
       true},
      {"rolling_resistance",
       "rolling resistance",
       {{"material.rolling_friction", "-", 0.0, 0.9, 0.0, 0.3, false}},
       "Resistance to particle rolling stands in for non-spherical shape (Kalpoe 2024: rotation restriction vs "
       "rolling model type C). It raises the bulk friction angle and the dilatant peak strength of the "
       "over-consolidated bed at low sigma_sh/sigma_pre.",
       "a steeper locus with extra peak strength at intermediate sigma_sh, small near sigma_sh -> 0",
       {CV::sigma_sh, CV::sigma_pre},
       true},
      {"plasticity",
       "plastic contact flattening",
       {{"material.plasticity_ratio", "-", 0.0, 0.9, 0.0, 0.5, false}},
       "Plastic flattening of contacts under the preshear load enlarges the adhesive contact area (EEPA plasticity "
       "ratio lambda_p; Thakur et al. 2014, Carr et al. 2023), so the cohesion scales with the preshear stress.",
       "an intercept that scales with the preshear stress (self-similar loci, ff_c roughly constant)",
       {CV::sigma_pre},
       true},
      {"pull_off",
       "constant pull-off force",
       {{"material.pull_off_force_N", "N", 0.0, 0.05, 0.0, 0.005, false}},
       "The EEPA constant pull-off force f0 (van der Waals-type adhesion independent of contact overlap) adds a "
       "history-independent cohesion (Kalpoe 2024 Table 4.2: 0.0005-0.05 N, fixed at 0.005 N).",
       "a constant intercept shift, the same at every preshear level, storage time and moisture",
       {},
       true},
  };
}
}  // namespace

EffectRegistry EffectRegistry::builtin() {
  EffectRegistry r;
  for (auto& e : builtin_table()) r.add(std::move(e));
  return r;
}

void EffectRegistry::add(Effect e) {
  if (e.name.empty() || e.parameters.empty()) throw std::invalid_argument("effect needs a name and a primary parameter");
  if (contains(e.name)) throw std::invalid_argument("effect already registered: " + e.name);
  if (e.display_name.empty()) e.display_name = e.name;
  effects_.push_back(std::move(e));
}

const Effect& EffectRegistry::at(const std::string& name) const {
  for (const auto& e : effects_)
    if (e.name == name) return e;
  throw std::out_of_range("unknown effect: " + name);
}

bool EffectRegistry::contains(const std::string& name) const {
  for (const auto& e : effects_)
    if (e.name == name) return true;
  return false;
}

std::vector<std::string> EffectRegistry::names() const {
  std::vector<std::string> n;
  for (const auto& e : effects_) n.push_back(e.name);
  return n;
}

std::string to_string(ConditionVariable v) {
  switch (v) {
    case ConditionVariable::sigma_sh: return "sigma_sh";
    case ConditionVariable::sigma_pre: return "sigma_pre";
    case ConditionVariable::consolidation_time: return "consolidation_time";
    case ConditionVariable::storage_stress: return "storage_stress";
    case ConditionVariable::moisture: return "moisture";
  }
  return "?";
}

}  // namespace rstdem::pipeline
