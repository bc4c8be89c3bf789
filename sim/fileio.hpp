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

// Write `path` atomically: the writer fills a stream for a temporary file which replaces `path`
// only when complete. Throws OutputError naming the path.
void write_file_atomic(const std::filesystem::path& path,
                       const std::function<void(std::ostream&)>& writer);
void write_file_atomic(const std::filesystem::path& path, const std::string& content);

// Create a folder (and its parents), or throw OutputError naming it.
void ensure_directory(const std::filesystem::path& dir);

}  // namespace cohpack
