#include "sim/run_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <random>
#include <thread>

#include <nlohmann/json.hpp>

#include "sim/fileio.hpp"
#include "sim/input_file.hpp"
#include "sim/memory.hpp"
#include "sim/run.hpp"

namespace cohpack {

namespace {
constexpr char kIdPrefix[] = "# run_id = \"";
}

std::string new_run_id() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &utc);
  std::random_device rd;
  const unsigned long long bits = (static_cast<unsigned long long>(rd()) << 32) ^ rd();
  char id[64];
  std::snprintf(id, sizeof id, "%s-%016llx", stamp, bits);
  return id;
}

std::string scene_copy(const std::string& run_id, const std::string& resolved_toml) {
  return kIdPrefix + run_id +
         "\"  (the run this folder's scene.toml, summary.json, checkpoint.bin and log.txt "
         "belong to)\n" +
         resolved_toml;
}

std::optional<std::string> scene_copy_run_id(const std::filesystem::path& scene_toml) {
  if (!unreadable_input(scene_toml, kMaxSceneBytes).empty()) return std::nullopt;
  std::ifstream in(scene_toml);
  std::string line;
  if (!std::getline(in, line) || line.rfind(kIdPrefix, 0) != 0) return std::nullopt;
  const std::size_t begin = sizeof kIdPrefix - 1;
  const std::size_t end = line.find('"', begin);
  if (end == std::string::npos || end == begin) return std::nullopt;
  return line.substr(begin, end - begin);
}

bool FolderState::finished() const {
  return summary_is_current() && (*stop_reason == to_string(StopReason::TEnd) ||
                                  *stop_reason == to_string(StopReason::Settled));
}

FolderState read_folder_state(const std::filesystem::path& out) {
  FolderState f;
  std::error_code ec;
  f.has_scene = std::filesystem::exists(out / "scene.toml", ec);
  if (f.has_scene) f.scene_run_id = scene_copy_run_id(out / "scene.toml");
  // Not a regular file (a FIFO would block the read): no summary.
  if (!unreadable_data_file(out / "summary.json").empty()) return f;
  std::ifstream in(out / "summary.json");
  if (!in) return f;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    const nlohmann::json& run = j.at("run");
    f.stop_reason = run.at("stop_reason").get<std::string>();
    if (run.contains("run_id")) f.summary_run_id = run["run_id"].get<std::string>();
  } catch (const nlohmann::json::exception&) {
    f.stop_reason.reset();
    f.summary_run_id.reset();
  }
  return f;
}

namespace {

// The pid the holder wrote, as text ("unknown" when it has not written it yet).
std::string holder_of(const std::filesystem::path& file) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    std::ifstream in(file);
    std::string pid;
    std::getline(in, pid);
    if (!pid.empty() && pid.find_first_not_of("0123456789") == std::string::npos) return pid;
    // The holder writes its pid right after it takes the lock.
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return "unknown";
}

}  // namespace

FolderLock::FolderLock(const std::filesystem::path& dir) {
  const std::filesystem::path f = file(dir);
  fd_ = ::open(f.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd_ < 0)
    throw OutputError("cannot lock output folder " + dir.string() + ": " + f.string() + ": " +
                      std::strerror(errno));
  struct stat st {};
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    throw OutputError("cannot lock output folder " + dir.string() + ": " + f.string() +
                      " is not a regular file");
  }
  while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    const int err = errno;
    ::close(fd_);
    if (err == EWOULDBLOCK) {
      const std::string pid = holder_of(f);
      throw OutputError(dir.string() + " is in use by another cohpack run (pid " + pid +
                        ", which holds " + f.string() +
                        "): two runs in one folder would mix their files; wait for it to end, "
                        "stop it (kill -INT " +
                        pid + "), or choose another --out");
    }
    throw OutputError("cannot lock output folder " + dir.string() + ": " + f.string() + ": " +
                      std::strerror(err));
  }
  // Overwrite in place, then cut: no new block is needed when the disk is full (the run then
  // fails at its first real output, exit 4), and a reader never sees an empty file in between.
  // Not noting the pid only leaves the refusal message of a second run without it.
  const std::string pid = std::to_string(::getpid()) + "\n";
  [[maybe_unused]] const bool noted =
      ::pwrite(fd_, pid.data(), pid.size(), 0) == ssize_t(pid.size()) &&
      ::ftruncate(fd_, off_t(pid.size())) == 0;
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace cohpack
