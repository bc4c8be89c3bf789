// The cohpack command line end to end: exit codes, messages, and that bad input writes nothing.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <toml++/toml.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code;
  std::string output;  // stdout + stderr
};

Result cohpack(const std::string& args) {
  const std::string cmd = std::string(COHPACK_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string out;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), int(buf.size()), pipe)) out += buf.data();
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

// cohpack with every file it writes limited to `bytes` (RLIMIT_FSIZE) and SIGXFSZ ignored, so
// that a write past the limit fails with EFBIG as one on a full disk fails with ENOSPC. (Tests
// run as root in CI, where mode bits do not stop writes; a tiny tmpfs needs mount privileges.)
Result cohpack_file_limit(rlim_t bytes, const std::string& args) {
  const std::string cmd = std::string(COHPACK_BINARY) + " " + args;
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    rlimit lim;
    getrlimit(RLIMIT_FSIZE, &lim);
    lim.rlim_cur = bytes;
    if (setrlimit(RLIMIT_FSIZE, &lim) != 0) _exit(126);
    std::signal(SIGXFSZ, SIG_IGN);  // an ignored signal stays ignored across exec
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  std::string out;
  std::array<char, 4096> buf;
  for (ssize_t n; (n = read(fds[0], buf.data(), buf.size())) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) break;
    out.append(buf.data(), std::size_t(n));
  }
  close(fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

fs::path temp_dir(const std::string& name) {
  // One folder per process, so concurrent test runs (ctest -j, a sanitizer build) never share it.
  const fs::path d =
      fs::temp_directory_path() / ("cohpack_cli_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string shell_quote_for_test(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A tiny, fast scene: 30 soft spheres falling a short way.
std::string tiny_scene(const std::string& extra_run = "") {
  return R"([run]
name = "tiny"
dt = 2e-7
t_end = 2e-3
seed = 3
)" + extra_run +
         R"(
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
)";
}

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Every regular file under `dir` (path relative to it) with its content.
std::map<std::string, std::string> files_under(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return files;
}

}  // namespace

TEST_CASE("cli: run writes the final state and summary", "[cli]") {
  const fs::path d = temp_dir("run");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  const fs::path out = d / "out";
  const Result r = cohpack("run " + scene.string() + " --out " + out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("stopped: t_end") != std::string::npos);
  CHECK(r.output.find("radius mean") != std::string::npos);
  REQUIRE(fs::exists(out / "final_state.csv"));
  REQUIRE(fs::exists(out / "scene.toml"));
  const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
  CHECK(summary["run"]["stop_reason"] == "t_end");
  CHECK(summary["run"]["steps"] == 10000);
  CHECK(summary["inputs"]["run"]["name"] == "tiny");
  CHECK(summary["bed"]["particles"] == 30);
  std::ifstream csv(out / "final_state.csv");
  std::string header;
  std::getline(csv, header);
  CHECK(header == "id,x,y,z,radius,vx,vy,vz,wx,wy,wz,fx,fy,fz");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  CHECK(rows == 30);
}

TEST_CASE("cli: same seed gives a byte-identical final state", "[cli]") {
  const fs::path d = temp_dir("determinism");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  REQUIRE(cohpack("run " + scene.string() + " --out " + (d / "a").string()).code == 0);
  REQUIRE(cohpack("run " + scene.string() + " --out " + (d / "b").string()).code == 0);
  CHECK(slurp(d / "a" / "final_state.csv") == slurp(d / "b" / "final_state.csv"));
  REQUIRE(cohpack("run " + scene.string() + " --set run.seed=4 --out " + (d / "c").string()).code ==
          0);
  CHECK(slurp(d / "a" / "final_state.csv") != slurp(d / "c" / "final_state.csv"));
}

TEST_CASE("cli: a run restarts from its own final state", "[cli]") {
  const fs::path d = temp_dir("restart");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  REQUIRE(cohpack("run " + scene.string() + " --out " + (d / "a").string()).code == 0);
  const Result r =
      cohpack("run " + scene.string() + " --set particles.initial_state='\"" +
              (d / "a" / "final_state.csv").string() + "\"' --out " + (d / "b").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto a = nlohmann::json::parse(slurp(d / "a" / "summary.json"));
  const auto b = nlohmann::json::parse(slurp(d / "b" / "summary.json"));
  CHECK(b["bed"]["inserted"] == false);
  CHECK(b["bed"]["particles"] == 30);
  // Same radii, same porosity: the same box.
  CHECK(b["bed"]["box"][2].get<double>() == a["bed"]["box"][2].get<double>());
  CHECK(b["bed"]["radius_mean"].get<double>() == a["bed"]["radius_mean"].get<double>());
}

TEST_CASE("cli: settle_speed stops a run and says so", "[cli]") {
  const fs::path d = temp_dir("settle");
  const fs::path scene =
      write(d, "tiny.toml", tiny_scene("settle_speed = 10.0\nsettle_check_every = 100\n"));
  // Mean speed never exceeds 10 m/s: the test is never armed and the run reaches t_end.
  Result r = cohpack("run " + scene.string() + " --out " + (d / "a").string());
  REQUIRE(r.code == 0);
  CHECK(r.output.find("stopped: t_end") != std::string::npos);
  // 1e-3 m/s is exceeded in free fall and undercut once the bed rests on the floor.
  r = cohpack("run " + scene.string() + " --set run.settle_speed=1e-3 --set run.t_end=0.2 --out " +
              (d / "b").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("stopped: settled") != std::string::npos);
  const auto summary = nlohmann::json::parse(slurp(d / "b" / "summary.json"));
  CHECK(summary["run"]["stop_reason"] == "settled");
  CHECK(summary["run"]["time"].get<double>() < 0.2);
}

TEST_CASE("cli: a run that stops on a frame step writes that frame once, at its nominal time",
          "[cli]") {
  const fs::path d = temp_dir("frame_stop");
  // Every settle test (5000 steps of 2e-7 s) falls on a frame step (every 1e-3 s).
  const fs::path scene = write(d, "tiny.toml",
                               tiny_scene("settle_speed = 1e-3\nsettle_check_every = 5000\n") +
                                   "\n[output]\nevery = 1e-3\nsnapshots = false\nplots = false\n");
  const Result r =
      cohpack("run " + scene.string() + " --set run.t_end=0.2 --out " + (d / "o").string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  REQUIRE(r.output.find("stopped: settled") != std::string::npos);
  const auto summary = nlohmann::json::parse(slurp(d / "o" / "summary.json"));
  const std::int64_t steps = summary["run"]["steps"];
  REQUIRE(steps % 5000 == 0);
  for (const char* series : {"particles.pvd", "contacts.pvd"}) {
    INFO(series);
    const std::string pvd = slurp(d / "o" / series);
    std::vector<std::string> times, files;
    for (std::size_t at = 0; (at = pvd.find("timestep=\"", at)) != std::string::npos;) {
      at += 10;
      times.push_back(pvd.substr(at, pvd.find('"', at) - at));
      const std::size_t f = pvd.find("file=\"", at) + 6;
      files.push_back(pvd.substr(f, pvd.find('"', f) - f));
    }
    // Frames 0, 1e-3, ..., the last one at the settled step: each time once, as k x 1e-3.
    REQUIRE(times.size() == std::size_t(steps / 5000) + 1);
    for (std::size_t k = 0; k < times.size(); ++k) {
      INFO(k);
      char want[32];
      const auto e = std::to_chars(want, want + sizeof want, double(k) / 1000);
      CHECK(times[k] == std::string(want, e.ptr));
      CHECK(fs::exists(d / "o" / files[k]));
    }
    std::size_t on_disk = 0;
    for (const auto& e : fs::directory_iterator(d / "o" / "frames"))
      if (e.path().filename().string().rfind(std::string(series).substr(0, 8), 0) == 0) ++on_disk;
    CHECK(on_disk == times.size());
  }
}

TEST_CASE("cli: check prints the derived table", "[cli]") {
  const Result r = cohpack(std::string("check ") + COHPACK_SOURCE_DIR +
                           "/scenes/paper/hertz-coh-mono-R075.toml");
  INFO(r.output);
  REQUIRE(r.code == 0);
  for (const char* row : {"Rayleigh time", "dt / t_R", "k_n", "g_n", "contact time",
                          "SJKR / weight", "vdW at h_min / weight", "box lz", "cost"})
    CHECK(r.output.find(row) != std::string::npos);
  // The dt / t_R row's value, against the Rayleigh time by hand for the scene's iron:
  // t_R = pi R sqrt(rho / G) / (0.1631 nu + 0.8766), G = Y / (2 (1 + nu)).
  const toml::table sc =
      toml::parse_file(std::string(COHPACK_SOURCE_DIR) + "/scenes/paper/hertz-coh-mono-R075.toml");
  const auto num = [&](const char* section, const char* key) {
    return sc[section][key].value<double>().value_or(std::nan(""));
  };
  const double nu = num("material", "poisson_ratio");
  const double G = num("material", "youngs_modulus") / (2 * (1 + nu));
  const double t_R = 3.141592653589793 * num("particles", "radius") *
                     std::sqrt(num("material", "density") / G) / (0.1631 * nu + 0.8766);
  const std::size_t at = r.output.find("dt / t_R");
  REQUIRE(at != std::string::npos);
  const double shown = std::stod(r.output.substr(at + std::string("dt / t_R").size()));
  CHECK(shown == Approx(num("run", "dt") / t_R).epsilon(1e-5));  // printed to 6 digits
}

TEST_CASE("cli: bad input gives a clear message, exit 2 and writes nothing", "[cli]") {
  const fs::path d = temp_dir("bad");
  struct Case {
    std::string what, scene_text, args, message;
  };
  const std::string good = tiny_scene();
  const auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    REQUIRE(at != std::string::npos);
    return s.replace(at, from.size(), to);
  };
  const std::vector<Case> cases = {
      {"unknown key", replace("seed = 3", "seed = 3\nsede = 4"), "", "run.sede"},
      {"wrong type", replace("count = 30", "count = \"thirty\""), "", "particles.count"},
      {"missing key", replace("dt = 2e-7\n", ""), "", "run.dt: missing required key"},
      {"negative radius", replace("radius = 75e-6", "radius = -75e-6"), "", "particles.radius"},
      {"restitution", replace("restitution = 0.75", "restitution = 1.5"), "",
       "material.restitution = 1.5"},
      {"poisson", replace("poisson_ratio = 0.29", "poisson_ratio = 0.5"), "",
       "material.poisson_ratio = 0.5"},
      {"dt", replace("dt = 2e-7", "dt = 0"), "", "run.dt = 0"},
      {"bad --set", good, "--set contact.model='\"hokey\"'", "--set: contact.model"},
      {"malformed --set", good, "--set contact.model", "--set"},
      {"porosity too low", replace("initial_porosity = 0.8", "initial_porosity = 0.3"), "",
       "box.initial_porosity = 0.3"},
      {"missing initial state",
       replace("distribution", "initial_state = \"nope.csv\"\ndistribution"), "",
       "particles.initial_state"},
  };
  for (const Case& c : cases) {
    SECTION(c.what) {
      const fs::path scene = write(d, "bad.toml", c.scene_text);
      std::string tag = c.what;
      std::replace(tag.begin(), tag.end(), ' ', '_');
      const fs::path out = d / ("out_" + tag);
      const Result r = cohpack("run " + scene.string() + " " + c.args + " --out " + out.string());
      INFO(r.output);
      CHECK(r.code == 2);
      CHECK(r.output.find(c.message) != std::string::npos);
      CHECK(r.output.find("error: ") != std::string::npos);
      CHECK_FALSE(fs::exists(out));
    }
  }
  SECTION("missing scene file") {
    const Result r = cohpack("run " + (d / "absent.toml").string());
    CHECK(r.code == 2);
    CHECK(r.output.find("absent.toml") != std::string::npos);
  }
  SECTION("bad CLI argument") {
    CHECK(cohpack("run").code == 2);
    CHECK(cohpack("fly scene.toml").code == 2);
    const fs::path scene = write(d, "ok.toml", good);
    CHECK(cohpack("run " + scene.string() + " --threads 0").code == 2);
  }
  SECTION("malformed initial state file") {
    write(d, "state.csv", "id,x,y,z,radius\n0,1e-4,1e-4,abc,5e-5\n");
    const fs::path scene =
        write(d, "s.toml", replace("distribution", "initial_state = \"state.csv\"\ndistribution"));
    const Result r =
        cohpack("run " + scene.string() + " --set box.lz=1e-3 --out " + (d / "o_state").string());
    INFO(r.output);
    CHECK(r.code == 2);
  }
}

TEST_CASE("cli: an output path that cannot be created exits 4", "[cli]") {
  const fs::path d = temp_dir("unwritable");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  write(d, "a_file", "not a folder");
  const Result r = cohpack("run " + scene.string() + " --out " + (d / "a_file" / "out").string());
  INFO(r.output);
  CHECK(r.code == 4);
  CHECK(r.output.find("a_file") != std::string::npos);
}

TEST_CASE("cli: a full disk exits 4, names the file and leaves the earlier results intact",
          "[cli]") {
  const fs::path d = temp_dir("full_disk");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  const fs::path out = d / "out";
  // Two runs into the same folder: a successful one, then one with another seed (so that every
  // file it manages to write differs) whose writes fail past a file size limit.
  std::string opts = " --set run.t_end=4e-4 --out " + out.string();
  std::string failing;                 // the file whose write fails (relative to out)
  std::vector<std::string> before_it;  // the files written before it, all smaller
  std::vector<std::string> after_it;   // earlier results the failing run never reaches
  SECTION("at the final state, after the whole run") {
    opts +=
        " --set output.frames=false --set output.contacts=false"
        " --set output.snapshots=false --set output.plots=false";
    failing = "final_state.csv";
    before_it = {"scene.toml", "timeseries.csv", "log.txt"};
    after_it = {"summary.json", "analysis/rdf.csv", "analysis/coordination.csv"};
  }
  SECTION("at the first particle frame (a VTK file)") {
    // 150 particles: a first frame well above open_in_paraview.py, written just before it.
    opts += " --set particles.count=150";
    failing = "frames/particles_000000.vtp";
    before_it = {"scene.toml", "box.vtp", "open_in_paraview.py"};
    // The re-run failed before it had started: the earlier log and series stay whole.
    after_it = {"summary.json",
                "timeseries.csv",
                "log.txt",
                "final_state.csv",
                "frames/particles_000001.vtp",
                "frames/contacts_000000.vtp",
                "renders/final.png",
                "plots/rdf.png",
                "analysis/rdf.csv"};
  }
  const Result first = cohpack("run " + scene.string() + opts);
  INFO(first.output);
  REQUIRE(first.code == 0);
  const auto before = files_under(out);
  // The limit: halfway between the largest file written before the failing one and that one.
  std::size_t largest_before = 0;
  for (const std::string& f : before_it) {
    REQUIRE(before.count(f));
    largest_before = std::max(largest_before, before.at(f).size());
  }
  REQUIRE(before.count(failing));
  const std::size_t target = before.at(failing).size();
  REQUIRE(largest_before * 5 < target * 4);
  const rlim_t limit = (largest_before + target) / 2;

  const Result r = cohpack_file_limit(limit, "run " + scene.string() + " --set run.seed=4" + opts);
  INFO("limit " << limit << " bytes; output:\n" << r.output);
  CHECK(r.code == 4);
  CHECK(r.output.find("error: cannot write " + (out / failing).string() + ": " +
                      std::strerror(EFBIG)) != std::string::npos);
  const auto after = files_under(out);
  // No earlier file is lost, the failed one keeps its earlier content, no temporary is left.
  for (const auto& entry : before) {
    const std::string& name = entry.first;
    INFO(name);
    CHECK(after.count(name) == 1);
  }
  CHECK(after.at(failing) == before.at(failing));
  for (const std::string& f : after_it) {
    INFO(f);
    REQUIRE(before.count(f));
    CHECK(after.at(f) == before.at(f));
  }
  CHECK(after.at("scene.toml") != before.at("scene.toml"));  // the new run did start
  for (const auto& [name, content] : after) {
    INFO(name);
    CHECK(fs::path(name).filename().string().front() != '.');
  }
  CHECK(after.size() == before.size());
}

// `script` in a shell of its own mount namespace (root: unshare --mount; otherwise a user
// namespace mapping us to root), so it can mount a small tmpfs that vanishes with it.
int in_mount_namespace(const std::string& script, std::string& output) {
  const fs::path f = fs::temp_directory_path() / ("cohpack_ns_" + std::to_string(getpid()) + ".sh");
  std::ofstream(f) << script;
  const std::string unshare =
      getuid() == 0 ? "unshare --mount" : "unshare --user --map-root-user --mount";
  FILE* pipe = popen((unshare + " sh " + f.string() + " 2>&1").c_str(), "r");
  REQUIRE(pipe);
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), int(buf.size()), pipe)) output += buf.data();
  const int status = pclose(pipe);
  fs::remove(f);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_CASE("cli: a run on a really full disk (a small tmpfs) exits 4 and leaves every file whole",
          "[cli]") {
  const fs::path d = temp_dir("tmpfs");
  const fs::path scene =
      write(d, "tiny.toml",
            tiny_scene() + "\n[output]\nevery = 2e-4\nsnapshots = false\ncheckpoint_every = 0\n");
  // How many bytes are left free when the second run starts: with today's files it fails at
  // scene.toml, box.vtp, the 9th particle frame and the plots' CSVs (files are replaced one at a
  // time, so ~48 KB free let the whole run through).
  const long free_bytes = GENERATE(0L, 4096L, 16384L, 32768L);
  CAPTURE(free_bytes);
  const fs::path disk = d / "disk";
  fs::create_directories(disk);
  std::string output;
  const std::string q = shell_quote_for_test(COHPACK_BINARY);
  const std::string script =
      "set -e\n"
      "mount -t tmpfs -o size=4m tmpfs " +
      disk.string() + "\n" + q + " run " + scene.string() + " --out " + (disk / "out").string() +
      " > /dev/null\n" + "cp -a " + (disk / "out").string() + " " + (d / "before").string() + "\n" +
      "avail=$(df --output=avail -B1 " + disk.string() + " | tail -1)\n" + "fill=$((avail - " +
      std::to_string(free_bytes) + "))\n" + "if [ $fill -gt 0 ]; then head -c $fill /dev/zero > " +
      (disk / "filler").string() +
      " 2>/dev/null || true; fi\n"
      "set +e\n" +
      q + " run " + scene.string() + " --set run.seed=4 --out " + (disk / "out").string() +
      "\necho \"exit=$?\"\n"
      "cp -a " +
      (disk / "out").string() + " " + (d / "after").string() + "\n";
  const int rc = in_mount_namespace(script, output);
  INFO(output);
  REQUIRE(rc == 0);
  CHECK(output.find("exit=4") != std::string::npos);
  CHECK(output.find("error: cannot write " + (disk / "out").string()) != std::string::npos);
  CHECK(output.find("No space left on device") != std::string::npos);
  const auto before = files_under(d / "before");
  const auto after = files_under(d / "after");
  REQUIRE(before.count("summary.json"));
  for (const auto& [name, content] : before) {
    INFO(name);
    REQUIRE(after.count(name) == 1);  // nothing lost
    CHECK(after.at(name).size() > 0);
  }
  for (const auto& [name, content] : after) {
    INFO(name);
    CHECK(fs::path(name).filename().string().front() != '.');  // no temporary left
    const std::string ext = fs::path(name).extension().string();
    // Each file is its earlier content or a whole new one: .pvd series end their XML and list
    // only frames that exist; the final state has a row per particle.
    if (ext == ".pvd") {
      CHECK(content.find("</VTKFile>") != std::string::npos);
      for (std::size_t at = 0; (at = content.find("file=\"", at)) != std::string::npos;) {
        at += 6;
        const std::string f = content.substr(at, content.find('"', at) - at);
        CHECK(after.count(f) == 1);
      }
    }
    if (ext == ".vtp") CHECK(content.find("</VTKFile>") != std::string::npos);
    if (name == "final_state.csv") CHECK(std::count(content.begin(), content.end(), '\n') == 31);
    if (name == "summary.json") CHECK(content == before.at(name));
  }
}

TEST_CASE("cli: analyze recomputes a run's analysis from its final state", "[cli]") {
  const fs::path d = temp_dir("analyze");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  REQUIRE(
      cohpack("run " + scene.string() + " --set run.t_end=0.02 --out " + (d / "a").string()).code ==
      0);
  const auto summary = nlohmann::json::parse(slurp(d / "a" / "summary.json"));
  const Result r = cohpack("analyze " + (d / "a" / "final_state.csv").string() + " --json");
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.output);
  const auto& live = summary["analysis"];
  CHECK(j["porosity"]["bulk"].get<double>() == live["porosity"]["bulk"].get<double>());
  CHECK(j["coordination"]["mean"].get<double>() == live["coordination"]["mean"].get<double>());
  CHECK(j["porosity"]["bulk"].get<double>() > 0.3);
  CHECK(j["porosity"]["bulk"].get<double>() < 0.9);
  // The CSV keeps 17 digits, so the net contact force survives the round trip.
  CHECK(j["net_contact_force"]["mean_magnitude"].get<double>() ==
        Approx(live["net_contact_force"]["mean_magnitude"].get<double>()).epsilon(1e-12));
  // The radical Voronoi cells: one per particle, the same from the CSV as in the run.
  const auto& cells = live["voronoi"];
  REQUIRE(cells["mean"].is_number());
  CHECK(cells["cells"] == live["particles"]);
  CHECK(cells["mean"].get<double>() > 0);
  CHECK(cells["mean"].get<double>() < 1);  // each sphere (overlaps aside) inside its cell
  CHECK(j["voronoi"]["mean"].get<double>() == cells["mean"].get<double>());
  CHECK(j["voronoi"]["mean_core"] == cells["mean_core"]);
  const std::string csv = slurp(d / "a" / "analysis" / "voronoi.csv");
  CHECK(csv.rfind("id,x_m,y_m,z_m,radius_m,cell_volume_m3,local_solid_fraction,core\n", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + live["particles"].get<long>());
  const Result text = cohpack("analyze " + (d / "a" / "final_state.csv").string());
  CHECK(text.output.find("local solid fraction (radical Voronoi) mean ") != std::string::npos);
  // A state CSV has no contacts: no rattlers or wall loads, the fabric from geometry, the force
  // balance from the net forces (gravity from summary.json).
  CHECK(j["coordination"]["rattler_fraction"].is_null());
  CHECK(j["walls"].is_null());
  CHECK(j["fabric"]["source"] == "geometry");
  CHECK(j["force_balance"]["residual"].get<double>() ==
        Approx(live["force_balance"]["residual"].get<double>()).epsilon(1e-12));
  // Without the run folder the box must be given.
  fs::copy_file(d / "a" / "final_state.csv", d / "lone.csv");
  const Result lone = cohpack("analyze " + (d / "lone.csv").string());
  CHECK(lone.code == 2);
  CHECK(lone.output.find("--box") != std::string::npos);
  CHECK(
      cohpack("analyze " + (d / "lone.csv").string() + " --box 1e-3,1e-3,x --density 7870").code ==
      2);
  CHECK(cohpack("analyze " + (d / "missing.csv").string()).code == 2);
  // Without summary.json, the box given and no density: the geometry is the run's, the
  // mass-based results are unknown (null) and say why.
  const nlohmann::json& b = summary["bed"]["box"];
  std::ostringstream box_text;
  box_text.precision(17);
  box_text << b[0].get<double>() << "," << b[1].get<double>() << "," << b[2].get<double>();
  const std::string box = box_text.str();
  const Result bare = cohpack("analyze " + (d / "lone.csv").string() + " --box " + box + " --json");
  REQUIRE(bare.code == 0);
  const nlohmann::json jb = nlohmann::json::parse(bare.output);
  CHECK(jb["porosity"]["bulk"] == j["porosity"]["bulk"]);
  CHECK(jb["coordination"]["mean"] == j["coordination"]["mean"]);
  CHECK(jb["voronoi"]["mean"] == j["voronoi"]["mean"]);
  CHECK(jb["density"].is_null());
  CHECK(jb["force_balance"].is_null());
  CHECK(jb["mass_based"].get<std::string>().find("--density") != std::string::npos);
  CHECK(j["density"].get<double>() == 7870);
  CHECK_FALSE(j.contains("mass_based"));
  const Result bare_text = cohpack("analyze " + (d / "lone.csv").string() + " --box " + box);
  CHECK(bare_text.code == 0);
  CHECK(bare_text.output.find("mass-based results unknown: no particle density") !=
        std::string::npos);
  // A density that is not a finite positive number is refused by name.
  for (const std::string v : {"nan", "-1", "0", "inf", "1e400", "7870x"}) {
    const Result r =
        cohpack("analyze " + (d / "lone.csv").string() + " --box " + box + " --density " + v);
    CHECK(r.code == 2);
    CHECK(r.output.find("'" + v + "': expected a particle density > 0 in kg/m^3") !=
          std::string::npos);
  }
}

namespace {
// Two soft spheres (from a state file) flying at each other, in a 1 mm box without gravity.
std::string pair_scene(const fs::path& dir, double speed, const std::string& extra = "") {
  std::ofstream(dir / "pair.csv") << "id,x,y,z,radius,vx,vy,vz\n"
                                  << "7,3e-4,5e-4,5e-4,75e-6," << speed << ",0,0\n"
                                  << "9,7e-4,5e-4,5e-4,75e-6," << -speed << ",0,0\n";
  return R"([run]
name = "pair"
dt = 1e-7
t_end = 2e-4
)" + extra +
         R"(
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
)";
}
}  // namespace

TEST_CASE("cli: the blow-up guard stops a run that goes wrong, with exit 3", "[cli]") {
  const fs::path d = temp_dir("blowup");
  SECTION("an overlap above max_overlap names the pair") {
    // 20 m/s into each other: the Hooke spring (v_ch = 1 m/s) lets them overlap by > 5% of R.
    const fs::path scene = write(d, "pair.toml", pair_scene(d, 20.0));
    const Result r = cohpack("run " + scene.string() + " --out " + (d / "o1").string());
    INFO(r.output);
    CHECK(r.code == 3);
    CHECK(r.output.find("particle id 7 and particle id 9 overlap by") != std::string::npos);
    CHECK(r.output.find("run.max_overlap = 0.05") != std::string::npos);
    CHECK(fs::exists(d / "o1" / "final_state.csv"));
    CHECK(fs::exists(d / "o1" / "particles.pvd"));
    const auto summary = nlohmann::json::parse(slurp(d / "o1" / "summary.json"));
    CHECK(summary["run"]["stop_reason"] == "failed");
    // A checkpoint of the failed state is kept for inspection, and is not resumable.
    CHECK(r.output.find("checkpoint (failed) written") != std::string::npos);
    REQUIRE(fs::exists(d / "o1" / "checkpoint.bin"));
    const Result resume = cohpack("run --resume " + (d / "o1").string());
    CHECK(resume.code == 2);
    CHECK(resume.output.find("for inspection, not for resuming") != std::string::npos);
    // The same collision with the guard raised runs to the end.
    const Result ok = cohpack("run " + scene.string() + " --set run.max_overlap=0.9 --out " +
                              (d / "o2").string());
    CHECK(ok.code == 0);
  }
  SECTION("a particle leaving the box names it") {
    // 2000 m/s: 0.2 mm per step, through the wall in one step.
    const fs::path scene = write(d, "pair.toml", pair_scene(d, -2000.0, "max_overlap = 1.0\n"));
    const Result r =
        cohpack("run " + scene.string() + " --allow-large-dt --out " + (d / "o3").string());
    INFO(r.output);
    CHECK(r.code == 3);
    CHECK(r.output.find("left the box") != std::string::npos);
  }
}

TEST_CASE("cli: dt above half the Rayleigh time is refused with exit 3", "[cli]") {
  const fs::path d = temp_dir("dt");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  // t_R of a 65 um soft iron sphere is ~6.7e-7 s.
  Result r = cohpack("run " + scene.string() + " --set run.dt=5e-7 --out " + (d / "o").string());
  INFO(r.output);
  CHECK(r.code == 3);
  CHECK(r.output.find("Rayleigh time") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "o"));
  CHECK(cohpack("check " + scene.string() + " --set run.dt=5e-7").code == 3);
  r = cohpack("run " + scene.string() + " --set run.dt=2.5e-7 --set run.t_end=2e-5 --out " +
              (d / "w").string());
  CHECK(r.code == 0);
  CHECK(r.output.find("warning: run.dt") != std::string::npos);  // 37%: a warning only
  CHECK(cohpack("run " + scene.string() +
                " --set run.dt=5e-7 --set run.t_end=1e-5 --allow-large-dt --out " +
                (d / "a").string())
            .code == 0);
}

TEST_CASE("cli: another run's output folder is refused unless --force", "[cli]") {
  const fs::path d = temp_dir("foreign");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  const fs::path out = d / "o";
  REQUIRE(cohpack("run " + scene.string() + " --set run.t_end=1e-4 --out " + out.string()).code ==
          0);
  // The same run again: allowed (re-runnable).
  REQUIRE(cohpack("run " + scene.string() + " --set run.t_end=1e-4 --out " + out.string()).code ==
          0);
  const std::string before = slurp(out / "final_state.csv");
  const Result r =
      cohpack("run " + scene.string() + " --set run.name='\"other\"' --out " + out.string());
  CHECK(r.code == 4);
  CHECK(r.output.find("holds the results of run 'tiny'") != std::string::npos);
  CHECK(slurp(out / "final_state.csv") == before);
  CHECK(cohpack("run " + scene.string() + " --set run.name='\"other\"' --set run.t_end=1e-4 " +
                "--force --out " + out.string())
            .code == 0);
}

TEST_CASE("cli: analyze a saved .vtp frame gives the run's own numbers, pair forces included",
          "[cli]") {
  const fs::path d = temp_dir("analyze_vtp");
  const fs::path scene = write(d, "tiny.toml", tiny_scene());
  REQUIRE(
      cohpack("run " + scene.string() + " --set run.t_end=0.02 --out " + (d / "a").string()).code ==
      0);
  const auto live = nlohmann::json::parse(slurp(d / "a" / "summary.json"))["analysis"];
  fs::path last;
  for (const auto& e : fs::directory_iterator(d / "a" / "frames"))
    if (e.path().filename().string().rfind("particles_", 0) == 0 &&
        (last.empty() || e.path().filename() > last.filename()))
      last = e.path();
  REQUIRE_FALSE(last.empty());
  const Result r = cohpack("analyze " + last.string() + " --json");
  INFO(r.output);
  REQUIRE(r.code == 0);
  const auto j = nlohmann::json::parse(r.output);
  CHECK(j["porosity"]["bulk"].get<double>() == live["porosity"]["bulk"].get<double>());
  CHECK(j["coordination"]["mean"].get<double>() == live["coordination"]["mean"].get<double>());
  CHECK(j["contact_force"]["count"] == live["contact_force"]["count"]);
  CHECK(j["voronoi"]["mean"].get<double>() == live["voronoi"]["mean"].get<double>());
  REQUIRE(live["contact_force"]["mean_normal"].is_number());
  CHECK(j["contact_force"]["mean_normal"].get<double>() ==
        Approx(live["contact_force"]["mean_normal"].get<double>()).epsilon(1e-12));
  // Rattlers, fabric, wall loads and the force balance from the frame, as the run had them
  // (gravity and density from the run's summary.json).
  CHECK(j["coordination"]["rattler_fraction"] == live["coordination"]["rattler_fraction"]);
  CHECK(j["fabric"]["contacts"] == live["fabric"]["contacts"]);
  CHECK(j["fabric"]["anisotropy"].get<double>() ==
        Approx(live["fabric"]["anisotropy"].get<double>()).epsilon(1e-9));
  REQUIRE(live["walls"]["floor_load_over_weight"].is_number());
  CHECK(j["walls"]["force"]["z0"][2].get<double>() ==
        Approx(live["walls"]["force"]["z0"][2].get<double>()).epsilon(1e-9));
  CHECK(j["force_balance"]["residual"].get<double>() ==
        Approx(live["force_balance"]["residual"].get<double>()).epsilon(1e-9));
  CHECK(live["stress"]["profile"]["slices"].get<int>() > 0);
  // The recursive rattler rule is the CLI's opt-in.
  const Result rec =
      cohpack("analyze " + last.string() + " --json --rattler-contacts 4 --rattlers-recursive");
  REQUIRE(rec.code == 0);
  const auto jr = nlohmann::json::parse(rec.output);
  CHECK(jr["coordination"]["rattler_rule"]["min_contacts"] == 4);
  CHECK(jr["coordination"]["rattler_rule"]["recursive"] == true);
  CHECK(jr["coordination"]["rattler_fraction"].get<double>() >=
        j["coordination"]["rattler_fraction_below"]["4"].get<double>());
  const Result text = cohpack("analyze " + last.string());
  CHECK(text.output.find("rattler fraction ") != std::string::npos);
  CHECK(text.output.find("floor load / weight ") != std::string::npos);
  CHECK(cohpack("analyze " + last.string() + " --rattler-contacts 0").code == 2);
  // A damaged frame is an input error.
  write(d, "broken.vtp", "<VTKFile type=\"PolyData\"><truncated");
  CHECK(cohpack("analyze " + (d / "broken.vtp").string() + " --box 1e-3,1e-3,1e-3").code == 2);
}
