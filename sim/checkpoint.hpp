#pragma once
// OUT/checkpoint.bin: everything a run needs to continue bit-identically. Binary, native
// little-endian doubles (exact), a format version and a 64-bit checksum; a file that is cut,
// damaged or from another format is rejected with an InputError naming it. Version 2 added the
// run id; version 1 files (an older cohpack's) are refused with a message saying so.
#include <cstdint>
#include <filesystem>
#include <string>

#include "sim/neighbour_list.hpp"
#include "sim/run.hpp"
#include "sim/system.hpp"

namespace cohpack {

struct Checkpoint {
  CheckpointKind kind = CheckpointKind::Periodic;
  std::string run_id;         // the run it belongs to (sim/run_folder.hpp); format version 2 on
  std::string resolved_toml;  // the scene, every default filled in
  Box box;                    // the bed's box (lz may have come from initial_porosity)
  bool inserted = true;       // the bed was inserted (false: read from particles.initial_state)
  int threads = 1;            // results are bit-identical for a given thread count
  // The time loop draws no random numbers after insertion, so the RNG has no state to keep: the
  // seed is in the scene.
  SystemSnapshot system;
  LoopState loop;
};

// Atomic (temporary + rename). Throws OutputError naming the file.
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& ck);
// Throws InputError naming the file and what is wrong with it.
Checkpoint read_checkpoint(const std::filesystem::path& file);

}  // namespace cohpack
