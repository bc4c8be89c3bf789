// Issue 23, items 6-9 and the exit-code rule: computed counts and indices that do not fit their
// integers, scenes needing more memory than the machine has, paths the system refuses (too long,
// link loops, directories where files belong), inputs that are not regular files or too large,
// and stop signals in every command. Each ends with a message and exit 0, 2, 3, 4 or 130.
#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include <toml++/toml.h>

#include "sim/analysis.hpp"
#include "sim/check.hpp"
#include "sim/convert.hpp"
#include "sim/memory.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"
#include "tests/cli_helpers.hpp"

namespace fs = std::filesystem;
using cohpack::RangeError;
using cohpack::test::Result;
using cohpack::test::run_cohpack;
using cohpack::test::shell_quote;
using cohpack::test::slurp;
using cohpack::test::temp_dir;
using cohpack::test::write;

namespace {

// A tiny, fast scene (as tests/test_cli.cpp's): 30 soft spheres falling a short way.
std::string tiny_scene(const std::string& name = "tiny", const std::string& extra = "") {
  return "[run]\nname = \"" + name + R"("
dt = 2e-7
t_end = 2e-3
seed = 3

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 30
distribution = "uniform"
radius = 75e-6
width = 20e-6

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = "hertz"
cohesion = "sjkr"
cohesion_energy_density = 0.28
van_der_waals = true
hamaker = 21.1e-20
rolling = "cdt"
)" + extra;
}

// `cohpack ARGS` with at most `seconds` to finish (a hang fails the test rather than the suite).
Result cli(const std::string& args, int seconds = 60) {
  return run_cohpack("--version >/dev/null && timeout -s KILL " + std::to_string(seconds) + " " +
                     shell_quote(COHPACK_BINARY) + " " + args);
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Item 6: conversions of computed doubles to counts and indices

TEST_CASE("to_count and clamp_index: every double either fits or is refused by name",
          "[robustness]") {
  using cohpack::clamp_index;
  using cohpack::to_count;
  CHECK(to_count(3.0, 5, "three") == 3);
  CHECK(to_count(0.0, std::numeric_limits<std::int64_t>::max(), "zero") == 0);
  // 2^63 is the first double beyond int64; the largest below it converts.
  CHECK_THROWS_AS(to_count(9223372036854775808.0, std::numeric_limits<std::int64_t>::max(), "x"),
                  RangeError);
  CHECK(to_count(9223372036854774784.0, std::numeric_limits<std::int64_t>::max(), "x") ==
        9223372036854774784);
  CHECK(to_count(double(INT32_MAX), INT32_MAX, "x") == INT32_MAX);
  CHECK_THROWS_AS(to_count(double(INT32_MAX) + 1, INT32_MAX, "x"), RangeError);
  for (const double bad : {-1.0, 1e300, std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity(), std::nan("")})
    CHECK_THROWS_AS(to_count(bad, std::size_t(1) << 24, "slices"), RangeError);
  CHECK_THROWS_WITH(to_count(1e300, 100, "grid cells along z (box.lz / cell)", "; a smaller box"),
                    "grid cells along z (box.lz / cell) = 1e+300: expected a count in [0, 100]; "
                    "a smaller box");
  CHECK(clamp_index(2.0, 5) == 2);
  CHECK(clamp_index(1e300, 5) == 4);
  CHECK(clamp_index(-1e300, std::size_t(5)) == 0);
  CHECK(clamp_index(std::nan(""), 5L) == 0);
  CHECK(clamp_index(std::numeric_limits<double>::infinity(), 7) == 6);
}

TEST_CASE("analysis: a huge box is refused by name, a particle far outside it is binned",
          "[robustness]") {
  cohpack::State s;
  s.add(1, cohpack::Vec3(5e-4, 5e-4, 1e-4), 75e-6, 7870);
  s.add(2, cohpack::Vec3(3e-4, 5e-4, 1e-4), 75e-6, 7870);
  // analyze --box 1e300,...: the bed height's columns.
  CHECK_THROWS_AS(cohpack::analysis::analyze(s, nullptr, {1e300, 1e-3, 1e-3}), RangeError);
  CHECK_THROWS_WITH(cohpack::analysis::analyze(s, nullptr, {1e300, 1e-3, 1e-3}),
                    Catch::Matchers::Contains("bed height: columns along x") &&
                        Catch::Matchers::Contains("e+30"));
  // box.lz = 1e300 with a bed of particles that tall.
  cohpack::State tall = s;
  tall.add(3, cohpack::Vec3(5e-4, 5e-4, 1e299), 75e-6, 7870);
  CHECK_THROWS_AS(cohpack::analysis::analyze(tall, nullptr, {1e-3, 1e-3, 1e300}), RangeError);
  CHECK_THROWS_WITH(cohpack::analysis::analyze(tall, nullptr, {1e-3, 1e-3, 1e300}),
                    Catch::Matchers::Contains("porosity profile: slices"));
  // A particle flung to 1e293 m or to NaN (a failed run's state): the profiles end at the lid.
  cohpack::State flung = s;
  flung.add(4, cohpack::Vec3(1e293, -1e293, 1e293), 75e-6, 7870);
  flung.add(5, cohpack::Vec3(std::nan(""), 5e-4, std::nan("")), 75e-6, 7870);
  const cohpack::analysis::Analysis a =
      cohpack::analysis::analyze(flung, nullptr, {1e-3, 1e-3, 1e-3});
  CHECK(a.particles == 4);
  REQUIRE_FALSE(a.profile.z_edges.empty());
  CHECK(a.profile.z_edges.back() == 1e-3);
}

TEST_CASE("cli: analyze --box 1e300 and box.lz = 1e300 exit 2 naming what overflowed",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_box");
  write(d, "state.csv", "id,x,y,z,radius\n1,5e-4,5e-4,1e-4,75e-6\n2,3e-4,5e-4,1e-4,75e-6\n");
  Result r = cli("analyze " + (d / "state.csv").string() + " --box 1e300,1e-3,1e-3 --density 7870");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "error: bed height: columns along x (box lx / column width) = "));
  const fs::path lz_scene = write(d, "lz.toml", [&] {
    std::string t = tiny_scene("tall");
    t.replace(t.find("initial_porosity = 0.8"), 22, "lz = 1e300");
    return t;
  }());
  for (const std::string& cmd :
       std::vector<std::string>{"check", "run --out " + (d / "o").string()}) {
    r = cli(cmd + " " + lz_scene.string());
    INFO(r.output);
    CHECK(r.code == 2);
    CHECK(contains(r.output, lz_scene.string() + ": the run would need about "));
    CHECK(contains(r.output, "a neighbour grid of "));
    CHECK_FALSE(fs::exists(d / "o"));
  }
}

TEST_CASE("cli: an initial velocity of 1e300 fails the run with exit 3 and its failure outputs",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_fast");
  write(d, "pair.csv",
        "id,x,y,z,radius,vx,vy,vz\n7,3e-4,5e-4,5e-4,75e-6,1e300,0,0\n9,7e-4,5e-4,5e-4,75e-6,0,0,"
        "0\n");
  const fs::path scene = write(d, "pair.toml", R"([run]
name = "pair"
dt = 1e-7
t_end = 2e-4

[box]
lx = 1e-3
ly = 1e-3
lz = 1e-3

[particles]
initial_state = "pair.csv"

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42

[contact]
model = "hooke"

[gravity]
g = [0.0, 0.0, 0.0]
)");
  const fs::path out = d / "o";
  const Result r = cli("run " + scene.string() + " --allow-large-dt --out " + out.string());
  INFO(r.output);
  CHECK(r.code == 3);
  CHECK(contains(r.output, "particle id 7"));
  CHECK(contains(r.output, "checkpoint (failed) written at step 1"));
  CHECK(fs::is_regular_file(out / "final_state.csv"));
  CHECK(fs::is_regular_file(out / "particles.pvd"));
  CHECK(contains(slurp(out / "summary.json"), "\"stop_reason\": \"failed\""));
}

// ---------------------------------------------------------------------------------------------
// Item 7: memory

TEST_CASE("cli: a scene needing more memory than the machine is refused at once with exit 2",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_memory");
  const auto scene_with = [&](const std::string& name,
                              const std::vector<std::pair<std::string, std::string>>& edits) {
    std::string t = tiny_scene(name);
    for (const auto& [from, to] : edits) t.replace(t.find(from), from.size(), to);
    return write(d, name + ".toml", t);
  };
  const std::vector<fs::path> scenes = {
      scene_with("count", {{"count = 30", "count = 2000000000"}}),
      // 1 m x 1 m at the demo's density (1000 particles per 2.5 mm x 2.5 mm).
      scene_with("metre", {{"lx = 1e-3\nly = 1e-3", "lx = 1.0\nly = 1.0"},
                           {"count = 30", "count = 160000000"}}),
      scene_with("lz", {{"initial_porosity = 0.8", "lz = 1e10"}}),
      scene_with("porosity", {{"initial_porosity = 0.8", "initial_porosity = 0.9999999999999999"}}),
      // A vdW cut-off of 1 m lists every pair: 5e9 of them.
      scene_with("reach", {{"lx = 1e-3\nly = 1e-3", "lx = 0.025\nly = 0.025"},
                           {"count = 30", "count = 100000"},
                           {"rolling = \"cdt\"", "rolling = \"cdt\"\nvdw_cutoff = 1.0"}}),
  };
  for (const fs::path& scene : scenes) {
    for (const std::string& cmd :
         std::vector<std::string>{"check", "run --out " + (d / "o").string()}) {
      const auto t0 = std::chrono::steady_clock::now();
      const Result r = cli(cmd + " " + scene.string());
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      INFO(cmd << " " << scene.string() << "\n" << r.output);
      CHECK(r.code == 2);
      CHECK(contains(r.output, "error: " + scene.string() + ": the run would need about "));
      CHECK(contains(r.output, ", more than "));
      CHECK(seconds < 10);  // refused before allocating, not after a minute of it
      CHECK_FALSE(fs::exists(d / "o"));
    }
  }
  // check shows the estimate; the limit can be set, and a bad setting is refused.
  const fs::path tiny = write(d, "tiny.toml", tiny_scene());
  Result r = cli("check " + tiny.string());
  CHECK(r.code == 0);
  CHECK(contains(r.output, "memory (estimate)"));
  const auto with_limit = [&](const std::string& limit) {
    return run_cohpack("--version >/dev/null && COHPACK_MEMORY_LIMIT=" + limit + " " +
                       shell_quote(COHPACK_BINARY) + " check " + tiny.string());
  };
  r = with_limit("100k");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "more than COHPACK_MEMORY_LIMIT (102 kB)"));
  CHECK(with_limit("1G").code == 0);
  r = with_limit("lots");
  CHECK(r.code == 2);
  CHECK(contains(r.output, "COHPACK_MEMORY_LIMIT = 'lots': expected a number of bytes > 0"));
}

TEST_CASE("cli: resuming on a machine with too little memory is refused", "[robustness][cli]") {
  const fs::path d = temp_dir("rb_resume_memory");
  std::string t =
      tiny_scene("resume", "\n[output]\nsnapshots = false\nplots = false\nmovie = false\n");
  t.replace(t.find("t_end = 2e-3"), 12, "t_end = 0.05\nsettle_check_every = 100");
  const fs::path scene = write(d, "s.toml", t);
  const fs::path out = d / "out";
  REQUIRE(cohpack::test::run_and_signal({"run", scene.string(), "--out", out.string()}, out, 3,
                                        SIGINT) == 130);
  const Result r = run_cohpack("--version >/dev/null && COHPACK_MEMORY_LIMIT=100M " +
                               shell_quote(COHPACK_BINARY) + " run --resume " + out.string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output, (out / "checkpoint.bin").string() + ": the run would need about "));
  CHECK(cli("run --resume " + out.string()).code == 0);
}

TEST_CASE("cli: runs with extreme physical values end with exit 0 or 3, a stop line",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_extreme_runs");
  const fs::path scene =
      write(d, "s.toml",
            tiny_scene("x", "\n[output]\nsnapshots = false\nplots = false\nmovie = false\n"));
  for (const std::string set :
       {"gravity.g=[1e300,0.0,1e300]", "contact.hamaker=1e300", "material.density=1e300",
        "contact.h_min=5e-324", "contact.cohesion_energy_density=1e300", "contact.vdw_cutoff=1.0",
        "material.friction=1e300"}) {
    const Result r = cli("run " + scene.string() + " --set '" + set + "' --out " +
                         (d / "o").string() + " --force");
    INFO(set << "\n" << r.output);
    CHECK((r.code == 0 || r.code == 3));
    CHECK(contains(r.output, "stopped: "));
  }
}

TEST_CASE("cli: an allocation failure the estimate did not foresee exits 2 with a message",
          "[robustness][cli]") {
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer reserves terabytes of address space (no ulimit -v) and aborts on a failed
  // allocation instead of throwing std::bad_alloc: there is nothing to test under it.
  WARN("not run under AddressSanitizer");
  return;
#endif
  const fs::path d = temp_dir("rb_bad_alloc");
  std::string t = tiny_scene("many");
  t.replace(t.find("lx = 1e-3\nly = 1e-3"), 19, "lx = 0.03\nly = 0.03");
  t.replace(t.find("count = 30"), 10, "count = 20000000");
  const fs::path scene = write(d, "many.toml", t);
  // 1.5 GB of address space, and a limit that lets the scene past the estimate.
  const Result r = run_cohpack(
      "--version >/dev/null && ulimit -v 1500000 && "
      "COHPACK_MEMORY_LIMIT=1T " +
      shell_quote(COHPACK_BINARY) + " check " + scene.string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "error: out of memory"));
}

// ---------------------------------------------------------------------------------------------
// Item 8: paths the system refuses

TEST_CASE("cli: long names and paths, link loops and a directory for checkpoint.bin",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_paths");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  const std::string long_name(100000, 'a');
  // A scene value: refused by the loader, naming the key.
  Result r = cli("check " + scene.string() + " --set 'run.name=\"" + long_name + "\"'");
  CHECK(r.code == 2);
  CHECK(contains(r.output, "run.name = \"aaaa"));
  CHECK(contains(r.output, "at most 200 letters"));
  r = cli("run " + scene.string() + " --set 'output.dir=\"" + (d / long_name).string() + "\"'");
  CHECK(r.code == 2);
  CHECK(contains(r.output, "output.dir = "));
  // A long --out is an output that cannot be written (exit 4), a long --resume or analyze
  // path an input that cannot be read (exit 2); each message names the path and the reason.
  const std::string too_long = (d / std::string(300, 'b') / "x").string();
  r = cli("run " + scene.string() + " --out " + too_long);
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(contains(r.output,
                 "error: cannot create output folder " + too_long + ": File name too long"));
  r = cli("run --resume " + too_long);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "error: --resume " + too_long + ": File name too long"));
  r = cli("analyze " + too_long + ".csv");
  CHECK(r.code == 2);
  CHECK(contains(r.output, "File name too long"));
  r = cli("check " + too_long + ".toml");
  CHECK(r.code == 2);
  CHECK(contains(r.output, "File name too long"));

  // A symbolic link loop, as the output folder, the run folder, the scene and the state.
  fs::create_symlink(d / "loop", d / "loop");
  for (const std::string& args :
       {"run " + scene.string() + " --out " + (d / "loop" / "x").string(),
        "run --resume " + (d / "loop").string(), "check " + (d / "loop").string(),
        "analyze " + (d / "loop" / "s.csv").string()}) {
    r = cli(args);
    INFO(args << "\n" << r.output);
    CHECK((r.code == 2 || r.code == 4));
    CHECK(contains(r.output, "Too many levels of symbolic links"));
  }
  r = cli("run " + scene.string() + " --out " + (d / "loop" / "x").string());
  CHECK(r.code == 4);

  // checkpoint.bin a directory: a resume is refused naming it (no abort).
  const fs::path out = d / "out";
  REQUIRE(cli("run " + scene.string() + " --out " + out.string()).code == 0);
  fs::remove(out / "summary.json");
  fs::create_directory(out / "checkpoint.bin");
  r = cli("run --resume " + out.string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output, (out / "checkpoint.bin").string() +
                               ": cannot read the checkpoint: it is a directory"));
}

// ---------------------------------------------------------------------------------------------
// Item 9: only regular files of a bounded size are read

TEST_CASE("cli: a FIFO or a device as an input is refused at once", "[robustness][cli]") {
  const fs::path d = temp_dir("rb_fifo");
  const fs::path fifo = d / "scene.toml";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  for (const std::string& args : {"check " + fifo.string(), "run " + fifo.string()}) {
    const Result r = cli(args, 20);
    INFO(r.output);
    CHECK(r.code == 2);
    CHECK(contains(r.output, fifo.string() + ": cannot read scene file: it is a FIFO"));
  }
  Result r = cli("check /dev/zero", 20);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "/dev/zero: cannot read scene file: it is a device"));
  const fs::path state_fifo = d / "state.csv";
  REQUIRE(mkfifo(state_fifo.c_str(), 0600) == 0);
  r = cli("analyze " + state_fifo.string() + " --box 1e-3,1e-3,1e-3 --density 7870", 20);
  CHECK(r.code == 2);
  CHECK(contains(r.output, state_fifo.string() + ": cannot read the state: it is a FIFO"));
  // initial_state from a device, and a FIFO as a run folder's checkpoint.bin.
  const fs::path scene = write(d, "dev.toml", [] {
    std::string t = tiny_scene("dev");
    t.replace(t.find("count = 30"), 10, "initial_state = \"/dev/zero\"");
    return t;
  }());
  r = cli("check " + scene.string(), 20);
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output,
                 "particles.initial_state = \"/dev/zero\": a path to an existing file "
                 "(/dev/zero: it is a device, not a regular file)"));
  const fs::path out = d / "out";
  const fs::path tiny = write(d, "tiny.toml", tiny_scene());
  REQUIRE(cli("run " + tiny.string() + " --out " + out.string()).code == 0);
  fs::remove(out / "summary.json");
  REQUIRE(mkfifo((out / "checkpoint.bin").c_str(), 0600) == 0);
  r = cli("run --resume " + out.string(), 20);
  CHECK(r.code == 2);
  CHECK(contains(r.output, "checkpoint.bin: cannot read the checkpoint: it is a FIFO"));
}

TEST_CASE("cli: input files beyond the size limit are refused naming the limit",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_size");
  // A scene of 17 MB (comments): more than the 16 MiB a scene may have.
  const fs::path big = d / "big.toml";
  {
    std::ofstream out(big);
    out << tiny_scene();
    const std::string comment = "# " + std::string(1000, 'x') + "\n";
    for (int k = 0; k < 17000; ++k) out << comment;
  }
  Result r = cli("check " + big.string());
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(contains(r.output,
                 "cannot read scene file: 17.1 MB, more than the 16.8 MB an input "
                 "file may have"));
  // A data file may have half the memory limit.
  std::string csv = "id,x,y,z,radius\n";
  for (int k = 0; k < 100; ++k) csv += std::to_string(k) + ",5e-4,5e-4,1e-4,75e-6\n";
  write(d, "state.csv", csv);
  r = run_cohpack("--version >/dev/null && COHPACK_MEMORY_LIMIT=2k " + shell_quote(COHPACK_BINARY) +
                  " analyze " + (d / "state.csv").string() +
                  " --box 1e-3,1e-3,1e-3 --density 7870");
  CHECK(r.code == 2);
  CHECK(contains(r.output,
                 "state.csv: cannot read the state: 2.41 kB, more than the 1.02 kB an "
                 "input file may have (half of COHPACK_MEMORY_LIMIT)"));
}

// ---------------------------------------------------------------------------------------------
// Stop signals: every command exits 130 (or stops cleanly), none dies of the signal

namespace {

// Whether process `pid` catches signal `sig` (its handler is installed: /proc/PID/status).
bool catches(pid_t pid, int sig) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("SigCgt:", 0) == 0)
      return (std::stoull(line.substr(7), nullptr, 16) >> (sig - 1)) & 1u;
  return false;
}

// Starts `cohpack ARGS...` with standard output a pipe that is already full (nobody reads it),
// so the command blocks at its first printed line: a signal then always finds it running.
pid_t start_blocked(const std::vector<std::string>& args, bool ignore_sighup = false) {
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  REQUIRE(fcntl(fds[1], F_SETFL, O_NONBLOCK) == 0);
  const std::string block(4096, 'x');
  while (::write(fds[1], block.data(), block.size()) > 0) {
  }
  REQUIRE(fcntl(fds[1], F_SETFL, 0) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::vector<char*> argv{const_cast<char*>(COHPACK_BINARY)};
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    dup2(fds[1], 1);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 2);
    signal(SIGPIPE, SIG_DFL);
    if (ignore_sighup) signal(SIGHUP, SIG_IGN);
    execv(COHPACK_BINARY, argv.data());
    _exit(127);
  }
  ::close(fds[1]);
  // The read end stays open (leaked to the end of the test process): the pipe stays full.
  return pid;
}

// Waits until `pid` runs cohpack (between fork and exec it is a copy of the test process, with
// Catch's handlers) and has installed its handler for `sig` (up to 30 s).
void wait_for_handler(pid_t pid, int sig) {
  const fs::path exe = "/proc/" + std::to_string(pid) + "/exe";
  const auto started = [&] {
    std::error_code ec;
    return fs::equivalent(fs::read_symlink(exe, ec), COHPACK_BINARY, ec) && catches(pid, sig);
  };
  const auto t0 = std::chrono::steady_clock::now();
  while (!started() && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

}  // namespace

TEST_CASE("cli: check, analyze, report and render exit 130 on every stop signal",
          "[robustness][cli]") {
  const fs::path d = temp_dir("rb_signals");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  const fs::path out = d / "out";
  REQUIRE(cli("run " + scene.string() + " --out " + out.string()).code == 0);
  const std::vector<std::vector<std::string>> commands = {
      {"check", scene.string()},
      {"analyze", (out / "final_state.csv").string()},
      {"report", scene.string(), "--runs", d.string(), "-o", (d / "report").string()},
  };
  for (const auto& args : commands)
    for (const int sig : {SIGHUP, SIGTERM, SIGINT, SIGQUIT, SIGUSR1, SIGALRM}) {
      const pid_t pid = start_blocked(args);
      wait_for_handler(pid, sig);
      kill(pid, sig);
      INFO(args[0] << " signal " << sig);
      CHECK(cohpack::test::wait_exit(pid) == 130);
    }
  // nohup: an ignored SIGHUP stays ignored; the command goes on until another signal.
  const pid_t pid = start_blocked(commands[0], true);
  wait_for_handler(pid, SIGTERM);
  kill(pid, SIGHUP);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  CHECK(waitpid(pid, nullptr, WNOHANG) == 0);
  kill(pid, SIGTERM);
  CHECK(cohpack::test::wait_exit(pid) == 130);

  // render prints nothing: it is signalled while it draws. Its PNG is written whole or not at
  // all, and no temporary is left.
  fs::path frame;
  for (const auto& e : fs::directory_iterator(out / "frames"))
    if (e.path().filename().string().rfind("particles_", 0) == 0) frame = e.path();
  REQUIRE(!frame.empty());
  const pid_t render = cohpack::test::start_cohpack(
      {"render", frame.string(), "-o", (d / "r.png").string(), "--size", "2400x1800"});
  wait_for_handler(render, SIGHUP);
  kill(render, SIGHUP);
  const int code = cohpack::test::wait_exit(render);
  CHECK((code == 130 || code == 0));
  for (const auto& e : fs::directory_iterator(d))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
}

TEST_CASE("cli: a run stopped by SIGUSR1 checkpoints and says so", "[robustness][cli]") {
  const fs::path d = temp_dir("rb_usr1");
  const fs::path scene = write(d, "s.toml", tiny_scene("usr1", R"(
[output]
snapshots = false
plots = false
movie = false
)"));
  std::string t = slurp(scene);
  t.replace(t.find("t_end = 2e-3"), 12, "t_end = 0.05\nsettle_check_every = 100");
  write(d, "s.toml", t);
  const fs::path out = d / "out";
  REQUIRE(cohpack::test::run_and_signal({"run", scene.string(), "--out", out.string()}, out, 5,
                                        SIGUSR1) == 130);
  CHECK(fs::is_regular_file(out / "checkpoint.bin"));
  CHECK(contains(slurp(out / "summary.json"), "interrupted by SIGUSR1"));
}

// ---------------------------------------------------------------------------------------------
// Fault injection: runs signalled or killed at random steps (and again while resuming) leave
// folders that either resume to the straight run's bytes or are refused with a message.

TEST_CASE("cli: fault injection at random steps: resumed to the same bytes, or refused",
          "[robustness][cli][checkpoint]") {
  const fs::path d = temp_dir("rb_faults");
  std::string t = tiny_scene("faults", R"(
[output]
every = 5e-4
snapshots = false
plots = false
movie = false
)");
  t.replace(t.find("t_end = 2e-3"), 12, "t_end = 4e-3\nsettle_check_every = 200");
  const fs::path scene = write(d, "s.toml", t);
  const fs::path straight = d / "straight";
  REQUIRE(cli("run " + scene.string() + " --out " + straight.string()).code == 0);
  const std::size_t rows = cohpack::test::lines(straight / "timeseries.csv") - 1;

  const unsigned seed = std::random_device{}();
  INFO("fault injection seed " << seed);
  std::mt19937 rng(seed);
  constexpr int kSignals[] = {SIGINT, SIGTERM, SIGHUP, SIGUSR1, SIGKILL, SIGKILL};
  const auto pick_signal = [&] { return kSignals[rng() % std::size(kSignals)]; };
  const auto stop_at = [&](std::size_t from) {
    return from + 1 + rng() % std::max<std::size_t>(1, (rows - from) * 3 / 4);
  };
  int resumed = 0, refused = 0;
  for (int trial = 0; trial < 4; ++trial) {
    const fs::path out = d / ("f" + std::to_string(trial));
    const int sig = pick_signal();
    const int first = cohpack::test::run_and_signal(
        {"run", scene.string(), "--out", out.string(), "--checkpoint-every", "0.05"}, out,
        stop_at(0), sig);
    INFO("trial " << trial << ": signal " << sig << " -> exit " << first);
    CHECK((first == 130 || first == 0 || first == -SIGKILL));
    // Half the time, a second fault while resuming.
    if (rng() % 2 == 0 && fs::exists(out / "checkpoint.bin")) {
      const int again = cohpack::test::run_and_signal(
          {"run", "--resume", out.string(), "--checkpoint-every", "0.05"}, out,
          stop_at(cohpack::test::lines(out / "timeseries.csv") - 1), pick_signal());
      INFO("second fault -> exit " << again);
      CHECK((again == 130 || again == 0 || again == 2 || again < 0));
    }
    const Result r = cli("run --resume " + out.string());
    INFO(r.output);
    if (r.code == 2) {
      // Refused: nothing to resume from (killed before its first checkpoint), said so.
      CHECK(contains(r.output, "error: "));
      CHECK(contains(r.output, out.string()));
      ++refused;
      continue;
    }
    REQUIRE(r.code == 0);
    ++resumed;
    CHECK(slurp(out / "final_state.csv") == slurp(straight / "final_state.csv"));
    CHECK(slurp(out / "timeseries.csv") == slurp(straight / "timeseries.csv"));
    CHECK(slurp(out / "particles.pvd") == slurp(straight / "particles.pvd"));
  }
  CHECK(resumed + refused == 4);
}

TEST_CASE("memory estimate: it bounds what a run uses", "[robustness][cli]") {
#if defined(__SANITIZE_ADDRESS__)
  WARN("not run under AddressSanitizer (its shadow memory is not the run's)");
  return;
#endif
  const fs::path d = temp_dir("rb_rss");
  struct Peak {
    double rss, estimate;
  };
  // The peak RSS of a short run of n particles (boxes of one height: the same bed, wider) and
  // the estimate for its scene.
  const auto peak = [&](int n) {
    std::string t = tiny_scene("rss" + std::to_string(n), R"(
[output]
every = 1e-4
snapshots = false
movie = false
)");
    const double side = 1e-3 * std::sqrt(n / 30.0);
    t.replace(t.find("lx = 1e-3\nly = 1e-3"), 19,
              "lx = " + std::to_string(side) + "\nly = " + std::to_string(side));
    t.replace(t.find("count = 30"), 10, "count = " + std::to_string(n));
    t.replace(t.find("t_end = 2e-3"), 12, "t_end = 3e-4");
    const fs::path scene = write(d, "rss" + std::to_string(n) + ".toml", t);
    const pid_t pid = cohpack::test::start_cohpack(
        {"run", scene.string(), "--out", (d / ("o" + std::to_string(n))).string()});
    int status = 0;
    rusage ru{};
    REQUIRE(wait4(pid, &status, 0, &ru) == pid);
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
    return Peak{double(ru.ru_maxrss) * 1024.0,
                cohpack::estimate_memory(cohpack::load_scene(scene)).bytes()};
  };
  const Peak small = peak(2000), large = peak(20000);
  const double per_particle = (large.rss - small.rss) / 18000.0;
  INFO("peak RSS " << small.rss << " B (2000 particles), " << large.rss
                   << " B (20000): " << per_particle << " B per particle");
  CHECK(per_particle < cohpack::MemoryEstimate::kBytesPerParticle / 4);
  CHECK(small.rss < small.estimate);
  CHECK(large.rss < large.estimate);
}

// ---------------------------------------------------------------------------------------------
// Every numeric scene key at the extremes of its type, through the whole of `cohpack check`
// (load, bed, derived quantities, time-step verdict): a SceneError or InputError, or a result;
// nothing else (no other exception, no crash, no hang, no huge allocation).

TEST_CASE("scene values at the extremes: check refuses each by name or accepts it",
          "[robustness]") {
  const fs::path d = temp_dir("rb_extremes");
  const fs::path file = write(d, "tiny.toml", tiny_scene());
  const cohpack::Scene base = cohpack::load_scene(file);
  // The keys: every number (or array of numbers) of the resolved scene, defaults included.
  std::vector<std::pair<std::string, bool>> keys;  // section.key, is an array
  const toml::table resolved = toml::parse(base.resolved_toml);
  for (const auto& [section, table] : resolved)
    if (const toml::table* t = table.as_table())
      for (const auto& [key, value] : *t)
        if (value.is_number() || value.is_array())
          keys.emplace_back(std::string(section.str()) + "." + std::string(key.str()),
                            value.is_array());
  REQUIRE(keys.size() > 25);
  const std::vector<std::string> extremes = {"0",
                                             "-1",
                                             "5e-324",
                                             "1e-300",
                                             "1e300",
                                             "inf",
                                             "-inf",
                                             "nan",
                                             "9223372036854775807",
                                             "-9223372036854775808",
                                             "2147483648"};
  std::size_t refused = 0, accepted = 0;
  for (const auto& [key, is_array] : keys)
    for (const std::string& x : extremes) {
      const std::string value = is_array ? "[" + x + ", 0.0, " + x + "]" : x;
      INFO(key << " = " << value);
      try {
        const cohpack::Scene scene = cohpack::load_scene(file, {key + "=" + value});
        const cohpack::InitialBed bed = cohpack::make_initial_bed(scene);
        cohpack::check_scene(scene, bed.box.lz, bed.radii.mean, bed.radii.min, bed.radii.max,
                             bed.state.size());
        cohpack::time_step_check(scene, bed.radii.min);
        ++accepted;
      } catch (const cohpack::SceneError&) {
        ++refused;
      } catch (const cohpack::InputError&) {
        ++refused;
      }
    }
  INFO(keys.size() << " keys: " << refused << " values refused, " << accepted << " accepted");
  CHECK(refused > accepted);
  CHECK(accepted > 0);
}
