#pragma once
// The buffers of one batch of touching particle pairs (force_loop.hpp). The pair loop runs in three passes over a
// block of owners: (1) the neighbour test, branch-free, which records the indices of each touching entry here;
// (2) the kinematics gathered into the lanes, then the law over the whole batch in SIMD lanes (Law::has_batch) or
// one contact at a time; (3) the forces applied in the serial loop's order, so the bits are those of one contact
// at a time. Measured gains and losses: bench/README.md, "Contact lanes".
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

  // The largest owner's entry count over the owners [owners_begin, owners_end) of list `list_generation`
  // (PairList::generation): sizes the batch; found once per list and range, not every step.
  std::uint64_t list_generation = ~std::uint64_t{0};
  std::size_t owners_begin = 0, owners_end = 0;
  std::int32_t max_entries = 0;

  void reserve(std::size_t n) {
    if (n <= capacity) return;
    input.resize(n);
    lanes.reserve(n);
    capacity = n;
  }
};

}  // namespace rstdem::dem
