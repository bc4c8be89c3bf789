// The corpus of bad scenes (tests/bad_scenes/NAME.toml, each with its expected message in
// NAME.expected) and the fuzz corpus (tests/fuzz/corpus/): no input may do anything but load or
// throw SceneError, and the CLI turns a bad scene into exit 2 without creating its output folder.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "sim/scene.hpp"
#include "tests/cli_helpers.hpp"

namespace fs = std::filesystem;
using cohpack::test::Result;
using cohpack::test::run_cohpack;
using cohpack::test::shell_quote;

namespace {

const fs::path kBadScenes = fs::path(COHPACK_SOURCE_DIR) / "tests" / "bad_scenes";
const fs::path kFuzzCorpus = fs::path(COHPACK_SOURCE_DIR) / "tests" / "fuzz" / "corpus";

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  REQUIRE(in);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

std::string rtrim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

// NAME.toml files of tests/bad_scenes, sorted.
std::vector<fs::path> bad_scene_files() {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(kBadScenes))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::string expected_message(const fs::path& scene) {
  fs::path e = scene;
  e.replace_extension(".expected");
  return rtrim(read_file(e));
}

// The message of the SceneError load_scene throws for `file`, with the folder part of the path
// removed (so it starts with NAME.toml); "" if it loads, "<other exception>: ..." otherwise.
std::string load_error(const fs::path& file) {
  try {
    cohpack::load_scene(file);
  } catch (const cohpack::SceneError& e) {
    std::string m = e.what();
    const std::string prefix = file.parent_path().string() + "/";
    if (m.rfind(prefix, 0) == 0) m.erase(0, prefix.size());
    return m;
  } catch (const std::exception& e) {
    return std::string("<other exception>: ") + e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("bad scenes: each file is rejected with its expected message", "[scene][bad_scenes]") {
  const auto files = bad_scene_files();
  REQUIRE(files.size() >= 25);
  for (const auto& f : files) {
    const std::string name = f.filename().string();
    INFO("scene " << f.string());
    fs::path e = f;
    e.replace_extension(".expected");
    REQUIRE(fs::exists(e));
    const std::string expected = expected_message(f);
    REQUIRE(!expected.empty());
    // Every expected message names its file first (with its line when it has one).
    CHECK(expected.rfind(name + ":", 0) == 0);

    const std::string got = load_error(f);
    INFO("expected: " << expected);
    INFO("got:      " << got);
    CHECK(got.find(expected) != std::string::npos);
    // One line, no control characters (a CR of a CRLF file, a NUL of a binary one) in it.
    CHECK(std::none_of(got.begin(), got.end(),
                       [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }));
  }
}

TEST_CASE("bad scenes: every .expected has its scene", "[scene][bad_scenes]") {
  for (const auto& e : fs::directory_iterator(kBadScenes)) {
    if (e.path().extension() != ".expected") continue;
    fs::path scene = e.path();
    scene.replace_extension(".toml");
    INFO(e.path().string());
    CHECK(fs::exists(scene));
  }
}

TEST_CASE("bad scenes: bad --set overrides of a good scene", "[scene][bad_scenes]") {
  const fs::path demo = fs::path(COHPACK_SOURCE_DIR) / "scenes" / "demo.toml";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"run.dt=-1", "--set: run.dt = -1: a number > 0"},
      {"run.dt", "--set: malformed override \"run.dt\": expected section.key=value"},
      {"a.b.c=1", "--set: malformed override \"a.b.c=1\""},
      {".dt=1", "--set: malformed override \".dt=1\""},
      {"run.dt=", "--set: run.dt: a TOML value after '='"},
      {"run.dtt=1", "--set: run.dtt = 1: unknown key: expected one of name, dt,"},
      {"nosuch.x=1", "--set: nosuch.x = 1: unknown key: expected one of run, box,"},
      {"run.name=demo2", "--set: run.name = demo2: a TOML value (strings need double quotes)"},
      {"run.dt=\"x", "--set: run.dt = \"x: a TOML value"},
      {"run.dt=1 2", "--set: run.dt = 1 2: a TOML value"},
      {"run.dt=1\nrun.t_end=2", "--set: run.dt = 1\nrun.t_end=2: a single TOML value"},
      {"run.dt=1e400", "--set: run.dt = 1e400: a TOML value"},
      {"run.dt=nan", "--set: run.dt = nan: a number > 0"},
      {"run.threads=0", "--set: run.threads = 0: an integer >= 1"},
      {"box.lz=1e-3", "--set: box.lz = 1e-3: not allowed together with box.initial_porosity"},
      {"gravity.g=[0,1]", "--set: gravity.g = [0,1]: an array of 3 numbers"},
      {"output.views=[\"side\"]", "--set: output.views = [\"side\"]: an array of strings"},
      {"output.views=[]", "--set: output.views = []: an array of strings, each one of \"iso\""},
      {"output.color_by=\"speeed\"",
       "--set: output.color_by = \"speeed\": one of the particle frame arrays: id, radius,"},
      {"particles.initial_state=\"no/such/file\"",
       "--set: particles.initial_state = \"no/such/file\": a path to an existing file"},
  };
  for (const auto& [set, expected] : cases) {
    INFO("--set " << set);
    std::string got;
    try {
      cohpack::load_scene(demo, {set});
    } catch (const cohpack::SceneError& e) {
      got = e.what();
    }
    INFO("got: " << got);
    CHECK(got.find(expected) != std::string::npos);
  }
}

TEST_CASE("bad scenes: the CLI exits 2 and creates no output folder", "[cli][bad_scenes]") {
  const std::vector<std::string> names = {
      "dt_zero",          "syntax_unclosed_string",
      "binary_garbage",   "empty",
      "unknown_section",  "initial_state_missing",
      "crlf_negative_dt", "huge_number",
      "color_by_unknown", "views_empty",
  };
  for (const auto& n : names) {
    const fs::path scene = kBadScenes / (n + ".toml");
    const fs::path out =
        fs::temp_directory_path() / ("cohpack_bad_scene_" + n + "_" + std::to_string(::getpid()));
    fs::remove_all(out);
    INFO("cohpack run " << scene.string() << " --out " << out.string());
    REQUIRE(fs::exists(scene));
    const Result r =
        run_cohpack("run " + shell_quote(scene.string()) + " --out " + shell_quote(out.string()));
    INFO("output: " << r.output);
    CHECK(r.code == 2);
    CHECK(r.output.find("error: ") != std::string::npos);
    CHECK(r.output.find(expected_message(scene)) != std::string::npos);
    CHECK(!fs::exists(out));
    fs::remove_all(out);
  }
}

TEST_CASE("bad scenes: `check` refuses what `run` would (output keys included)",
          "[cli][bad_scenes]") {
  for (const std::string n : {"color_by_unknown", "views_empty", "image_width_zero"}) {
    const fs::path scene = kBadScenes / (n + ".toml");
    INFO("cohpack check " << scene.string());
    const Result r = run_cohpack("check " + shell_quote(scene.string()));
    INFO("output: " << r.output);
    CHECK(r.code == 2);
    CHECK(r.output.find(expected_message(scene)) != std::string::npos);
  }
}

TEST_CASE("bad scenes: the fuzz corpus loads or throws SceneError", "[scene][fuzz]") {
  // The same two parses as tests/fuzz/scene_fuzzer.cpp: the whole input, and the rest of it with
  // its first line as a --set override. Here under the normal (and the sanitizer) build.
  REQUIRE(fs::is_directory(kFuzzCorpus));
  std::size_t n = 0, loaded = 0;
  for (const auto& e : fs::directory_iterator(kFuzzCorpus)) {
    if (!e.is_regular_file()) continue;
    const std::string text = read_file(e.path());
    INFO("input " << e.path().string());
    const auto try_parse = [&](const std::string& t, const std::vector<std::string>& sets) {
      try {
        cohpack::parse_scene(t, "fuzz.toml", sets);
        ++loaded;
      } catch (const cohpack::SceneError&) {
      } catch (const std::exception& ex) {
        FAIL("not a SceneError: " << ex.what());
      }
    };
    try_parse(text, {});
    if (const auto nl = text.find('\n'); nl != std::string::npos)
      try_parse(text.substr(nl + 1), {text.substr(0, nl)});
    ++n;
  }
  CHECK(n > 0);
  CHECK(loaded > 0);  // the corpus holds valid scenes too
}
