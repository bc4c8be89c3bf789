#include "sim/insertion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include "sim/convert.hpp"

namespace cohpack {

RadiusStats radius_stats(const std::vector<double>& radii) {
  RadiusStats s;
  if (radii.empty()) return s;
  double sum = 0, sum2 = 0;
  s.min = s.max = radii.front();
  for (double r : radii) {
    sum += r;
    s.min = std::min(s.min, r);
    s.max = std::max(s.max, r);
  }
  s.mean = sum / double(radii.size());
  for (double r : radii) sum2 += (r - s.mean) * (r - s.mean);
  // Equal radii have no spread (sum / N rounds, so the deviations from the mean would not all
  // be 0: a mono bed printed a std of 1.8e-19 m).
  s.std = radii.size() > 1 && s.min < s.max ? std::sqrt(sum2 / double(radii.size() - 1)) : 0.0;
  return s;
}

std::vector<double> draw_radii(const ParticlesConfig& cfg, Rng& rng) {
  const std::size_t N = std::size_t(cfg.count);
  std::vector<double> radii(N, cfg.radius);
  switch (cfg.distribution) {
    case Distribution::Mono:
      break;
    case Distribution::Uniform: {
      const double lo = cfg.radius - 0.5 * cfg.width;
      for (std::size_t k = 0; k < N; ++k)
        radii[k] = N > 1 ? lo + cfg.width * double(k) / double(N - 1) : cfg.radius;
      for (std::size_t k = N; k > 1; --k) std::swap(radii[k - 1], radii[rng.below(k)]);
      break;
    }
    case Distribution::Gaussian:
      for (double& r : radii) {
        double z;
        do z = rng.normal();
        while (std::abs(z) > cfg.truncate);
        r = cfg.radius + cfg.sigma * z;
      }
      break;
  }
  return radii;
}

double box_height_for_porosity(const std::vector<double>& radii, double lx, double ly,
                               double porosity) {
  double V = 0;
  for (double r : radii) V += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  return V / ((1.0 - porosity) * lx * ly);
}

InsertionGrid insertion_grid(const Box& box, double R_max) {
  constexpr const char* why =
      ": the box is too large for its particles (at most 2^28 cells of the largest particle "
      "diameter)";
  const double cell = 2.0 * R_max;
  const auto along = [&](double L, const char* what) {
    return std::max(1, to_count(std::floor(L / cell), kMaxInsertionCells, what, why));
  };
  InsertionGrid g;
  g.nx = along(box.lx, "insertion grid: cells along x (box lx / largest diameter)");
  g.ny = along(box.ly, "insertion grid: cells along y (box ly / largest diameter)");
  g.nz = along(box.lz, "insertion grid: cells along z (box height / largest diameter)");
  to_count(double(g.nx) * double(g.ny) * double(g.nz), kMaxInsertionCells,
           "insertion grid: cells (along x times y times z)", why);
  return g;
}

State insert_random(const std::vector<double>& radii, const Box& box, double density, Rng& rng,
                    long max_attempts) {
  State s;
  if (radii.empty()) return s;
  const double R_max = *std::max_element(radii.begin(), radii.end());
  const double L[3] = {box.lx, box.ly, box.lz};
  for (int a = 0; a < 3; ++a)
    if (L[a] < 2 * R_max) {
      std::ostringstream msg;
      msg << "the box (" << box.lx << " x " << box.ly << " x " << box.lz
          << " m) is thinner than the largest particle diameter " << 2 * R_max << " m";
      throw InsertionError(msg.str());
    }
  const InsertionGrid g = insertion_grid(box, R_max);
  const int n[3] = {g.nx, g.ny, g.nz};
  const auto cell_index = [&](const Vec3& p, int a) {
    return clamp_index(std::floor(p[a] / (L[a] / n[a])), n[a]);
  };
  std::vector<std::vector<std::uint32_t>> grid(g.total());
  for (std::size_t k = 0; k < radii.size(); ++k) {
    const double R = radii[k];
    bool placed = false;
    for (long attempt = 0; attempt < max_attempts && !placed; ++attempt) {
      const Vec3 p(rng.uniform(R, box.lx - R), rng.uniform(R, box.ly - R),
                   rng.uniform(R, box.lz - R));
      const int c[3] = {cell_index(p, 0), cell_index(p, 1), cell_index(p, 2)};
      bool free = true;
      for (int z = std::max(0, c[2] - 1); free && z <= std::min(n[2] - 1, c[2] + 1); ++z)
        for (int y = std::max(0, c[1] - 1); free && y <= std::min(n[1] - 1, c[1] + 1); ++y)
          for (int x = std::max(0, c[0] - 1); free && x <= std::min(n[0] - 1, c[0] + 1); ++x)
            for (std::uint32_t other : grid[(std::size_t(z) * n[1] + y) * n[0] + x]) {
              const double gap = R + s.R[other];
              if ((s.x[other] - p).squaredNorm() < gap * gap) {
                free = false;
                break;
              }
            }
      if (!free) continue;
      grid[(std::size_t(c[2]) * n[1] + c[1]) * n[0] + c[0]].push_back(std::uint32_t(s.size()));
      s.add(std::int64_t(k), p, R, density);
      placed = true;
    }
    if (!placed) {
      std::ostringstream msg;
      msg << "could not place particle " << k + 1 << " of " << radii.size() << " (radius " << R
          << " m) after " << max_attempts << " random tries: the box is too full";
      throw InsertionError(msg.str());
    }
  }
  return s;
}

}  // namespace cohpack
