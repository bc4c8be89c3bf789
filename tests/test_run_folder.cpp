// An output folder's life cycle (sim/run_folder.hpp): run ids tie its files together, a later run
// outdates an earlier run's summary, one writer at a time (run.lock), and what a resume needs of
// the time series.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "campaign/sweep.hpp"
#include "sim/fileio.hpp"
#include "sim/run.hpp"
#include "sim/run_folder.hpp"
#include "sim/scene.hpp"

using namespace cohpack;
namespace fs = std::filesystem;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("cohpack_folder_" + std::to_string(getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void put(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary) << text;
}

std::string summary(const std::string& stop, const std::string& run_id = "") {
  std::string run = "\"stop_reason\": \"" + stop + "\"";
  if (!run_id.empty()) run += ", \"run_id\": \"" + run_id + "\"";
  return "{\"run\": {" + run + "}}";
}

const char* const kScene = R"([run]
name = "folder"
dt = 1e-7
t_end = 1e-3
)";

}  // namespace

TEST_CASE("run folder: run ids are unique and survive the scene copy", "[run_folder]") {
  const std::string a = new_run_id(), b = new_run_id();
  CHECK(std::regex_match(a, std::regex("[0-9]{8}T[0-9]{6}Z-[0-9a-f]{16}")));
  CHECK(a != b);
  const fs::path d = fresh_dir("copy");
  const std::string resolved =
      load_scene(fs::path(COHPACK_SOURCE_DIR) / "scenes" / "demo.toml").resolved_toml;
  put(d / "scene.toml", scene_copy(a, resolved));
  CHECK(scene_copy_run_id(d / "scene.toml") == a);
  // The copy is still the scene (the id is a comment).
  const Scene back = load_scene(d / "scene.toml");
  const auto body = [](const std::string& t) { return t.substr(t.find("\n[run]")); };
  CHECK(body(back.resolved_toml) == body(resolved));
  CHECK(back.run.name == "demo");
  put(d / "scene.toml", resolved);  // an older cohpack's copy
  CHECK_FALSE(scene_copy_run_id(d / "scene.toml"));
  CHECK_FALSE(scene_copy_run_id(d / "absent.toml"));
  fs::remove_all(d);
}

TEST_CASE("run folder: only the summary of the run scene.toml names counts", "[run_folder]") {
  const fs::path d = fresh_dir("state");
  const fs::path scene = d / "scene.toml", sum = d / "summary.json";
  CHECK_FALSE(read_folder_state(d).finished());
  CHECK_FALSE(read_folder_state(d).stop_reason);

  put(scene, scene_copy("run-1", kScene));
  put(sum, summary("t_end", "run-1"));
  CHECK(read_folder_state(d).finished());
  put(sum, summary("settled", "run-1"));
  CHECK(read_folder_state(d).finished());
  put(sum, summary("interrupted", "run-1"));
  CHECK(read_folder_state(d).summary_is_current());
  CHECK_FALSE(read_folder_state(d).finished());

  // A re-run started (scene.toml first): the earlier finished summary is stale.
  put(sum, summary("t_end", "run-1"));
  put(scene, scene_copy("run-2", kScene));
  FolderState f = read_folder_state(d);
  CHECK_FALSE(f.summary_is_current());
  CHECK_FALSE(f.finished());
  CHECK(f.stop_reason == "t_end");
  CHECK(f.scene_run_id == "run-2");
  CHECK(f.summary_run_id == "run-1");
  // An older cohpack's summary under a new run's scene copy, and the other way round.
  put(sum, summary("t_end"));
  CHECK_FALSE(read_folder_state(d).finished());
  put(scene, kScene);
  put(sum, summary("t_end", "run-1"));
  CHECK_FALSE(read_folder_state(d).finished());
  // A folder written wholly by an older cohpack (no ids anywhere) keeps its meaning, as does a
  // summary with no scene.toml beside it.
  put(sum, summary("t_end"));
  CHECK(read_folder_state(d).finished());
  fs::remove(scene);
  put(sum, summary("settled", "run-1"));
  CHECK(read_folder_state(d).finished());
  // A summary cut by a crash counts as none.
  put(sum, "{\"run\": {\"stop_re");
  CHECK_FALSE(read_folder_state(d).stop_reason);
  fs::remove_all(d);
}

TEST_CASE("run folder: sweep neither skips nor fails a folder whose re-run stopped early",
          "[run_folder][sweep]") {
  const fs::path d = fresh_dir("sweep_state");
  put(d / "scene.toml", scene_copy("run-1", kScene));
  put(d / "summary.json", summary("t_end", "run-1"));
  CHECK(sweep::run_state(d) == sweep::RunState::Finished);
  put(d / "summary.json", summary("failed", "run-1"));
  CHECK(sweep::run_state(d) == sweep::RunState::Failed);
  put(d / "scene.toml", scene_copy("run-2", kScene));
  CHECK(sweep::run_state(d) == sweep::RunState::New);
  put(d / "summary.json", summary("t_end", "run-1"));
  CHECK(sweep::run_state(d) == sweep::RunState::New);
  put(d / "checkpoint.bin", "(run-2's)");
  CHECK(sweep::run_state(d) == sweep::RunState::Resumable);
  fs::remove_all(d);
}

TEST_CASE("run folder: one writer at a time, released with its holder", "[run_folder]") {
  const fs::path d = fresh_dir("lock");
  const std::string pid = std::to_string(getpid());
  {
    const FolderLock held(d);
    std::ifstream in(FolderLock::file(d));
    std::string text;
    std::getline(in, text);
    CHECK(text == pid);
    // Another open of the lock file is another owner, also within one process.
    try {
      const FolderLock second(d);
      FAIL("a second lock on a held folder was granted");
    } catch (const OutputError& e) {
      const std::string msg = e.what();
      CHECK(msg.find(d.string() + " is in use by another cohpack run (pid " + pid) !=
            std::string::npos);
      CHECK(msg.find("kill -INT " + pid) != std::string::npos);
    }
  }
  // Released: the next one gets it, and a longer pid left in the file is overwritten whole.
  put(FolderLock::file(d), "123456789012\n");
  {
    const FolderLock again(d);
    std::ifstream in(FolderLock::file(d));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    CHECK(text == pid + "\n");
  }
  // A lock file that is not a regular file is an output error naming it.
  const fs::path odd = d / "odd";
  fs::create_directories(FolderLock::file(odd));
  CHECK_THROWS_WITH(FolderLock(odd), Catch::Contains(FolderLock::file(odd).string()));
  fs::remove_all(d);
}

TEST_CASE("run folder: a resume needs the series' regular rows up to its checkpoint",
          "[run_folder]") {
  const fs::path d = fresh_dir("series");
  const fs::path f = d / "timeseries.csv";
  // The header the run writes (a resume rewrites the file from it).
  std::string header;
  {
    TimeSeriesWriter w(f);
    w.on_sample(Sample{});
    std::ifstream in(f);
    std::getline(in, header);
    header += "\n";
  }
  const auto row = [](long long step) { return "0.1," + std::to_string(step) + ",1,2,3\n"; };
  const auto refused = [&](const std::string& text, std::int64_t step, const std::string& why) {
    put(f, text);
    INFO(text);
    CHECK_THROWS_WITH(check_series_resumable(f, step, 100),
                      Catch::Contains(f.string() + ": " + why) &&
                          Catch::Contains("through step " + std::to_string(step / 100 * 100)));
  };
  const std::string whole = header + row(0) + row(100) + row(200) + row(300);
  put(f, whole);
  CHECK_NOTHROW(check_series_resumable(f, 300, 100));
  CHECK_NOTHROW(check_series_resumable(f, 250, 100));  // rows after the checkpoint are redone
  // The row of a stop between samples, and a cut last line, are dropped by the resume too.
  put(f, header + row(0) + row(100) + row(170) + row(200) + "0.3,3");
  CHECK_NOTHROW(check_series_resumable(f, 200, 100));
  refused(header + row(0) + row(100), 300, "rows through step 100 only");
  refused(header + row(0) + row(100) + "0.2,2", 250, "rows through step 100 only");
  refused(header + row(0) + row(200) + row(300), 300, "rows through step 0 only");
  refused(header, 100, "no row at step 0");
  refused(row(0) + row(100), 100, "does not start with the time-series header");
  fs::remove(f);
  CHECK_THROWS_WITH(check_series_resumable(f, 100, 100), Catch::Contains(f.string() + ": missing"));
  fs::remove_all(d);
}

TEST_CASE("run folder: a series from before the wall columns resumes, those cells empty",
          "[run_folder]") {
  const fs::path d = fresh_dir("series_no_walls");
  const fs::path f = d / "timeseries.csv";
  const std::string old_header =
      "t,step,kinetic,rotational,potential,elastic_normal,elastic_tangential,dissipated,"
      "cohesion_work,total,mean_speed,contacts,coordination,bed_height\n";
  const auto row = [](long long step) {
    return "0.1," + std::to_string(step) + ",1,2,3,4,5,6,7,8,9,10,11,12\n";
  };
  put(f, old_header + row(0) + row(100) + row(200));
  CHECK_NOTHROW(check_series_resumable(f, 200, 100));
  {
    TimeSeriesWriter w(f);
    w.on_resume({150, 100, {}});  // keeps steps 0 and 100; the resumed run redoes 200
    Sample s;
    s.step = 200;
    s.wall_force[4] = Vec3(0, 0, -2.5e-7);
    w.on_sample(s);
  }
  std::ifstream in(f);
  std::string header, line;
  std::getline(in, header);
  CHECK(header.rfind(old_header.substr(0, old_header.size() - 1) + ",wall_x0_fx,", 0) == 0);
  std::vector<std::string> rows;
  while (std::getline(in, line)) rows.push_back(line);
  REQUIRE(rows.size() == 3);
  const std::string empty(18, ',');
  CHECK(rows[0] == row(0).substr(0, row(0).size() - 1) + empty);
  CHECK(rows[1] == row(100).substr(0, row(100).size() - 1) + empty);
  CHECK(std::count(rows[2].begin(), rows[2].end(), ',') == 31);
  CHECK(rows[2].find(",0,0,-2.5e-07,0,0,0") != std::string::npos);  // the floor's load
  fs::remove_all(d);
}
