#pragma once
// Particle state as a structure of arrays: one contiguous array per field.
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

#include "sim/types.hpp"

namespace cohpack {

// Storage on 64-byte boundaries: the threads' chunk boundaries then fall on the same cache-line
// offset in every array (see System::split_pairs).
template <class T>
struct LineAligned {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  LineAligned() = default;
  template <class U>
  LineAligned(const LineAligned<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) { ::operator delete(p, kAlign); }
  template <class U>
  bool operator==(const LineAligned<U>&) const {
    return true;
  }
};
using Vec3Array = std::vector<Vec3, LineAligned<Vec3>>;

struct State {
  std::vector<std::int64_t> id;
  std::vector<double> R;      // radius [m]
  std::vector<double> m;      // mass [kg]
  std::vector<double> inv_m;  // 1/m [1/kg]
  std::vector<double> inv_I;  // 1/I, I = 0.4 m R^2 [1/(kg m^2)]
  Vec3Array x;                // position [m]
  Vec3Array v;                // velocity [m/s]
  Vec3Array w;                // angular velocity [rad/s]
  Vec3Array f;                // net contact force (all but gravity) [N]
  Vec3Array t;                // torque [N m]

  std::size_t size() const { return R.size(); }
  // Append a sphere of density rho at rest (velocities, force, torque zero).
  void add(std::int64_t id, const Vec3& x, double R, double rho);
  double mean_radius() const;
  double max_radius() const;
  double min_radius() const;
  double particle_volume() const;  // sum of 4/3 pi R^3 [m^3]
};

}  // namespace cohpack
