#include "demcal/engine/neighbor.hpp"

#include <algorithm>
#include <cmath>

#include "state.hpp"

namespace demcal::engine {

CellGrid CellGrid::make(const Vec3& lo, const Vec3& hi, double min_cell, std::size_t max_cells) {
  CellGrid g;
  g.lo = lo;
  const Vec3 span = hi - lo;
  double cell = min_cell;
  for (;;) {
    g.nx = std::max(1, static_cast<int>(std::floor(span.x / cell)));
    g.ny = std::max(1, static_cast<int>(std::floor(span.y / cell)));
    g.nz = std::max(1, static_cast<int>(std::floor(span.z / cell)));
    if (g.cells() <= max_cells) break;
    cell *= 1.25;
  }
  // Cells are at least min_cell wide in every direction: use the widest needed per axis.
  g.cell = std::max({span.x / g.nx, span.y / g.ny, span.z / g.nz, min_cell});
  g.nx = std::max(1, static_cast<int>(std::ceil(span.x / g.cell)));
  g.ny = std::max(1, static_cast<int>(std::ceil(span.y / g.cell)));
  g.nz = std::max(1, static_cast<int>(std::ceil(span.z / g.cell)));
  return g;
}

std::uint32_t CellGrid::index(const Vec3& x) const {
  auto clampi = [](double v, int n) {
    if (!(v > 0.0)) return 0; // also catches NaN
    const int i = static_cast<int>(v);
    return i >= n ? n - 1 : i;
  };
  const double inv = 1.0 / cell;
  const int ix = clampi((x.x - lo.x) * inv, nx);
  const int iy = clampi((x.y - lo.y) * inv, ny);
  const int iz = clampi((x.z - lo.z) * inv, nz);
  return static_cast<std::uint32_t>((iz * ny + iy) * nx + ix);
}

std::int64_t NeighborList::find(std::uint32_t a, std::uint32_t b) const {
  const auto first = j.begin() + offset[a], last = j.begin() + offset[a + 1];
  const auto it = std::lower_bound(first, last, b);
  return (it != last && *it == b) ? static_cast<std::int64_t>(it - j.begin()) : -1;
}

std::vector<std::uint32_t> spatial_order(const Particles& p, const CellGrid& grid) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t> cell(n), start(grid.cells() + 1, 0), order(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = grid.index(p.x[i]);
    ++start[cell[i] + 1];
  }
  for (std::size_t c = 0; c < grid.cells(); ++c)
    start[c + 1] += start[c];
  for (std::size_t i = 0; i < n; ++i)
    order[start[cell[i]]++] = static_cast<std::uint32_t>(i);
  return order;
}

void build_neighbor_list(const Particles& p, const CellGrid& grid, double skin, NeighborList& out) {
  const std::size_t n = p.size();
  const std::size_t nc = grid.cells();
  // Bin by counting sort: items[start[c] .. start[c+1]) are the slots in cell c, ascending.
  std::vector<std::uint32_t> cell(n), start(nc + 1, 0), items(n);
  for (std::size_t i = 0; i < n; ++i) {
    cell[i] = grid.index(p.x[i]);
    ++start[cell[i] + 1];
  }
  for (std::size_t c = 0; c < nc; ++c)
    start[c + 1] += start[c];
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      items[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
  }

  out.offset.assign(n + 1, 0);
  // Small systems build on one thread (loop_threads; the list is the same either way).
  const int nthreads = loop_threads(n);
  std::vector<std::vector<std::uint32_t>> chunk(static_cast<std::size_t>(nthreads));
  std::vector<std::size_t> row_begin(static_cast<std::size_t>(nthreads) + 1, 0);
  // Contiguous blocks of rows, concatenated in block order below: the list is the same whatever
  // the thread count.
#pragma omp parallel num_threads(nthreads) if (nthreads > 1)
  each_range(chunk.size(), [&](std::size_t tid) {
    const std::size_t lo = n * tid / static_cast<std::size_t>(nthreads);
    const std::size_t hi = n * (tid + 1) / static_cast<std::size_t>(nthreads);
    row_begin[tid] = lo;
    if (tid + 1 == static_cast<std::size_t>(nthreads)) row_begin[tid + 1] = n;
    std::vector<std::uint32_t>& mine = chunk[tid];
    std::vector<std::uint32_t> row;
    for (std::size_t i = lo; i < hi; ++i) {
      row.clear();
      const Vec3 xi = p.x[i];
      const double ri = p.r[i];
      const std::uint32_t c = cell[i];
      const int ix = static_cast<int>(c % static_cast<std::uint32_t>(grid.nx));
      const int iy = static_cast<int>((c / static_cast<std::uint32_t>(grid.nx)) %
                                      static_cast<std::uint32_t>(grid.ny));
      const int iz = static_cast<int>(c / static_cast<std::uint32_t>(grid.nx * grid.ny));
      for (int dz = -1; dz <= 1; ++dz) {
        const int z = iz + dz;
        if (z < 0 || z >= grid.nz) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          const int y = iy + dy;
          if (y < 0 || y >= grid.ny) continue;
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = ix + dx;
            if (x < 0 || x >= grid.nx) continue;
            const std::size_t cc = static_cast<std::size_t>((z * grid.ny + y) * grid.nx + x);
            // A cell's slots ascend: where its last is at most i, it holds no partner j > i.
            // With the slots ordered by cell at each rebuild, that skips the cells before i's.
            if (start[cc] == start[cc + 1] || items[start[cc + 1] - 1] <= i) continue;
            for (std::uint32_t s = start[cc]; s < start[cc + 1]; ++s) {
              const std::uint32_t jj = items[s];
              // Spheres of one rigid body never touch each other.
              if (jj <= i || p.body[jj] == p.body[i]) continue;
              const double cut = ri + p.r[jj] + skin;
              if (norm2(p.x[jj] - xi) < cut * cut) row.push_back(jj);
            }
          }
        }
      }
      std::sort(row.begin(), row.end());
      out.offset[i + 1] = static_cast<std::uint32_t>(row.size());
      mine.insert(mine.end(), row.begin(), row.end());
    }
  });
  for (std::size_t i = 0; i < n; ++i)
    out.offset[i + 1] += out.offset[i];
  out.j.resize(out.offset[n]);
  for (std::size_t t = 0; t < chunk.size(); ++t)
    std::copy(chunk[t].begin(), chunk[t].end(), out.j.begin() + out.offset[row_begin[t]]);

  // Transposed index, pairs in ascending k for each j (fixed gather order).
  out.t_offset.assign(n + 1, 0);
  for (std::uint32_t jj : out.j)
    ++out.t_offset[jj + 1];
  for (std::size_t i = 0; i < n; ++i)
    out.t_offset[i + 1] += out.t_offset[i];
  out.t_pair.resize(out.j.size());
  {
    std::vector<std::uint32_t> fill(out.t_offset.begin(), out.t_offset.end() - 1);
    for (std::size_t k = 0; k < out.j.size(); ++k)
      out.t_pair[fill[out.j[k]]++] = static_cast<std::uint32_t>(k);
  }
  out.x0 = p.x;
  out.skin = skin;
  ++out.builds;
}

} // namespace demcal::engine
