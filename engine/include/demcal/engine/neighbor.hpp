#pragma once
// Neighbour search: a uniform cell grid bins the particles; a Verlet half list (pairs i < j whose
// gap is below the skin) is built from the 27 surrounding cells and reused until some particle
// has moved more than half the skin since the build (then no pair can have come into contact
// unseen). The list is CSR: row i holds the j > i, sorted ascending; a transposed index gives,
// for each particle, the pairs where it is the j side, so forces can be gathered per particle
// without atomics.
#include <cstdint>
#include <vector>

#include "demcal/engine/particles.hpp"

namespace demcal::engine {

struct CellGrid {
  Vec3 lo{};
  double cell = 1.0;
  int nx = 1, ny = 1, nz = 1;

  /// A grid over [lo, hi] with cells at least min_cell wide, coarsened so that the number of cells
  /// stays within max_cells (a huge, sparse domain must not allocate a huge grid).
  static CellGrid make(const Vec3& lo, const Vec3& hi, double min_cell, std::size_t max_cells);
  std::size_t cells() const { return static_cast<std::size_t>(nx) * ny * nz; }
  /// Cell of a point; points outside the grid are clamped into the border cells.
  std::uint32_t index(const Vec3& x) const;
};

struct NeighborList {
  std::vector<std::uint32_t> offset;   // n + 1 row starts
  std::vector<std::uint32_t> j;        // partner slots
  std::vector<std::uint32_t> t_offset; // n + 1 starts of the transposed index
  std::vector<std::uint32_t> t_pair;   // pair indices k with j[k] == particle
  std::vector<Vec3> x0;                // positions at build time
  double skin = 0.0;
  long builds = 0;

  std::size_t pairs() const { return j.size(); }
  /// Index of pair (a, b), a < b, or -1 if absent (binary search in the sorted row).
  std::int64_t find(std::uint32_t a, std::uint32_t b) const;
};

/// Slot order that sorts particles by cell (stable, so deterministic): order[new] = old.
std::vector<std::uint32_t> spatial_order(const Particles& p, const CellGrid& grid);

/// Builds the half list for the current positions. Deterministic: independent of thread count.
void build_neighbor_list(const Particles& p, const CellGrid& grid, double skin, NeighborList& out);

} // namespace demcal::engine
