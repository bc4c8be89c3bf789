// Scene loading: typed values, defaults, the exact error messages and lines, --set overrides,
// the resolved scene, and the 60 paper scenes.
#include <unistd.h>
#include <atomic>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "sim/frame_arrays.hpp"
#include "sim/scene.hpp"

#ifndef COHPACK_SOURCE_DIR
#error "COHPACK_SOURCE_DIR (the repository root, a string literal) must be defined for test_scene"
#endif

namespace fs = std::filesystem;
using cohpack::parse_scene;
using cohpack::SceneError;

namespace {

// A minimal valid scene; the line numbers are used by the error tests below.
const std::string kMinimal =
    "[run]\n"                    // 1
    "name = \"t\"\n"             // 2
    "dt = 1e-8\n"                // 3
    "t_end = 0.01\n"             // 4
    "\n"                         // 5
    "[box]\n"                    // 6
    "lx = 0.006\n"               // 7
    "ly = 0.006\n"               // 8
    "initial_porosity = 0.75\n"  // 9
    "\n"                         // 10
    "[particles]\n"              // 11
    "count = 100\n"              // 12
    "radius = 75e-6\n"           // 13
    "\n"                         // 14
    "[material]\n"               // 15
    "density = 7870\n"           // 16
    "youngs_modulus = 2e11\n"    // 17
    "poisson_ratio = 0.29\n"     // 18
    "restitution = 0.75\n"       // 19
    "friction = 0.42\n"          // 20
    "\n"                         // 21
    "[contact]\n"                // 22
    "model = \"hertz\"\n";       // 23

// kMinimal with the first occurrence of `from` replaced by `to` (which must exist).
std::string with(const std::string& from, const std::string& to, std::string text = kMinimal) {
  const auto pos = text.find(from);
  REQUIRE(pos != std::string::npos);
  return text.replace(pos, from.size(), to);
}

cohpack::Scene parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return parse_scene(text, "s.toml", overrides);
}

// The SceneError thrown by parsing `text` (fails the test if none is thrown).
SceneError error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse(text, overrides);
  } catch (const SceneError& e) {
    return e;
  }
  FAIL("no SceneError thrown");
  throw;  // unreachable
}

// A fresh temporary folder, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    static std::atomic<int> counter{0};
    path = fs::temp_directory_path() /
           ("cohpack_test_scene_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p;
  }
};

const std::string kRunKeys =
    "unknown key: expected one of name, dt, t_end, settle_speed, settle_check_every, seed, "
    "threads, skin, max_overlap";
const std::string kSections =
    "unknown key: expected one of run, box, particles, material, contact, walls, gravity, output";

}  // namespace

TEST_CASE("scene: a full scene parses into the right values", "[scene]") {
  const std::string text = R"(
[run]
name = "full-1.a_b"
dt = 2e-8
t_end = 1
settle_speed = 1e-8
settle_check_every = 500
seed = 42
threads = 4
skin = 3e-5

[box]
lx = 0.006
ly = 0.005
lz = 0.01

[particles]
count = 4500
distribution = "gaussian"
radius = 75e-6
sigma = 6.665e-6
truncate = 2.5

[material]
density = 7870
youngs_modulus = 2e11
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = "hooke"
characteristic_velocity = 2
cohesion = "sjkr"
cohesion_energy_density = 0.280
van_der_waals = true
hamaker = 21.1e-20
h_min = 2e-10
vdw_cutoff = 5e-7
rolling = "cdt"

[walls]
cohesion = false
van_der_waals = true

[gravity]
g = [1, 0.5, -9.81]

[output]
dir = "out/elsewhere"
every = 1e-3
frames = false
contacts = false
snapshots = false
plots = false
color_by = "speed"
render_every = 10
views = ["iso", "front", "top"]
image_width = 640
image_height = 480
)";
  const auto sc = parse(text);
  CHECK(sc.file == fs::path("s.toml"));
  CHECK(sc.run.name == "full-1.a_b");
  CHECK(sc.run.dt == 2e-8);
  CHECK(sc.run.t_end == 1.0);
  CHECK(sc.run.settle_speed == 1e-8);
  CHECK(sc.run.settle_check_every == 500);
  CHECK(sc.run.seed == 42);
  CHECK(sc.run.threads == 4);
  REQUIRE(sc.run.skin);
  CHECK(*sc.run.skin == 3e-5);

  CHECK(sc.box.lx == 0.006);
  CHECK(sc.box.ly == 0.005);
  REQUIRE(sc.box.lz);
  CHECK(*sc.box.lz == 0.01);
  CHECK_FALSE(sc.box.initial_porosity);

  CHECK(sc.particles.count == 4500);
  CHECK(sc.particles.distribution == cohpack::Distribution::Gaussian);
  CHECK(sc.particles.radius == 75e-6);
  CHECK(sc.particles.sigma == 6.665e-6);
  CHECK(sc.particles.truncate == 2.5);
  CHECK_FALSE(sc.particles.initial_state);

  CHECK(sc.material.density == 7870);
  CHECK(sc.material.youngs_modulus == 2e11);
  CHECK(sc.material.poisson_ratio == 0.29);
  CHECK(sc.material.restitution == 0.75);
  CHECK(sc.material.friction == 0.42);
  CHECK(sc.material.rolling_friction == 2e-4);

  CHECK(sc.contact.model == cohpack::NormalModel::Hooke);
  CHECK(sc.contact.characteristic_velocity == 2.0);
  CHECK(sc.contact.cohesion == cohpack::Cohesion::Sjkr);
  CHECK(sc.contact.cohesion_energy_density == 0.280);
  CHECK(sc.contact.van_der_waals);
  CHECK(sc.contact.hamaker == 21.1e-20);
  CHECK(sc.contact.h_min == 2e-10);
  CHECK(sc.contact.vdw_cutoff == 5e-7);
  CHECK(sc.contact.rolling == cohpack::Rolling::Cdt);

  CHECK_FALSE(sc.walls.cohesion);
  CHECK(sc.walls.van_der_waals);
  CHECK(sc.gravity == cohpack::Vec3(1, 0.5, -9.81));

  REQUIRE(sc.output.dir);
  CHECK(*sc.output.dir == "out/elsewhere");
  CHECK(sc.output.every == 1e-3);
  CHECK_FALSE(sc.output.frames);
  CHECK_FALSE(sc.output.contacts);
  CHECK_FALSE(sc.output.snapshots);
  CHECK_FALSE(sc.output.plots);
  CHECK(sc.output.color_by == "speed");
  CHECK(sc.output.render_every == 10);
  CHECK(sc.output.views ==
        std::vector<cohpack::View>{cohpack::View::Iso, cohpack::View::Front, cohpack::View::Top});
  CHECK(sc.output.image_width == 640);
  CHECK(sc.output.image_height == 480);

  SECTION("the resolved scene reads back into the same values") {
    const auto again = parse_scene(sc.resolved_toml, "resolved.toml");
    CHECK(again.resolved_toml.substr(again.resolved_toml.find("\n[run]")) ==
          sc.resolved_toml.substr(sc.resolved_toml.find("\n[run]")));
    CHECK(again.run.dt == sc.run.dt);
    CHECK(*again.run.skin == *sc.run.skin);
    CHECK(*again.box.lz == *sc.box.lz);
    CHECK(again.particles.sigma == sc.particles.sigma);
    CHECK(again.contact.hamaker == sc.contact.hamaker);
    CHECK(again.gravity == sc.gravity);
    CHECK(again.output.views == sc.output.views);
    CHECK(*again.output.dir == *sc.output.dir);
  }
}

TEST_CASE("scene: defaults are applied", "[scene]") {
  const auto sc = parse(kMinimal);
  CHECK(sc.run.settle_speed == 0);
  CHECK(sc.run.settle_check_every == 1000);
  CHECK(sc.run.seed == 1);
  CHECK(sc.run.threads == 1);
  CHECK_FALSE(sc.run.skin);
  CHECK_FALSE(sc.box.lz);
  REQUIRE(sc.box.initial_porosity);
  CHECK(*sc.box.initial_porosity == 0.75);
  CHECK(sc.particles.distribution == cohpack::Distribution::Mono);
  CHECK(sc.particles.truncate == 3);
  CHECK(sc.material.rolling_friction == 0);
  CHECK(sc.contact.characteristic_velocity == 1.0);
  CHECK(sc.contact.cohesion == cohpack::Cohesion::None);
  CHECK_FALSE(sc.contact.van_der_waals);
  CHECK(sc.contact.h_min == 1e-10);
  CHECK(sc.contact.vdw_cutoff == 1e-6);
  CHECK(sc.contact.rolling == cohpack::Rolling::None);
  CHECK(sc.walls.cohesion);
  CHECK_FALSE(sc.walls.van_der_waals);
  CHECK(sc.gravity == cohpack::Vec3(0, 0, -9.81));
  CHECK_FALSE(sc.output.dir);
  CHECK(sc.output.every == 0);
  CHECK(sc.output.frames);
  CHECK(sc.output.contacts);
  CHECK(sc.output.snapshots);
  CHECK(sc.output.plots);
  CHECK(sc.output.color_by == "pressure");
  CHECK(sc.output.render_every == 0);
  CHECK(sc.output.views == std::vector<cohpack::View>{cohpack::View::Iso});
  CHECK(sc.output.image_width == 1200);
  CHECK(sc.output.image_height == 900);

  SECTION("the resolved scene names every default, in schema order") {
    const std::string& r = sc.resolved_toml;
    for (const char* line :
         {"settle_speed = 0.0\n", "settle_check_every = 1000\n", "seed = 1\n", "threads = 1\n",
          "initial_porosity = 0.75\n", "distribution = \"mono\"\n", "rolling_friction = 0.0\n",
          "characteristic_velocity = 1.0\n", "cohesion = \"none\"\n", "h_min = 1e-10\n",
          "vdw_cutoff = 1e-06\n", "rolling = \"none\"\n", "cohesion = true\n",
          "g = [0.0, 0.0, -9.81]\n", "color_by = \"pressure\"\n", "views = [\"iso\"]\n",
          "image_width = 1200\n", "image_height = 900\n", "lx = 0.006\n"})
      CHECK_THAT(r, Catch::Matchers::Contains(line));
    CHECK_THAT(r, !Catch::Matchers::Contains("skin"));
    CHECK(r.find("[run]") < r.find("[box]"));
    CHECK(r.find("[box]") < r.find("[particles]"));
    CHECK(r.find("[gravity]") < r.find("[output]"));
    CHECK(r.find("name = ") < r.find("dt = "));
    const auto again = parse_scene(r, "resolved.toml");
    CHECK(again.resolved_toml.substr(again.resolved_toml.find("\n[run]")) ==
          r.substr(r.find("\n[run]")));
  }
}

TEST_CASE("scene: the message format of SceneError", "[scene]") {
  CHECK(std::string(SceneError("a.toml", 3, "run.dt", "-1.0", "a number > 0").what()) ==
        "a.toml:3: run.dt = -1.0: a number > 0");
  CHECK(std::string(SceneError("a.toml", 0, "run.dt", "-1.0", "a number > 0").what()) ==
        "a.toml: run.dt = -1.0: a number > 0");
  CHECK(std::string(SceneError("a.toml", 1, "run.dt", "", "missing required key").what()) ==
        "a.toml:1: run.dt: missing required key");
  const SceneError e("f", 7, "k.k", "v", "x");
  CHECK(e.file == "f");
  CHECK(e.line == 7);
  CHECK(e.key == "k.k");
  CHECK(e.value == "v");
  CHECK(e.expected == "x");
}

TEST_CASE("scene: unknown keys and sections", "[scene]") {
  CHECK_THROWS_WITH(parse(with("dt = 1e-8\n", "dt = 1e-8\nfoo = 1\n")),
                    "s.toml:4: run.foo = 1: " + kRunKeys);
  const auto e = error_of(kMinimal + "\n[extra]\nx = 1\n");
  CHECK(e.file == "s.toml");
  CHECK(e.line == 25);
  CHECK(e.key == "extra");
  CHECK(std::string(e.what()) == "s.toml:25: extra: " + kSections);
  CHECK_THROWS_WITH(parse("top = 3\n" + kMinimal), "s.toml:1: top = 3: " + kSections);
  CHECK_THROWS_WITH(parse(kMinimal + "[run.sub]\na = 1\n"), "s.toml:24: run.sub: " + kRunKeys);
  // The first unknown key in the file is named, not the first alphabetically.
  CHECK_THROWS_WITH(parse(with("[run]\n", "[run]\nzz = 1\naa = 2\n")),
                    "s.toml:2: run.zz = 1: " + kRunKeys);
}

TEST_CASE("scene: wrong types", "[scene]") {
  CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = \"fast\"")),
                    "s.toml:3: run.dt = \"fast\": a number > 0");
  CHECK_THROWS_WITH(parse(with("count = 100", "count = 100.0")),
                    "s.toml:12: particles.count = 100.0: an integer >= 1");
  CHECK_THROWS_WITH(parse(with("name = \"t\"", "name = 5")),
                    "s.toml:2: run.name = 5: a non-empty string of at most 200 letters, digits, "
                    "'.', '_', '-' (it names the output folder)");
  CHECK_THROWS_WITH(parse(kMinimal + "van_der_waals = 1\n"),
                    "s.toml:24: contact.van_der_waals = 1: true or false");
  CHECK_THROWS_WITH(parse(kMinimal + "[gravity]\ng = [0, 0]\n"),
                    "s.toml:25: gravity.g = [0, 0]: an array of 3 numbers [gx, gy, gz]");
  CHECK_THROWS_WITH(parse(kMinimal + "[gravity]\ng = [0, 0, \"down\"]\n"),
                    "s.toml:25: gravity.g = [0, 0, \"down\"]: an array of 3 numbers [gx, gy, gz]");
  CHECK_THROWS_WITH(parse(kMinimal + "[output]\nviews = [\"iso\", \"side\"]\n"),
                    "s.toml:25: output.views = [\"iso\", \"side\"]: an array of strings, each one "
                    "of \"iso\", \"front\", \"top\", \"cut\"");
  CHECK_THROWS_WITH(
      parse("box = 3\n" + with("[box]\nlx = 0.006\nly = 0.006\ninitial_porosity = 0.75\n", "")),
      "s.toml:1: box = 3: a table ([box])");
  // Integers are accepted for numbers.
  CHECK(parse(with("t_end = 0.01", "t_end = 1")).run.t_end == 1.0);
}

TEST_CASE("scene: missing required keys", "[scene]") {
  CHECK_THROWS_WITH(parse(with("dt = 1e-8\n", "")), "s.toml:1: run.dt: missing required key");
  CHECK_THROWS_WITH(parse(with("name = \"t\"\n", "")), "s.toml:1: run.name: missing required key");
  CHECK_THROWS_WITH(parse(with("radius = 75e-6\n", "")),
                    "s.toml:11: particles.radius: missing required key");
  CHECK_THROWS_WITH(parse(with("friction = 0.42\n", "")),
                    "s.toml:15: material.friction: missing required key");
  // A missing section: line unknown.
  CHECK_THROWS_WITH(parse(with("[contact]\nmodel = \"hertz\"\n", "")),
                    "s.toml: contact.model: missing required key");
  const auto e = error_of(with("lx = 0.006\n", ""));
  CHECK(e.line == 6);
  CHECK(e.key == "box.lx");
  CHECK(e.value.empty());
  CHECK(e.expected == "missing required key");
  CHECK_THROWS_WITH(parse(with("initial_porosity = 0.75\n", "")),
                    "s.toml:6: box.lz: missing required key (give box.lz or box.initial_porosity)");
  CHECK_THROWS_WITH(parse(with("radius = 75e-6", "radius = 75e-6\ndistribution = \"uniform\"")),
                    "s.toml:11: particles.width: missing required key (distribution \"uniform\")");
  CHECK_THROWS_WITH(parse(with("radius = 75e-6", "radius = 75e-6\ndistribution = \"gaussian\"")),
                    "s.toml:11: particles.sigma: missing required key (distribution \"gaussian\")");
  CHECK_THROWS_WITH(parse(kMinimal + "cohesion = \"sjkr\"\n"),
                    "s.toml:22: contact.cohesion_energy_density: missing required key (cohesion "
                    "\"sjkr\")");
  CHECK_THROWS_WITH(parse(kMinimal + "van_der_waals = true\n"),
                    "s.toml:22: contact.hamaker: missing required key (van_der_waals = true)");
}

TEST_CASE("scene: out-of-range values", "[scene]") {
  CHECK_THROWS_WITH(parse(with("radius = 75e-6", "radius = -75e-6")),
                    "s.toml:13: particles.radius = -75e-6: a number > 0");
  CHECK_THROWS_WITH(parse(with("restitution = 0.75", "restitution = 0")),
                    "s.toml:19: material.restitution = 0: a number in (0, 1]");
  CHECK_THROWS_WITH(parse(with("restitution = 0.75", "restitution = 1.5")),
                    "s.toml:19: material.restitution = 1.5: a number in (0, 1]");
  CHECK_NOTHROW(parse(with("restitution = 0.75", "restitution = 1")));
  CHECK_THROWS_WITH(parse(with("poisson_ratio = 0.29", "poisson_ratio = 0.5")),
                    "s.toml:18: material.poisson_ratio = 0.5: a number in [0, 0.5)");
  CHECK_NOTHROW(parse(with("poisson_ratio = 0.29", "poisson_ratio = 0")));
  CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = 0")), "s.toml:3: run.dt = 0: a number > 0");
  CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = 1e-8\nmax_overlap = 0")),
                    "s.toml:4: run.max_overlap = 0: a number in (0, 1]");
  CHECK(parse(kMinimal).run.max_overlap == 0.05);
  CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = -1.0")), "s.toml:3: run.dt = -1.0: a number > 0");
  CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = nan")), "s.toml:3: run.dt = nan: a number > 0");
  CHECK_THROWS_WITH(parse(with("initial_porosity = 0.75", "initial_porosity = 1.0")),
                    "s.toml:9: box.initial_porosity = 1.0: a number in (0, 1)");
  CHECK_THROWS_WITH(parse(with("count = 100", "count = 0")),
                    "s.toml:12: particles.count = 0: an integer >= 1");
  CHECK_THROWS_WITH(parse(with("count = 100", "count = 3000000000")),
                    "s.toml:12: particles.count = 3000000000: an integer in [1, 2147483647]");
  CHECK_THROWS_WITH(parse(with("t_end = 0.01", "t_end = 0.01\nseed = -1")),
                    "s.toml:5: run.seed = -1: an integer >= 0");
  CHECK_THROWS_WITH(parse(kMinimal + "[output]\nimage_width = 8193\n"),
                    "s.toml:25: output.image_width = 8193: an integer in [16, 8192]");
  CHECK_THROWS_WITH(parse(with("name = \"t\"", "name = \"my run\"")),
                    "s.toml:2: run.name = \"my run\": a non-empty string of at most 200 letters, "
                    "digits, '.', '_', '-' (it names the output folder)");
  CHECK_THROWS(parse(with("name = \"t\"", "name = \"\"")));
  CHECK_THROWS(parse(with("name = \"t\"", "name = \"..\"")));
  CHECK_THROWS_WITH(
      parse(with("radius = 75e-6", "radius = 75e-6\ndistribution = \"uniform\"\nwidth = 150e-6")),
      "s.toml:15: particles.width = 150e-6: a number >= 0 and < 2 x particles.radius (0.00015)");
  CHECK_THROWS_WITH(
      parse(with("radius = 75e-6", "radius = 75e-6\ndistribution = \"gaussian\"\nsigma = 25e-6")),
      "s.toml:15: particles.sigma = 25e-6: a number >= 0 with particles.radius - "
      "particles.truncate x sigma > 0 (radius 7.5e-05, truncate 3)");
  CHECK_NOTHROW(parse(with("radius = 75e-6",
                           "radius = 75e-6\ndistribution = \"gaussian\"\n"
                           "sigma = 25e-6\ntruncate = 2.9")));
  CHECK_THROWS_WITH(
      parse(kMinimal + "h_min = 1e-5\n"),
      "s.toml:24: contact.h_min = 1e-5: a number > 0 and < contact.vdw_cutoff (1e-06)");
  CHECK_THROWS_WITH(parse(kMinimal + "vdw_cutoff = 1e-11\n"),
                    "s.toml:24: contact.vdw_cutoff = 1e-11: a number > contact.h_min (1e-10)");
}

TEST_CASE("scene: bad enumerations", "[scene]") {
  const auto e = error_of(with("model = \"hertz\"", "model = \"hokey\""));
  CHECK(e.line == 23);
  CHECK(e.key == "contact.model");
  CHECK(e.value == "\"hokey\"");
  CHECK(std::string(e.what()) ==
        "s.toml:23: contact.model = \"hokey\": one of \"hertz\", \"hooke\"");
  CHECK_THROWS_WITH(parse(with("radius = 75e-6", "distribution = \"normal\"")),
                    "s.toml:13: particles.distribution = \"normal\": one of \"mono\", \"uniform\", "
                    "\"gaussian\"");
  CHECK_THROWS_WITH(parse(kMinimal + "cohesion = \"jkr\"\n"),
                    "s.toml:24: contact.cohesion = \"jkr\": one of \"none\", \"sjkr\"");
  CHECK_THROWS_WITH(parse(kMinimal + "rolling = \"epsd\"\n"),
                    "s.toml:24: contact.rolling = \"epsd\": one of \"none\", \"cdt\"");
}

TEST_CASE("scene: output.color_by names a particle frame array, views a camera", "[scene]") {
  // The loader knows the frame arrays (sim/frame_arrays.hpp), so `check` refuses what `run` would.
  for (const cohpack::FrameArray& a : cohpack::particle_frame_arrays()) {
    INFO(a.name);
    CHECK(parse(kMinimal + "[output]\ncolor_by = \"" + std::string(a.name) + "\"\n")
              .output.color_by == a.name);
  }
  const auto e = error_of(kMinimal + "[output]\ncolor_by = \"temperature\"\n");
  CHECK(e.key == "output.color_by");
  CHECK(e.line == 25);
  CHECK(e.expected == "one of the particle frame arrays: " + cohpack::particle_frame_array_names());
  CHECK_THAT(e.expected, Catch::Matchers::Contains("pressure"));

  CHECK_THROWS_WITH(parse(kMinimal + "[output]\nviews = []\n"),
                    Catch::Matchers::Contains("output.views = []: an array of strings, each one of "
                                              "\"iso\", \"front\", \"top\", \"cut\", at least one"));
  for (const auto& v : cohpack::kViewNames) {
    INFO(v.name);
    CHECK(cohpack::parse_view(v.name) == v.value);
    CHECK(cohpack::to_string(v.value) == v.name);
  }
  CHECK_FALSE(cohpack::parse_view("side"));
}

TEST_CASE("scene: box height and initial_state", "[scene]") {
  CHECK_THROWS_WITH(
      parse(with("initial_porosity = 0.75", "lz = 0.01\ninitial_porosity = 0.75")),
      "s.toml:10: box.initial_porosity = 0.75: not allowed together with box.lz: give exactly "
      "one of them");
  CHECK(*parse(with("initial_porosity = 0.75", "lz = 0.01")).box.lz == 0.01);

  TempDir dir;
  dir.write("states/final_state.csv", "id,x,y,z,r\n");

  SECTION("relative to the scene file's folder, stored absolute and normalised") {
    const auto text =
        with("count = 100\nradius = 75e-6\n", "initial_state = \"../states/./final_state.csv\"\n",
             with("initial_porosity = 0.75", "lz = 0.004"));
    const auto file = dir.write("scenes/a.toml", text);
    const auto sc = cohpack::load_scene(file);
    REQUIRE(sc.particles.initial_state);
    CHECK(*sc.particles.initial_state == (dir.path / "states" / "final_state.csv"));
    CHECK(sc.particles.initial_state->is_absolute());
    CHECK(sc.particles.count == 0);
    CHECK(sc.particles.radius == 0);
    CHECK_THAT(sc.resolved_toml,
               Catch::Matchers::Contains("initial_state = \"" +
                                         (dir.path / "states/final_state.csv").string() + "\""));
    CHECK_THAT(sc.resolved_toml, !Catch::Matchers::Contains("count ="));
    // The resolved copy loads from anywhere (the path is absolute).
    CHECK(*parse(sc.resolved_toml).particles.initial_state == *sc.particles.initial_state);
  }
  SECTION("count is stored when given") {
    const auto text = with("radius = 75e-6\n", "initial_state = \"states/final_state.csv\"\n",
                           with("initial_porosity = 0.75", "lz = 0.004"));
    CHECK(cohpack::load_scene(dir.write("b.toml", text)).particles.count == 100);
  }
  SECTION("with initial_state the box height may come from initial_porosity") {
    const auto text = with("radius = 75e-6\n", "initial_state = \"states/final_state.csv\"\n");
    const auto sc = cohpack::load_scene(dir.write("c.toml", text));
    CHECK_FALSE(sc.box.lz.has_value());
    CHECK(*sc.box.initial_porosity == 0.75);
  }
  SECTION("a missing initial_state file") {
    const auto text = with("radius = 75e-6\n", "initial_state = \"nothere.csv\"\n",
                           with("initial_porosity = 0.75", "lz = 0.004"));
    const auto file = dir.write("d.toml", text);
    try {
      cohpack::load_scene(file);
      FAIL("no SceneError thrown");
    } catch (const SceneError& e) {
      CHECK(e.file == file.string());
      CHECK(e.line == 13);
      CHECK(e.key == "particles.initial_state");
      CHECK(e.value == "\"nothere.csv\"");
      CHECK(std::string(e.what()) == file.string() +
                                         ":13: particles.initial_state = \"nothere.csv\": a path "
                                         "to an existing file (not found: " +
                                         (dir.path / "nothere.csv").string() + ")");
    }
  }
}

TEST_CASE("scene: TOML syntax errors and unreadable files", "[scene]") {
  const auto e = error_of(with("dt = 1e-8", "dt = = 1"));
  CHECK(e.file == "s.toml");
  CHECK(e.line == 3);
  CHECK(e.key.empty());
  CHECK_THAT(std::string(e.what()), Catch::Matchers::StartsWith("s.toml:3: "));
  CHECK(error_of(kMinimal + "\n\n[run]\n").line == 26);  // redefined table

  CHECK_THROWS_WITH(cohpack::load_scene("/nonexistent/dir/x.toml"),
                    "/nonexistent/dir/x.toml: cannot read scene file: no such file");
  TempDir dir;
  CHECK_THROWS_WITH(cohpack::load_scene(dir.path),
                    dir.path.string() + ": cannot read scene file: it is a directory");
  const auto ok = cohpack::load_scene(dir.write("ok.toml", kMinimal));
  CHECK(ok.file == dir.path / "ok.toml");
  CHECK(ok.run.name == "t");
}

TEST_CASE("scene: --set overrides", "[scene]") {
  const auto sc =
      parse(kMinimal, {"contact.model=\"hooke\"", "run.t_end=0.05", "gravity.g=[0,0,-1]",
                       " run.seed = 7 ", "walls.cohesion=false", "output.views=[\"top\"]"});
  CHECK(sc.contact.model == cohpack::NormalModel::Hooke);
  CHECK(sc.run.t_end == 0.05);
  CHECK(sc.gravity == cohpack::Vec3(0, 0, -1));
  CHECK(sc.run.seed == 7);
  CHECK_FALSE(sc.walls.cohesion);
  CHECK(sc.output.views == std::vector<cohpack::View>{cohpack::View::Top});
  CHECK_THAT(sc.resolved_toml, Catch::Matchers::Contains("model = \"hooke\"\n"));
  CHECK_THAT(sc.resolved_toml, Catch::Matchers::Contains("t_end = 0.05\n"));
  CHECK_THAT(sc.resolved_toml, Catch::Matchers::Contains("# --set run.t_end=0.05\n"));
  CHECK(parse(kMinimal, {"run.t_end=1", "run.t_end=2"}).run.t_end == 2.0);  // the last one wins

  SECTION("overridden values are validated and reported as --set") {
    const auto e = error_of(kMinimal, {"run.dt=-1"});
    CHECK(e.file == "--set");
    CHECK(e.line == 0);
    CHECK(std::string(e.what()) == "--set: run.dt = -1: a number > 0");
    CHECK_THROWS_WITH(parse(kMinimal, {"contact.model=\"hokey\""}),
                      "--set: contact.model = \"hokey\": one of \"hertz\", \"hooke\"");
    CHECK_THROWS_WITH(parse(kMinimal, {"particles.count=1.5"}),
                      "--set: particles.count = 1.5: an integer >= 1");
    CHECK_THROWS_WITH(parse(kMinimal, {"box.lz=0.01"}),
                      "--set: box.lz = 0.01: not allowed together with box.initial_porosity: give "
                      "exactly one of them");
    // Errors on keys that were not overridden still name the scene file.
    CHECK_THROWS_WITH(parse(with("dt = 1e-8", "dt = 0"), {"run.t_end=1"}),
                      "s.toml:3: run.dt = 0: a number > 0");
  }
  SECTION("unknown keys and sections given by --set") {
    CHECK_THROWS_WITH(parse(kMinimal, {"run.foo=1"}), "--set: run.foo = 1: " + kRunKeys);
    CHECK_THROWS_WITH(parse(kMinimal, {"extra.x=1"}), "--set: extra.x = 1: " + kSections);
  }
  SECTION("malformed overrides") {
    for (const std::string bad : {"run.dt", "dt=1", "run.dt.x=1", ".dt=1", "run.=1"}) {
      const auto e = error_of(kMinimal, {bad});
      CHECK(e.file == "--set");
      CHECK(std::string(e.what()) == "--set: malformed override \"" + bad +
                                         "\": expected section.key=value (value in TOML)");
    }
    const auto e = error_of(kMinimal, {"contact.model=hooke"});
    CHECK(e.file == "--set");
    CHECK(e.key == "contact.model");
    CHECK(e.value == "hooke");
    CHECK_THAT(std::string(e.what()),
               Catch::Matchers::StartsWith(
                   "--set: contact.model = hooke: a TOML value (strings need double quotes): "));
    CHECK_THROWS_WITH(parse(kMinimal, {"run.dt="}), "--set: run.dt: a TOML value after '='");
    CHECK(error_of(kMinimal, {"run.dt=1 x=2"}).file == "--set");
  }
}

TEST_CASE("scene: the to_string names", "[scene]") {
  CHECK(std::string(cohpack::to_string(cohpack::Distribution::Mono)) == "mono");
  CHECK(std::string(cohpack::to_string(cohpack::Distribution::Uniform)) == "uniform");
  CHECK(std::string(cohpack::to_string(cohpack::Distribution::Gaussian)) == "gaussian");
  CHECK(std::string(cohpack::to_string(cohpack::NormalModel::Hertz)) == "hertz");
  CHECK(std::string(cohpack::to_string(cohpack::NormalModel::Hooke)) == "hooke");
  CHECK(std::string(cohpack::to_string(cohpack::Cohesion::None)) == "none");
  CHECK(std::string(cohpack::to_string(cohpack::Cohesion::Sjkr)) == "sjkr");
  CHECK(std::string(cohpack::to_string(cohpack::Rolling::None)) == "none");
  CHECK(std::string(cohpack::to_string(cohpack::Rolling::Cdt)) == "cdt");
  CHECK(std::string(cohpack::to_string(cohpack::VtkEncoding::RawAppended)) == "raw-appended");
  CHECK(std::string(cohpack::to_string(cohpack::View::Front)) == "front");
}

TEST_CASE("scene: the 60 paper scenes parse", "[scene][paper]") {
  const fs::path dir = fs::path(COHPACK_SOURCE_DIR) / "scenes" / "paper";
  REQUIRE(fs::is_directory(dir));
  std::set<std::string> names;
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".toml") continue;
    ++files;
    INFO(entry.path().string());
    const auto sc = cohpack::load_scene(entry.path());
    CHECK(sc.run.name == entry.path().stem().string());
    names.insert(sc.run.name);

    // Table 1 and the paper's setup, the same in every scene.
    CHECK(sc.run.dt == 1e-8);
    CHECK(sc.run.t_end == 0.2);
    CHECK(sc.run.settle_speed == 1e-8);
    CHECK(sc.box.lx == 0.006);
    CHECK(sc.box.ly == 0.006);
    CHECK(sc.box.initial_porosity.value_or(0) == 0.75);
    CHECK(sc.particles.count == 4500);
    CHECK(sc.material.density == 7870);
    CHECK(sc.material.youngs_modulus == 2e11);
    CHECK(sc.material.poisson_ratio == 0.29);
    CHECK(sc.material.restitution == 0.75);
    CHECK(sc.material.friction == 0.42);
    CHECK(sc.material.rolling_friction == 2e-4);
    CHECK(sc.contact.rolling == cohpack::Rolling::Cdt);
    CHECK(sc.output.every == 1e-3);

    // The name says which case it is.
    const std::string& n = sc.run.name;
    const bool hertz = n.rfind("hertz-", 0) == 0;
    const bool coh = n.find("-coh-") != std::string::npos;
    CHECK(sc.contact.model == (hertz ? cohpack::NormalModel::Hertz : cohpack::NormalModel::Hooke));
    CHECK(sc.contact.cohesion == (coh ? cohpack::Cohesion::Sjkr : cohpack::Cohesion::None));
    if (coh) CHECK(sc.contact.cohesion_energy_density == 0.280);
    CHECK(sc.contact.van_der_waals == (hertz && coh));
    if (hertz && coh) {
      CHECK(sc.contact.hamaker == 21.1e-20);
      CHECK(sc.contact.h_min == 1e-10);
      CHECK(sc.contact.vdw_cutoff == 1e-6);
    }
    if (!hertz) CHECK(sc.contact.characteristic_velocity == 1.0);
    CHECK(sc.walls.cohesion == coh);
    CHECK_FALSE(sc.walls.van_der_waals);
    const int r_um = std::stoi(n.substr(n.size() - 3));
    CHECK(sc.particles.radius == Approx(r_um * 1e-6).epsilon(1e-12));
    if (n.find("-uniform-") != std::string::npos) {
      CHECK(sc.particles.distribution == cohpack::Distribution::Uniform);
      CHECK(sc.particles.width == 20e-6);
    } else if (n.find("-gaussian-") != std::string::npos) {
      CHECK(sc.particles.distribution == cohpack::Distribution::Gaussian);
      CHECK(sc.particles.sigma == 6.665e-6);
      CHECK(sc.particles.truncate == 3);
    } else {
      CHECK(n.find("-mono-") != std::string::npos);
      CHECK(sc.particles.distribution == cohpack::Distribution::Mono);
    }
  }
  CHECK(files == 60);
  CHECK(names.size() == 60);
  for (const char* model : {"hertz", "hooke"})
    for (const char* coh : {"coh", "nocoh"})
      for (const char* dist : {"mono", "uniform", "gaussian"})
        for (const char* r : {"075", "085", "100", "110", "120"})
          CHECK(names.count(std::string(model) + "-" + coh + "-" + dist + "-R" + r) == 1);
}
