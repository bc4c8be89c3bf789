#include "sim/state.hpp"

#include <algorithm>
#include <numbers>
#include <numeric>

#include "sim/material.hpp"

namespace cohpack {

void State::add(std::int64_t new_id, const Vec3& pos, double radius, double rho) {
  const double mass = sphere_mass(rho, radius);
  id.push_back(new_id);
  R.push_back(radius);
  m.push_back(mass);
  inv_m.push_back(1.0 / mass);
  inv_I.push_back(1.0 / sphere_inertia(mass, radius));
  x.push_back(pos);
  v.push_back(Vec3::Zero());
  w.push_back(Vec3::Zero());
  f.push_back(Vec3::Zero());
  t.push_back(Vec3::Zero());
}

double State::mean_radius() const {
  return R.empty() ? 0.0 : std::accumulate(R.begin(), R.end(), 0.0) / double(R.size());
}
double State::max_radius() const {
  return R.empty() ? 0.0 : *std::max_element(R.begin(), R.end());
}
double State::min_radius() const {
  return R.empty() ? 0.0 : *std::min_element(R.begin(), R.end());
}

double State::particle_volume() const {
  double V = 0;
  for (double r : R) V += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  return V;
}

}  // namespace cohpack
