#include "sim/memory.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <numbers>
#include <optional>
#include <string_view>

#include "sim/fileio.hpp"
#include "sim/input_file.hpp"
#include "sim/insertion.hpp"
#include "sim/neighbour_list.hpp"
#include "sim/system.hpp"
#include "sim/text.hpp"

namespace cohpack {

double MemoryEstimate::bytes() const {
  return kBytesBase + particles * kBytesPerParticle + list_pairs * kBytesPerPair +
         grid_cells * kBytesPerGridCell + insertion_cells * kBytesPerInsertionCell;
}

std::string MemoryEstimate::describe() const {
  std::string s = bytes_text(bytes()) + " (" + bytes_text(kBytesBase) + " + " + general(particles) +
                  " particles x " + bytes_text(kBytesPerParticle) + ", a neighbour grid of " +
                  general(grid_cells) + " cells x " + bytes_text(kBytesPerGridCell);
  if (list_pairs > 0)
    s += ", a neighbour list of " + general(list_pairs) + " pairs x " + bytes_text(kBytesPerPair);
  if (insertion_cells > 0)
    s += ", an insertion grid of " + general(insertion_cells) + " cells x " +
         bytes_text(kBytesPerInsertionCell);
  return s + ")";
}

namespace {

// Cells of width `cell` (at least one along each side) in the box, as a double: no overflow.
double cells(double lx, double ly, double lz, double cell) {
  const auto along = [cell](double l) { return std::max(1.0, std::floor(l / cell)); };
  return along(lx) * along(ly) * along(lz);
}

}  // namespace

MemoryEstimate estimate_memory(const Scene& scene, double particles, double lz, double r_mean,
                               double r_max, bool inserted) {
  MemoryEstimate e;
  e.particles = particles;
  const double skin = scene.run.skin.value_or(default_skin(r_mean));
  const double reach = scene.contact.van_der_waals ? scene.contact.vdw_cutoff : 0.0;
  const double reach_list = NeighbourList::cell_width(r_max, reach, skin);
  e.grid_cells = cells(scene.box.lx, scene.box.ly, lz, reach_list);
  // Each particle lists the others within the reach: the number density times that ball.
  const double neighbours = particles / (scene.box.lx * scene.box.ly * lz) * 4.0 / 3.0 *
                            std::numbers::pi * reach_list * reach_list * reach_list;
  e.list_pairs = 0.5 * particles * std::clamp(neighbours, 0.0, std::max(0.0, particles - 1));
  if (inserted) e.insertion_cells = cells(scene.box.lx, scene.box.ly, lz, 2.0 * r_max);
  return e;
}

MemoryEstimate estimate_memory(const Scene& scene) {
  const ParticlesConfig& p = scene.particles;
  double r_max = p.radius;
  if (p.distribution == Distribution::Uniform) r_max += 0.5 * p.width;
  if (p.distribution == Distribution::Gaussian) r_max += p.truncate * p.sigma;
  const double N = double(p.count);
  // The mean radius for the particle volume: the box height is an estimate, as is the rest.
  const double lz =
      scene.box.lz
          ? *scene.box.lz
          : N * 4.0 / 3.0 * std::numbers::pi * p.radius * p.radius * p.radius /
                ((1.0 - scene.box.initial_porosity.value_or(0.0)) * scene.box.lx * scene.box.ly);
  return estimate_memory(scene, N, lz, p.radius, r_max, true);
}

namespace {

// COHPACK_MEMORY_LIMIT: a number of bytes, with an optional k, M, G or T (powers of 1024).
std::optional<double> limit_from_environment() {
  const char* v = std::getenv("COHPACK_MEMORY_LIMIT");
  if (!v || !*v) return std::nullopt;
  char* end = nullptr;
  double bytes = std::strtod(v, &end);
  const std::string_view unit(end);
  constexpr std::string_view kUnits = "kMGT";
  if (unit.size() == 1 && kUnits.find(unit[0]) != std::string_view::npos)
    bytes *= std::pow(1024.0, double(kUnits.find(unit[0]) + 1));
  else if (!unit.empty())
    bytes = -1;
  if (!(bytes > 0) || !std::isfinite(bytes))
    throw InputError(std::string("COHPACK_MEMORY_LIMIT = '") + v +
                     "': expected a number of bytes > 0, optionally followed by k, M, G or T");
  return bytes;
}

// The cgroup v2 limit of this process (memory.max; "max" or absent: none).
std::optional<double> cgroup_limit() {
  std::ifstream self("/proc/self/cgroup");
  std::string line, path;
  while (std::getline(self, line))
    if (line.rfind("0::", 0) == 0) path = line.substr(3);
  if (path.empty()) return std::nullopt;
  std::ifstream max("/sys/fs/cgroup" + path + "/memory.max");
  std::string text;
  if (!(max >> text) || text == "max") return std::nullopt;
  char* end = nullptr;
  const double bytes = std::strtod(text.c_str(), &end);
  return *end == '\0' && bytes > 0 ? std::optional<double>(bytes) : std::nullopt;
}

}  // namespace

MemoryLimit memory_limit() {
  if (const std::optional<double> env = limit_from_environment())
    return {*env, "COHPACK_MEMORY_LIMIT"};
  MemoryLimit m;
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) m = {double(pages) * double(page), "the physical memory"};
  if (const std::optional<double> cg = cgroup_limit(); cg && (m.bytes == 0 || *cg < m.bytes))
    m = {*cg, "the cgroup's memory.max"};
  return m;
}

void check_memory(const MemoryEstimate& estimate, const std::string& file) {
  const MemoryLimit limit = memory_limit();
  // The test is written so that a NaN estimate (from inputs beyond any double) is refused too.
  if (limit.bytes == 0 || estimate.bytes() <= limit.bytes) return;
  throw InputError(file + ": the run would need about " + estimate.describe() + ", more than " +
                   limit.source + " (" + bytes_text(limit.bytes) +
                   "): reduce the largest of these (COHPACK_MEMORY_LIMIT=BYTES sets the limit)");
}

std::string unreadable_data_file(const std::filesystem::path& file) {
  const MemoryLimit limit = memory_limit();
  const double half = 0.5 * limit.bytes;
  const std::uintmax_t max = half > 0 && half < 1.8e19 ? std::uintmax_t(half) : UINTMAX_MAX;
  return unreadable_input(file, max, "half of " + limit.source);
}

void require_data_file(const std::filesystem::path& file, const std::string& role) {
  if (const std::string why = unreadable_data_file(file); !why.empty())
    throw InputError(file.string() + ": cannot read " + role + ": " + why);
}

}  // namespace cohpack
