#pragma once
// The registry of candidate physical effects that diagnose tests for. An effect is described by the config keys
// that switch it on (canonical keys of the model config, e.g. "material.pull_off_force_N"); the evaluator (the
// analytic stand-in now, the DEM replay later) maps those keys to its sub-models. Independent of the DEM code.
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace rstdem::pipeline {

struct EffectParameter {
  std::string key;           // canonical config key
  std::string unit;
  double lower = 0.0;        // range searched when the effect is refitted
  double upper = 1.0;
  double off_value = 0.0;    // the value that switches the effect off
  double on_value = 1.0;     // a representative "on" value, used to compute the effect's signature
  bool log_scale = false;
};

/// Test-condition variables an effect responds to beyond the standard (sigma_sh, sigma_pre, t) programme;
/// diagnose proposes extra tests along these (e.g. another moisture level).
enum class ConditionVariable { sigma_sh, sigma_pre, consolidation_time, storage_stress, moisture };

struct Effect {
  std::string name;          // registry name, e.g. "liquid_bridge"
  std::string display_name;  // for sentences, e.g. "liquid bridges"
  /// parameters[0] is the primary (amplitude) parameter: the signature is computed by moving it from off to on,
  /// the refit frees it; further parameters are set to their on_value while the effect is on.
  std::vector<EffectParameter> parameters;
  std::string physics;       // one paragraph
  std::string signature;     // the expected yield-locus signature, one sentence
  std::vector<ConditionVariable> variables;  // condition variables the effect responds to
  bool one_signed = true;    // the effect can only add strength (fit coefficient >= 0)
};

/// A registry of effects. The built-in one holds ageing, liquid_bridge, rolling_resistance, plasticity, pull_off;
/// add() appends a user effect, which diagnose then tests automatically.
class EffectRegistry {
 public:
  static EffectRegistry builtin();
  void add(Effect e);  // throws on a duplicate name
  /// A reference into this registry; on a temporary (`EffectRegistry::builtin().effects()`) the && overload
  /// returns the vector by value instead, so a range-for over it cannot read a destroyed registry.
  const std::vector<Effect>& effects() const& { return effects_; }
  std::vector<Effect> effects() && { return std::move(effects_); }
  const Effect& at(const std::string& name) const;
  bool contains(const std::string& name) const;
  std::vector<std::string> names() const;

 private:
  std::vector<Effect> effects_;
};

std::string to_string(ConditionVariable v);

}  // namespace rstdem::pipeline
