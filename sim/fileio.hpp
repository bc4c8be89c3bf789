#pragma once
// Crash-safe output: every file is written to a temporary beside it and renamed into place.
#include <filesystem>
#include <functional>
#include <ostream>
#include <stdexcept>
#include <string>

namespace cohpack {

// An output that cannot be written (exit code 4).
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An input file (not a scene) that cannot be read or is malformed (exit code 2).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Write `path` atomically: the content goes to a temporary beside it (.NAME.tmpPID), which is
// renamed over `path` only once completely written, so `path` is always either its old content
// or the whole new one, also when the disk is full, a file size limit is hit or the process is
// killed (not synced to disk: a power loss can still lose the newest content). On failure the
// temporary is removed and OutputError says "cannot write PATH: REASON" (e.g. "No space left
// on device", "File too large"); a writer that throws leaves no temporary either.
void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& writer);
void write_file_atomic(const std::filesystem::path& path, const std::string& content);

// Removes the temporaries write_file_atomic is writing at the moment (in any thread), for a
// signal handler about to _exit: async-signal-safe (unlink only).
void remove_temporaries_in_progress() noexcept;

// The temporary beside `path` that write_file_atomic uses: same folder, hidden, .NAME.tmpPID.
std::filesystem::path temp_beside(const std::filesystem::path& path);

// Create a folder (and its parents), or throw OutputError naming it.
void ensure_directory(const std::filesystem::path& dir);

}  // namespace cohpack
