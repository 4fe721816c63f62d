#pragma once
// Structure-of-arrays buffer for one batch of touching particle pairs (force_loop.hpp). The pair loop runs in
// three passes over a block of owners: (1) the neighbour test, which appends each touching entry's geometry and
// motion here; (2) the contact law over the whole batch, with no data dependence from one contact to the next,
// so the out-of-order core overlaps their square roots and divisions (and a law with a batch form runs in SIMD
// lanes); (3) the forces applied in the serial loop's order, so the bits are those of one contact at a time.
#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "rstdem/dem/contact/lanes.hpp"

namespace rstdem::dem {

/// What pass 1 records for one touching entry: only indices. Pass 2 reloads the bodies' state (hot in cache) and
/// recomputes the centre difference; recording the geometry and motion here instead (30 doubles per entry) cost
/// more in stores and loads than it saved (bench/README.md, "Contact lanes").
struct PairInput {
  std::int32_t entry;   ///< half-list entry kk
  std::int32_t owner;   ///< particle i
  std::int32_t params;  ///< material-table index
};

struct PairBatch {
  std::size_t capacity = 0;
  std::vector<PairInput> input;
  // pass 2: kinematics, law state and results of the batch in lanes
  contact::LaneBuffers lanes;

  void reserve(std::size_t n) {
    if (n <= capacity) return;
    input.resize(n);
    lanes.reserve(n);
    capacity = n;
  }
};

}  // namespace rstdem::dem
