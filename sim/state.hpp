#pragma once
// Particle state as a structure of arrays: one contiguous array per field.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/types.hpp"

namespace cohpack {

struct State {
  std::vector<std::int64_t> id;
  std::vector<double> R;      // radius [m]
  std::vector<double> m;      // mass [kg]
  std::vector<double> inv_m;  // 1/m [1/kg]
  std::vector<double> inv_I;  // 1/I, I = 0.4 m R^2 [1/(kg m^2)]
  std::vector<Vec3> x;        // position [m]
  std::vector<Vec3> v;        // velocity [m/s]
  std::vector<Vec3> w;        // angular velocity [rad/s]
  std::vector<Vec3> f;        // net contact force (all but gravity) [N]
  std::vector<Vec3> t;        // torque [N m]

  std::size_t size() const { return R.size(); }
  // Append a sphere of density rho at rest (velocities, force, torque zero).
  void add(std::int64_t id, const Vec3& x, double R, double rho);
  double mean_radius() const;
  double max_radius() const;
  double min_radius() const;
  double particle_volume() const;  // sum of 4/3 pi R^3 [m^3]
};

}  // namespace cohpack
