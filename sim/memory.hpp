#pragma once
// The memory a scene's run needs, estimated from the scene before anything is allocated, and
// the memory the machine has: a scene needing more is refused at once (exit 2) instead of
// allocating for a minute and dying of std::bad_alloc or the OOM killer.
#include <filesystem>
#include <string>

#include "sim/input_file.hpp"
#include "sim/scene.hpp"

namespace cohpack {

// What a run of N particles holds at its peak, in bytes (doubles: the inputs may be far beyond
// any integer). The program itself with VTK and the renders' buffers: measured 310 MB at most
// (peak RSS of runs of 300 to 30000 particles). Per particle: the state, the solver's lists, a
// checkpoint's snapshot, the frames and the analysis; measured 1 to 1.4 kB (the demo's bed at
// 1000 and 10000 particles, tests/test_robustness_faults.cpp), so 8 kB leaves room for denser
// beds. The neighbour grid's and the insertion grid's cells follow from the box; the pairs of
// the neighbour list from the particles' number density and the list's reach (all pairs when
// the reach spans the box: a vdW cut-off of 1 m). Per pair: the partner, the tangential
// history and the pair constants (84 B), a checkpoint's copy and a rebuild's (36 B each).
struct MemoryEstimate {
  static constexpr double kBytesBase = 400e6;
  static constexpr double kBytesPerParticle = 8192;
  static constexpr double kBytesPerGridCell = 4;        // NeighbourList: a uint32 cell start
  static constexpr double kBytesPerInsertionCell = 24;  // insert_random: an empty std::vector
  static constexpr double kBytesPerPair = 192;
  double particles = 0, grid_cells = 0, insertion_cells = 0, list_pairs = 0;
  double bytes() const;
  // "12.3 GB (400 MB + 2e+09 particles x 8.19 kB, a neighbour grid of 1e+12 cells x 4 B, ...)".
  std::string describe() const;
};

// The estimate for a run of `scene` in a box `lz` high with particles of radius at most `r_max`
// and mean `r_mean`; `inserted`: the particles are placed by insert_random.
MemoryEstimate estimate_memory(const Scene& scene, double particles, double lz, double r_mean,
                               double r_max, bool inserted);
// The estimate before the radii are drawn: the box height from box.lz or initial_porosity, the
// radii from the size distribution (at most radius + truncate sigma, or + width / 2).
MemoryEstimate estimate_memory(const Scene& scene);

// What a run may use: the environment's COHPACK_MEMORY_LIMIT (bytes; a suffix k, M, G, T for
// powers of 1024) if set, else the smaller of the physical memory (sysconf) and the cgroup's
// memory.max (a container's or a Slurm job's limit). `source` says which.
struct MemoryLimit {
  double bytes = 0;
  std::string source;
};
MemoryLimit memory_limit();

// Throws InputError naming the file, the estimate and the limit when the estimate exceeds it.
void check_memory(const MemoryEstimate& estimate, const std::string& file);

// Data files (a state CSV, a checkpoint, a frame, a run's summary.json and series) are read
// only when regular files (sim/input_file.hpp) of at most half the memory limit: else
// InputError "FILE: cannot read ROLE: WHY".
void require_data_file(const std::filesystem::path& file, const std::string& role);
// Why `file` cannot be read as a data file, or "" when it can.
std::string unreadable_data_file(const std::filesystem::path& file);

}  // namespace cohpack
