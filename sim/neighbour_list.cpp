#include "sim/neighbour_list.hpp"

#include <algorithm>
#include <cmath>

#include "sim/convert.hpp"

namespace cohpack {

double NeighbourList::cell_width(double R_max, double reach, double skin) {
  return std::max(2.0 * R_max + reach + skin, 1e-12);
}

NeighbourList::GridCells NeighbourList::grid_cells(const Box& box, double cell) {
  constexpr const char* why =
      ": the box is too large for its particles (at most 2^28 cells of the largest particle "
      "diameter plus the skin)";
  const auto along = [&](double L, const char* what) {
    return std::max(1, to_count(std::floor(L / cell), kMaxCells, what, why));
  };
  GridCells g;
  g.nx = along(box.lx, "neighbour grid: cells along x (box.lx / cell)");
  g.ny = along(box.ly, "neighbour grid: cells along y (box.ly / cell)");
  g.nz = along(box.lz, "neighbour grid: cells along z (box.lz / cell)");
  to_count(double(g.nx) * double(g.ny) * double(g.nz), kMaxCells,
           "neighbour grid: cells (along x times y times z)", why);
  return g;
}

void NeighbourList::build(const State& s, const Box& box) {
  const std::size_t N = s.size();
  const double R_max = s.max_radius();
  const double cell = cell_width(R_max, reach_, skin_);
  const GridCells g = grid_cells(box, cell);
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  const double hx = box.lx / nx, hy = box.ly / ny, hz = box.lz / nz;
  // A particle outside the box (flung there in one step, before the run's guard sees it) is
  // binned in the nearest cell.
  const auto index_along = [](double x, double h, int n) {
    return clamp_index(std::floor(x / h), n);
  };

  // Counting sort of particles into cells: contiguous, ascending index within each cell.
  std::vector<std::uint32_t> cell_of(N);
  cell_start_.assign(g.total() + 1, 0);
  for (std::size_t i = 0; i < N; ++i) {
    const Vec3& p = s.x[i];
    const int c = (index_along(p.z(), hz, nz) * ny + index_along(p.y(), hy, ny)) * nx +
                  index_along(p.x(), hx, nx);
    cell_of[i] = std::uint32_t(c);
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  cell_items_.resize(N);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < N; ++i) cell_items_[fill[cell_of[i]]++] = std::uint32_t(i);
  }

  std::vector<std::uint32_t> new_start(N + 1, 0), new_j;
  std::vector<PairHistory> new_history;
  new_j.reserve(j.size() + N);
  new_history.reserve(j.size() + N);
  const bool carry = start.size() == N + 1;
  std::vector<std::uint32_t> mine;
  for (std::size_t i = 0; i < N; ++i) {
    const Vec3& p = s.x[i];
    const int cx = cell_of[i] % nx, cy = (cell_of[i] / nx) % ny, cz = cell_of[i] / (nx * ny);
    mine.clear();
    for (int dz = -1; dz <= 1; ++dz) {
      const int z = cz + dz;
      if (z < 0 || z >= nz) continue;
      for (int dy = -1; dy <= 1; ++dy) {
        const int y = cy + dy;
        if (y < 0 || y >= ny) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx;
          if (x < 0 || x >= nx) continue;
          const int c = (z * ny + y) * nx + x;
          for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
            const std::uint32_t other = cell_items_[k];
            if (other <= i) continue;
            const double cut = s.R[i] + s.R[other] + reach_ + skin_;
            if ((s.x[other] - p).squaredNorm() < cut * cut) mine.push_back(other);
          }
        }
      }
    }
    std::sort(mine.begin(), mine.end());
    for (std::uint32_t other : mine) {
      PairHistory h;
      if (carry) {
        const auto first = j.begin() + start[i], last = j.begin() + start[i + 1];
        const auto it = std::lower_bound(first, last, other);
        if (it != last && *it == other) h = history[std::size_t(it - j.begin())];
      }
      new_j.push_back(other);
      new_history.push_back(h);
    }
    new_start[i + 1] = std::uint32_t(new_j.size());
  }
  start = std::move(new_start);
  j = std::move(new_j);
  history = std::move(new_history);
  x_at_build_ = s.x;
  ++builds_;
}

void NeighbourList::reorder(const std::vector<std::uint32_t>& new_of) {
  const std::size_t N = new_of.size();
  if (start.size() != N + 1) return;
  struct Entry {
    std::uint32_t a, b;
    PairHistory h;
  };
  std::vector<Entry> kept;
  for (std::size_t i = 0; i < N; ++i)
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const PairHistory& h = history[k];
      if (h.E_t == 0 && h.xi == Vec3::Zero()) continue;
      const std::uint32_t a = new_of[i], b = new_of[j[k]];
      if (a < b)
        kept.push_back({a, b, h});
      else
        kept.push_back({b, a, {-h.xi, h.E_t}});
    }
  std::sort(kept.begin(), kept.end(),
            [](const Entry& p, const Entry& q) { return p.a != q.a ? p.a < q.a : p.b < q.b; });
  start.assign(N + 1, 0);
  j.resize(kept.size());
  history.resize(kept.size());
  for (std::size_t k = 0; k < kept.size(); ++k) {
    ++start[kept[k].a + 1];
    j[k] = kept[k].b;
    history[k] = kept[k].h;
  }
  for (std::size_t i = 0; i < N; ++i) start[i + 1] += start[i];
}

std::size_t NeighbourList::memory_bytes() const {
  return start.capacity() * sizeof(std::uint32_t) + j.capacity() * sizeof(std::uint32_t) +
         history.capacity() * sizeof(PairHistory) + x_at_build_.capacity() * sizeof(Vec3) +
         (cell_start_.capacity() + cell_items_.capacity()) * sizeof(std::uint32_t);
}

bool NeighbourList::needs_rebuild(const State& s) const {
  if (x_at_build_.size() != s.size()) return true;
  const double limit2 = 0.25 * skin_ * skin_;
  for (std::size_t i = 0; i < s.size(); ++i)
    if ((s.x[i] - x_at_build_[i]).squaredNorm() > limit2) return true;
  return false;
}

}  // namespace cohpack
