#pragma once
// An output folder's life cycle: which run its files belong to, and who is writing it.
//
// Each run gets a run id when it starts, written into OUT/scene.toml (its first line, a TOML
// comment), summary.json (run.run_id), checkpoint.bin and log.txt. scene.toml is the first file a
// run writes, so a new run in a finished run's folder makes the earlier summary.json stale the
// moment it starts: that summary counts only while its run id is the one scene.toml names.
// OUT/run.lock (flock) makes one run or resume at a time the folder's only writer.
#include <filesystem>
#include <optional>
#include <string>

namespace cohpack {

// A new run's id: its UTC start time and 64 random bits, "20250102T030405Z-0123456789abcdef".
std::string new_run_id();

// The text of OUT/scene.toml: a first line naming the run id (a comment, so the file still loads
// as a scene), then the resolved scene.
std::string scene_copy(const std::string& run_id, const std::string& resolved_toml);

// What a run folder's scene.toml and summary.json say about its runs.
struct FolderState {
  bool has_scene = false;                     // OUT/scene.toml exists
  std::optional<std::string> scene_run_id;    // its run id (none: an older cohpack's, or edited)
  std::optional<std::string> stop_reason;     // summary.json run.stop_reason (none: no summary)
  std::optional<std::string> summary_run_id;  // summary.json run.run_id (none: an older cohpack's)
  // summary.json is of the run scene.toml names (or no scene.toml says otherwise). A run started
  // in the folder later makes the earlier run's summary stale until it writes its own.
  bool summary_is_current() const {
    return stop_reason && (!has_scene || scene_run_id == summary_run_id);
  }
  // The run scene.toml names has finished (summary.json of that run says t_end or settled).
  bool finished() const;
};

// Reads OUT/scene.toml's first line and OUT/summary.json; a summary that is not valid JSON, or
// lacks run.stop_reason (cut by a crash), counts as none.
FolderState read_folder_state(const std::filesystem::path& out);

// The run id on the first line of a scene copy; none when the file is missing or has no such line.
std::optional<std::string> scene_copy_run_id(const std::filesystem::path& scene_toml);

// OUT/run.lock held for the life of the object: an output folder has one writer at a time. It is
// an flock, so the kernel releases it however the process ends (a SIGKILL leaves no stale lock).
// The file holds the holder's pid, for the message of the run refused, and stays in the folder
// (removing it would let two runs lock two different files).
class FolderLock {
 public:
  // Throws OutputError (exit 4) when another process holds the folder, naming its pid, or when
  // the lock file cannot be opened.
  explicit FolderLock(const std::filesystem::path& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

  static std::filesystem::path file(const std::filesystem::path& dir) { return dir / "run.lock"; }

 private:
  int fd_ = -1;
};

}  // namespace cohpack
