#include "sim/frame_arrays.hpp"

namespace cohpack {

const std::vector<FrameArray>& particle_frame_arrays() {
  static const std::vector<FrameArray> arrays = {
      {"id", "", 1},
      {"radius", "m", 1},
      {"diameter", "m", 1},
      {"velocity", "m/s", 3},
      {"speed", "m/s", 1},
      {"angular_velocity", "rad/s", 3},
      {"force", "N", 3},
      {"force_magnitude", "N", 1},
      {"coordination", "", 1},
      {"size_class", "", 1},
      {"stress", "Pa", 9},
      {"pressure", "Pa", 1},
      {"contact_force_sum", "N", 1},
      {"local_solid_fraction", "", 1},
      {"rattler", "", 1},
  };
  return arrays;
}

const FrameArray* find_particle_frame_array(std::string_view name) {
  for (const FrameArray& a : particle_frame_arrays())
    if (a.name == name) return &a;
  return nullptr;
}

std::string frame_array_unit(std::string_view name) {
  const FrameArray* a = find_particle_frame_array(name);
  return a ? std::string(a->unit) : std::string();
}

std::string particle_frame_array_names() {
  std::string s;
  for (const FrameArray& a : particle_frame_arrays()) {
    if (!s.empty()) s += ", ";
    s += a.name;
  }
  return s;
}

}  // namespace cohpack
