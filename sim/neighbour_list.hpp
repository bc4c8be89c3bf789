#pragma once
// Linked cells + Verlet half list (j > i) with a skin, stored as contiguous CSR arrays. The
// tangential history of each pair sits beside its entry and is carried over at every rebuild.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "sim/state.hpp"

namespace cohpack {

struct Box {
  double lx = 0, ly = 0, lz = 0;  // the walls are the faces of [0,lx] x [0,ly] x [0,lz] [m]
};

// A pair's tangential history: its spring xi [m] and the spring's energy E_t [J], side by side
// (the near loops read both with one load per entry).
struct PairHistory {
  Vec3 xi = Vec3::Zero();
  double E_t = 0;
};
static_assert(sizeof(PairHistory) == 4 * sizeof(double));

class NeighbourList {
 public:
  // reach: extra surface gap that must be listed (the vdW cut-off, or 0) [m]; skin [m].
  void configure(double reach, double skin) {
    reach_ = reach;
    skin_ = skin;
  }
  // Rebuild from the current positions, keeping the history of pairs that stay listed.
  void build(const State& s, const Box& box);
  // The particles were re-numbered (old index i is now new_of[i]): keep the pairs with history
  // under their new indices (lower first; seen from the other particle the spring is -xi), as a
  // list the next build() carries the history from. Call build() before using the list.
  void reorder(const std::vector<std::uint32_t>& new_of);
  // True once any particle has moved more than half the skin since the last build.
  bool needs_rebuild(const State& s) const;
  // The same test given the largest squared travel since the last build [m^2].
  bool travel_needs_rebuild(double max_travel2) const { return max_travel2 > 0.25 * skin_ * skin_; }

  // The grid the build sorts particles into: cells at least `cell_width` wide (the largest
  // diameter, the listed gap and the skin), at most kMaxCells of them (1 GB of cell starts);
  // a larger grid is a RangeError naming the axis.
  static constexpr int kMaxCells = 1 << 28;
  struct GridCells {
    int nx = 1, ny = 1, nz = 1;
    std::size_t total() const { return std::size_t(nx) * std::size_t(ny) * std::size_t(nz); }
  };
  static double cell_width(double R_max, double reach, double skin);
  static GridCells grid_cells(const Box& box, double cell);

  std::size_t pair_count() const { return j.size(); }
  std::int64_t builds() const { return builds_; }
  double skin() const { return skin_; }
  double reach() const { return reach_; }
  std::size_t memory_bytes() const;
  // Positions at the last build (the rebuild test measures travel from them) [m].
  const Vec3Array& positions_at_build() const { return x_at_build_; }
  // Put back a list saved in a checkpoint (start, j and history set by the caller).
  void restore(Vec3Array x_at_build, std::int64_t builds) {
    x_at_build_ = std::move(x_at_build);
    builds_ = builds;
  }

  std::vector<std::uint32_t> start;  // entries of particle i: [start[i], start[i+1])
  std::vector<std::uint32_t> j;      // partner index (> i)
  std::vector<PairHistory> history;  // per entry

 private:
  double reach_ = 0, skin_ = 0;
  std::int64_t builds_ = 0;
  Vec3Array x_at_build_;
  std::vector<std::uint32_t> cell_start_, cell_items_;
};

}  // namespace cohpack
