#pragma once
// Fixtures of the report tests: temporary folders, files, and a tiny scene that settles in about
// a second.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace reporttest {

namespace fs = std::filesystem;

inline fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cohpack_report_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline fs::path write(const fs::path& file, const std::string& text) {
  fs::create_directories(file.parent_path());
  std::ofstream(file) << text;
  return file;
}

// A tiny scene that settles in about a second: 30 soft spheres in a 1 mm x 1 mm box. The run
// name carries a suffix, as a scaled-down campaign's may: matching is by parameters.
inline std::string tiny_scene(const std::string& name, const std::string& model, bool cohesion) {
  std::string s = R"([run]
name = ")" + name +
                  R"("
dt = 2e-6
t_end = 0.05
settle_speed = 2e-3
seed = 3

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 30
distribution = "mono"
radius = 75e-6

[material]
density = 7870
youngs_modulus = 2e7
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = ")" + model +
                  "\"\n";
  if (cohesion)
    s += "cohesion = \"sjkr\"\ncohesion_energy_density = 0.28\n";
  else
    s += "cohesion = \"none\"\n";
  if (cohesion && model == "hertz") s += "van_der_waals = true\nhamaker = 21.1e-20\n";
  s += R"(rolling = "cdt"

[walls]
cohesion = )" +
       std::string(cohesion ? "true" : "false") +
       R"(

[output]
frames = false
contacts = false
snapshots = false
)";
  return s;
}

}  // namespace reporttest
