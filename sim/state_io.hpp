#pragma once
// State CSV: header "id,x,y,z,radius,vx,vy,vz,wx,wy,wz,fx,fy,fz" (more columns may follow),
// one row per particle, 17 significant digits. On input the velocity, angular velocity and force
// columns are optional (zero when absent); columns are found by name.
#include <filesystem>

#include "sim/state.hpp"

namespace cohpack {

// Read a state; masses from `density`. Throws InputError naming the file, line and column.
State read_state_csv(const std::filesystem::path& path, double density);
void write_state_csv(const std::filesystem::path& path, const State& s);

}  // namespace cohpack
