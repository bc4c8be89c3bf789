// Output files on a full disk: write_file_atomic keeps the old file whole and names the path,
// the time series (an append log) reports the failure. A file size limit (RLIMIT_FSIZE with
// SIGXFSZ ignored, so that write() fails with EFBIG) stands in for a full disk: tests run as
// root in CI, where mode bits do not stop writes; /dev/full gives the real ENOSPC.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "sim/fileio.hpp"
#include "sim/run.hpp"

using namespace cohpack;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cohpack_fileio_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every file in `dir` whose name starts with '.' (the temporaries of write_file_atomic).
std::vector<std::string> hidden_files(const fs::path& dir) {
  std::vector<std::string> found;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().front() == '.') found.push_back(e.path().string());
  return found;
}

// Files of this process can grow to at most `bytes` while it lives; SIGXFSZ is ignored, so a
// write past the limit fails with EFBIG as one on a full disk fails with ENOSPC.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    REQUIRE(getrlimit(RLIMIT_FSIZE, &old_) == 0);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim = old_;
    lim.rlim_cur = bytes;
    REQUIRE(setrlimit(RLIMIT_FSIZE, &lim) == 0);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;

 private:
  rlimit old_{};
  void (*old_handler_)(int) = SIG_DFL;
};

Sample a_sample(int k) {
  Sample s;
  s.time = 1e-4 * k;
  s.step = 1000 * k;
  s.energy.kinetic = 1.2345678901e-9 * k;
  s.mean_speed = 0.01;
  s.contacts = std::size_t(k);
  s.coordination = 1.5;
  s.bed_height = 1e-3;
  return s;
}

}  // namespace

TEST_CASE("fileio: write_file_atomic replaces a file whole and leaves no temporary", "[fileio]") {
  const fs::path d = temp_dir("replace");
  const fs::path f = d / "summary.json";
  write_file_atomic(f, std::string("old\n"));
  CHECK(slurp(f) == "old\n");
  write_file_atomic(f, [](std::ostream& out) { out << "new " << 42 << "\n"; });
  CHECK(slurp(f) == "new 42\n");
  CHECK(hidden_files(d).empty());
}

TEST_CASE("fileio: a write past a file size limit keeps the old file and names the path",
          "[fileio]") {
  const fs::path d = temp_dir("limit");
  const fs::path f = d / "final_state.csv";
  const std::string old(1000, 'o');
  write_file_atomic(f, old);
  const std::string big(20000, 'n');
  SECTION("string content") {
    const FileSizeLimit limit(4096);
    try {
      write_file_atomic(f, big);
      FAIL("no OutputError");
    } catch (const OutputError& e) {
      const std::string msg = e.what();
      INFO(msg);
      CHECK(msg.find("cannot write " + f.string()) != std::string::npos);
      CHECK(msg.find(std::strerror(EFBIG)) != std::string::npos);
    }
  }
  SECTION("stream writer") {
    const FileSizeLimit limit(4096);
    CHECK_THROWS_AS(write_file_atomic(f, [&](std::ostream& out) { out << big; }), OutputError);
  }
  CHECK(slurp(f) == old);
  CHECK(hidden_files(d).empty());
  // Under the limit the same call works.
  write_file_atomic(f, std::string(2000, 's'));
  CHECK(slurp(f).size() == 2000);
}

TEST_CASE("fileio: a writer that throws leaves the old file and no temporary", "[fileio]") {
  const fs::path d = temp_dir("throws");
  const fs::path f = d / "scene.toml";
  write_file_atomic(f, std::string("kept\n"));
  CHECK_THROWS_AS(write_file_atomic(f,
                                    [](std::ostream& out) {
                                      out << "partial";
                                      throw std::runtime_error("formatting failed");
                                    }),
                  std::runtime_error);
  CHECK(slurp(f) == "kept\n");
  CHECK(hidden_files(d).empty());
}

TEST_CASE("fileio: unwritable destinations are OutputErrors naming the path", "[fileio]") {
  const fs::path d = temp_dir("unwritable");
  write_file_atomic(d / "a_file", std::string("x"));
  SECTION("a path through a regular file") {
    try {
      write_file_atomic(d / "a_file" / "summary.json", std::string("{}"));
      FAIL("no OutputError");
    } catch (const OutputError& e) {
      CHECK(std::string(e.what()).find((d / "a_file" / "summary.json").string()) !=
            std::string::npos);
    }
    CHECK_THROWS_AS(ensure_directory(d / "a_file" / "frames"), OutputError);
  }
  SECTION("a folder where the file should be") {
    fs::create_directories(d / "box.vtp");
    CHECK_THROWS_AS(write_file_atomic(d / "box.vtp", std::string("x")), OutputError);
    CHECK(fs::is_directory(d / "box.vtp"));
  }
  CHECK(hidden_files(d).empty());
  CHECK(slurp(d / "a_file") == "x");
}

TEST_CASE("fileio: the time series on a full disk (/dev/full) is an OutputError naming it",
          "[fileio]") {
  if (!fs::exists("/dev/full")) {
    WARN("no /dev/full on this machine: not checked");
    return;
  }
  CHECK_THROWS_WITH(
      [] {
        TimeSeriesWriter w("/dev/full");
        for (int k = 0; k < 3; ++k) w.on_sample(a_sample(k));
      }(),
      Catch::Contains("/dev/full"));
}

TEST_CASE("fileio: the time series past a file size limit: complete rows, then an OutputError",
          "[fileio]") {
  const fs::path d = temp_dir("timeseries");
  const fs::path f = d / "timeseries.csv";
  {
    const FileSizeLimit limit(2000);
    TimeSeriesWriter w(f);
    int k = 0;
    CHECK_THROWS_WITH(
        [&] {
          for (; k < 1000; ++k) w.on_sample(a_sample(k));
        }(),
        Catch::Contains(f.string()));
    CHECK(k > 3);  // some rows went in before the limit
  }
  // An append log: every line but the last is a whole row; the last may be cut at the limit
  // (readers drop a line without its newline, or with fewer than 32 fields).
  const std::string text = slurp(f);
  CHECK(text.size() <= 2000);
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  CHECK(line.rfind("t,step,kinetic,", 0) == 0);
  int rows = 0;
  const std::size_t whole = text.rfind('\n');
  std::size_t pos = text.find('\n') + 1;
  while (pos <= whole) {
    const std::size_t end = text.find('\n', pos);
    const std::string row = text.substr(pos, end - pos);
    CHECK(std::count(row.begin(), row.end(), ',') == 13 + 18);  // and the 6 walls' x, y, z
    ++rows;
    pos = end + 1;
  }
  CHECK(rows > 3);
}
