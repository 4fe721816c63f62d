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

/// What pass 1 records for one touching entry: one record (one base pointer in the neighbour loop; with one array
/// per field the loop ran out of registers and reloaded a base pointer for every store).
struct PairInput {
  double dx, dy, dz, r2;                        ///< x_i - x_j (j in i's frame) and its square
  double vi[3], vj[3], wi[3], wj[3];            ///< both bodies' motion, j's rotated into i's frame
  double ri, rj, mi, mj;
  double spring[3], rolling[3], plastic_overlap, previous_overlap, adhesive_stiffness;  ///< history (batch laws)
  std::int32_t entry, params;                   ///< half-list entry kk, material-table index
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
