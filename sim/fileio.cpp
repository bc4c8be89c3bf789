#include "sim/fileio.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <sstream>
#include <system_error>

namespace cohpack {

namespace {

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& why) {
  throw OutputError("cannot write " + path.string() + ": " + why);
}

// The temporaries being written, for remove_temporaries_in_progress: lock-free slots a signal
// handler can read. A write beyond kSlots at once (never, with cohpack's few writer threads) is
// only not removed by the handler.
constexpr int kSlots = 32;
std::atomic<const char*> g_in_progress[kSlots];
static_assert(std::atomic<const char*>::is_always_lock_free);

// Removes the temporary unless the rename succeeded (also when the writer throws); listed in
// g_in_progress meanwhile, from before it is created.
struct TempGuard {
  explicit TempGuard(std::filesystem::path path) : tmp(std::move(path)) {
    for (int k = 0; k < kSlots && slot < 0; ++k) {
      const char* empty = nullptr;
      if (g_in_progress[k].compare_exchange_strong(empty, tmp.c_str())) slot = k;
    }
  }
  TempGuard(const TempGuard&) = delete;
  TempGuard& operator=(const TempGuard&) = delete;
  ~TempGuard() {
    if (slot >= 0) g_in_progress[slot].store(nullptr);
    if (keep) return;
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
  }
  const std::filesystem::path tmp;
  int slot = -1;
  bool keep = false;
};

}  // namespace

void remove_temporaries_in_progress() noexcept {
  for (auto& s : g_in_progress)
    if (const char* p = s.load()) ::unlink(p);
}

// Same folder (so the rename stays on one file system), hidden, and unique to the process.
std::filesystem::path temp_beside(const std::filesystem::path& path) {
  std::string name(1, '.');
  name += path.filename().string();
  name += ".tmp";
  name += std::to_string(getpid());
  return path.parent_path() / name;
}

void write_file_atomic(const std::filesystem::path& path, const std::string& content) {
  TempGuard guard(temp_beside(path));
  const int fd = ::open(guard.tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) fail(path, std::strerror(errno));
  // POSIX write() rather than a stream, so that the reason of a failure (ENOSPC, EFBIG, EIO,
  // EDQUOT) is the one reported.
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      fail(path, std::strerror(err));
    }
    p += n;
    left -= std::size_t(n);
  }
  // close() reports delayed write errors on some file systems (NFS, quotas).
  if (::close(fd) != 0) fail(path, std::strerror(errno));
  std::error_code ec;
  std::filesystem::rename(guard.tmp, path, ec);
  if (ec) fail(path, ec.message());
  guard.keep = true;
}

void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& writer) {
  std::ostringstream out;
  writer(out);
  if (!out) fail(path, "the content could not be formatted");
  write_file_atomic(path, std::move(out).str());
}

void ensure_directory(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw OutputError("cannot create output folder " + dir.string() + ": " +
                      (ec ? ec.message() : std::string("not a folder")));
}

}  // namespace cohpack
