#pragma once
// Running the cohpack binary from tests: one temporary folder per process and test, so concurrent
// test runs (ctest -j, the sanitizer build) never share outputs.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

namespace cohpack::test {

namespace fs = std::filesystem;

struct Result {
  int code;            // exit code, -1 when killed by a signal
  std::string output;  // stdout + stderr
};

// A word for the shell, quoted: 'it'\''s'.
inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// `cohpack ARGS` through the shell (ARGS may hold redirections and quotes).
inline Result run_cohpack(const std::string& args) {
  const std::string cmd = shell_quote(COHPACK_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string out;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), int(buf.size()), pipe)) out += buf.data();
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

inline fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cohpack_cli_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every regular file under `dir` (path relative to it) with its content.
inline std::map<std::string, std::string> files_under(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return files;
}

inline std::size_t lines(const fs::path& p) {
  const std::string s = slurp(p);
  return std::size_t(std::count(s.begin(), s.end(), '\n'));
}

// Where a started cohpack's stdout and stderr go: /dev/null, or a pipe nobody reads (its read
// end closed before cohpack starts, as `cohpack ... | true` leaves it: every write fails).
enum class ChildOutput { Null, ClosedPipe };

// Starts `cohpack ARGS...` in the background; `ignore_sighup` starts it as nohup would.
inline pid_t start_cohpack(const std::vector<std::string>& args,
                           ChildOutput output = ChildOutput::Null, bool ignore_sighup = false) {
  int fds[2] = {-1, -1};
  if (output == ChildOutput::ClosedPipe) REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(COHPACK_BINARY)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    int fd = fds[1];
    if (output == ChildOutput::ClosedPipe)
      ::close(fds[0]);
    else
      fd = ::open("/dev/null", O_WRONLY);
    dup2(fd, 1);
    dup2(fd, 2);
    signal(SIGPIPE, SIG_DFL);  // as from a shell
    if (ignore_sighup) signal(SIGHUP, SIG_IGN);
    execv(COHPACK_BINARY, argv.data());
    _exit(127);
  }
  if (output == ChildOutput::ClosedPipe) {
    ::close(fds[0]);
    ::close(fds[1]);
  }
  return pid;
}

// Waits (up to 2 min) until the run in `out` has written `rows` time-series rows.
inline void wait_for_rows(const fs::path& out, std::size_t rows) {
  const auto t0 = std::chrono::steady_clock::now();
  while (lines(out / "timeseries.csv") < rows + 1 &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

// The exit code of a started cohpack (-signal when killed).
inline int wait_exit(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// Starts `cohpack ARGS...`, waits until the run has written `rows` time-series rows, sends
// `sig`, and returns the exit code (-signal when killed).
inline int run_and_signal(const std::vector<std::string>& args, const fs::path& out,
                          std::size_t rows, int sig, bool ignore_sighup = false) {
  const pid_t pid = start_cohpack(args, ChildOutput::Null, ignore_sighup);
  wait_for_rows(out, rows);
  kill(pid, sig);
  return wait_exit(pid);
}

// run_and_signal for a run into a folder that already holds a run's series: waits until the new
// run has put its own timeseries.csv in place (another inode) and written `rows` rows to it.
inline int rerun_and_signal(const std::vector<std::string>& args, const fs::path& out,
                            std::size_t rows, int sig) {
  const fs::path series = out / "timeseries.csv";
  const auto inode = [&] {
    struct stat st {};
    return ::stat(series.c_str(), &st) == 0 ? st.st_ino : ino_t(0);
  };
  const ino_t earlier = inode();
  const pid_t pid = start_cohpack(args);
  const auto t0 = std::chrono::steady_clock::now();
  while ((inode() == earlier || lines(series) < rows + 1) &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(pid, sig);
  return wait_exit(pid);
}

}  // namespace cohpack::test
