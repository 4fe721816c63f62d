#pragma once
// No rolling resistance: free rolling (rotation restriction, if wanted, is an engine switch).
#include "rstdem/dem/contact/lanes.hpp"
#include "rstdem/dem/contact/sub_model.hpp"

namespace rstdem::dem::contact::rolling {

struct None {
  struct Params {};
  static Params make_params(const PairMaterial&) { return {}; }
  static void apply(const Params&, const PairKinematics&, const NormalResponse&, ContactHistory&, PairForce&) {}
  static void apply_batch(const Params&, const ContactLanes&) {}
  static constexpr unsigned lane_history = kLaneHistoryNone;
};

}  // namespace rstdem::dem::contact::rolling
