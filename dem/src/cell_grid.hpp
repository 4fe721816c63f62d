#pragma once
// The neighbour search's cell grid (System::rebuild_neighbours, system.cpp): internal to the engine.
#include <algorithm>

#include "rstdem/dem/system.hpp"

namespace rstdem::dem {
namespace detail {
/// The neighbour search's cell grid (System::rebuild_neighbours): cells of at least the list cutoff from lo.
struct CellGrid {
  Vec3 lo;
  double inv_cell = 1.0;
  int n[3] = {1, 1, 1};
  void coords(const Vec3& x, int c[3]) const {
    for (int d = 0; d < 3; ++d) c[d] = std::clamp(static_cast<int>((x[d] - lo[d]) * inv_cell), 0, n[d] - 1);
  }
  int cell(const Vec3& x) const {
    int c[3];
    coords(x, c);
    return (c[2] * n[1] + c[1]) * n[0] + c[0];
  }
};
}  // namespace detail

}  // namespace rstdem::dem
