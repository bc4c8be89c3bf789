#pragma once
// The point arrays of a particle frame (OUT/frames/particles_*.vtp): names, units, components.
// Defined here, beside the scene loader, so the loader validates `[output] color_by` (and
// `cohpack check` refuses what `run` would); viz/vtk_output.cpp writes exactly these, in this
// order.
#include <string>
#include <string_view>
#include <vector>

namespace cohpack {

struct FrameArray {
  std::string_view name;
  std::string_view unit;  // "" for a pure number
  int components;
};

// In file order.
const std::vector<FrameArray>& particle_frame_arrays();
// The array of that name, or nullptr.
const FrameArray* find_particle_frame_array(std::string_view name);
// The unit of a particle frame array, "" when it has none or is unknown.
std::string frame_array_unit(std::string_view name);
// The names joined with ", " (for error messages).
std::string particle_frame_array_names();

}  // namespace cohpack
