#pragma once
// Input files: only regular files of a bounded size are read. A FIFO would block the read
// forever, a device such as /dev/zero never ends, a directory is no file; a regular file larger
// than the limit would take the memory the run needs. Header-only: the scene fuzzer compiles the
// scene loader without the rest of sim/.
#include <sys/stat.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <string>

namespace cohpack {

// "1.5 GB", "512 MB", "8.19 kB", "12 B" (powers of 1000, 3 significant digits).
inline std::string bytes_text(double bytes) {
  static constexpr const char* kUnits[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  std::size_t u = 0;
  while (bytes >= 1000 && u + 1 < std::size(kUnits)) {
    bytes /= 1000;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g %s", bytes, kUnits[u]);
  return buf;
}

// A scene is a few kB; 16 MiB leaves room for any comments.
inline constexpr std::uintmax_t kMaxSceneBytes = std::uintmax_t(16) << 20;

// Why `file` cannot be read as an input of at most `max_bytes`, or "" when it can: "no such
// file", "it is a FIFO (named pipe), not a regular file", "20.1 MB, more than the 16.8 MB an
// input file may have (LIMIT_NOTE)", or the system's reason (a symbolic-link loop, a name too
// long).
inline std::string unreadable_input(const std::filesystem::path& file, std::uintmax_t max_bytes,
                                    const std::string& limit_note = {}) {
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0)
    return errno == ENOENT ? std::string("no such file") : std::string(std::strerror(errno));
  if (S_ISDIR(st.st_mode)) return "it is a directory";
  if (S_ISFIFO(st.st_mode)) return "it is a FIFO (named pipe), not a regular file";
  if (S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode)) return "it is a device, not a regular file";
  if (S_ISSOCK(st.st_mode)) return "it is a socket, not a regular file";
  if (!S_ISREG(st.st_mode)) return "it is not a regular file";
  if (std::uintmax_t(st.st_size) > max_bytes) {
    return bytes_text(double(st.st_size)) + ", more than the " + bytes_text(double(max_bytes)) +
           " an input file may have" + (limit_note.empty() ? "" : " (" + limit_note + ")");
  }
  return {};
}

}  // namespace cohpack
