#pragma once
// Insertion: particle radii from a size distribution, and random non-overlapping placement at rest.
#include <cstddef>
#include <stdexcept>
#include <vector>

#include "sim/neighbour_list.hpp"
#include "sim/rng.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"

namespace cohpack {

class InsertionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RadiusStats {
  double mean = 0, std = 0, min = 0, max = 0;  // [m]
};
RadiusStats radius_stats(const std::vector<double>& radii);

// N radii by number: mono; uniform = N values evenly spaced over [R - width/2, R + width/2] in
// random order; gaussian = N(R, sigma) redrawn outside +- truncate sigma.
std::vector<double> draw_radii(const ParticlesConfig& cfg, Rng& rng);

// Height of an lx x ly box whose void fraction is `porosity` when it holds these spheres [m].
double box_height_for_porosity(const std::vector<double>& radii, double lx, double ly,
                               double porosity);

// The cells insert_random sorts placed particles into (one particle diameter wide), at most
// kMaxInsertionCells of them (each an empty list, 24 bytes); a larger grid is a RangeError
// naming the axis.
inline constexpr int kMaxInsertionCells = 1 << 28;
struct InsertionGrid {
  int nx = 1, ny = 1, nz = 1;
  std::size_t total() const { return std::size_t(nx) * std::size_t(ny) * std::size_t(nz); }
};
InsertionGrid insertion_grid(const Box& box, double R_max);

// Random sequential placement inside the box, touching neither each other nor the walls, at
// rest. Throws InsertionError when a particle finds no place in max_attempts tries.
State insert_random(const std::vector<double>& radii, const Box& box, double density, Rng& rng,
                    long max_attempts = 200000);

}  // namespace cohpack
