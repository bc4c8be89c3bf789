// Issue 23: robustness of the inputs. State CSV ids read as integers (exact, range-checked,
// unique), duplicate header columns, a UTF-8 BOM, non-finite numbers; step counts t_end / dt and
// output.every / dt that do not fit, t_end below one step; --checkpoint-every nan; numbers in
// messages printed in %g / shortest form, never as hundreds of digits.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "sim/check.hpp"
#include "sim/fileio.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"
#include "sim/state_io.hpp"
#include "tests/cli_helpers.hpp"

namespace fs = std::filesystem;
using cohpack::InputError;
using cohpack::SceneError;
using cohpack::test::Result;
using cohpack::test::run_cohpack;
using cohpack::test::shell_quote;
using cohpack::test::temp_dir;

namespace {

const std::string kHeader = "id,x,y,z,radius,vx,vy,vz\n";

fs::path write_file(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name, std::ios::binary) << text;
  return dir / name;
}

// The InputError message of reading `file` ("" when it reads).
std::string read_error(const fs::path& file) {
  try {
    cohpack::read_state_csv(file, 7870);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// The longest run of consecutive decimal digits in `s`.
std::size_t longest_digit_run(const std::string& s) {
  std::size_t best = 0, run = 0;
  for (char c : s) {
    run = (c >= '0' && c <= '9') ? run + 1 : 0;
    best = std::max(best, run);
  }
  return best;
}

// A small valid scene (10 particles in a 2 mm box); `run_extra` and `output_extra` are appended
// to its [run] and [output] sections.
std::string scene_text(const std::string& run_extra = "", const std::string& output_extra = "") {
  return "[run]\n"              // 1
         "name = \"robust\"\n"  // 2
         "dt = 1e-8\n"          // 3
         "t_end = 2e-7\n" +     // 4
         run_extra +
         "\n[box]\n"
         "lx = 0.002\n"
         "ly = 0.002\n"
         "lz = 0.002\n"
         "\n[particles]\n"
         "count = 10\n"
         "radius = 75e-6\n"
         "\n[material]\n"
         "density = 7870\n"
         "youngs_modulus = 2e11\n"
         "poisson_ratio = 0.29\n"
         "restitution = 0.75\n"
         "friction = 0.42\n"
         "\n[contact]\n"
         "model = \"hertz\"\n"
         "\n[output]\n"
         "frames = false\n"
         "snapshots = false\n"
         "plots = false\n" +
         output_extra;
}

// The scene text with the first "KEY = ..." line of [run] replaced by "KEY = VALUE".
std::string with_run(const std::string& key, const std::string& value) {
  std::string t = scene_text();
  const std::size_t b = t.find("\n" + key + " = ");
  REQUIRE(b != std::string::npos);
  const std::size_t e = t.find('\n', b + 1);
  return t.replace(b + 1, e - b - 1, key + " = " + value);
}

cohpack::Scene parse(const std::string& text, const std::vector<std::string>& sets = {}) {
  return cohpack::parse_scene(text, "s.toml", sets);
}

SceneError scene_error(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parse(text, sets);
  } catch (const SceneError& e) {
    return e;
  }
  FAIL("no SceneError thrown");
  throw;  // unreachable
}

}  // namespace

// ---- A. the state CSV ---------------------------------------------------------------------

TEST_CASE("state csv: ids are read as integers, exactly up to 2^63 - 1", "[state]") {
  const fs::path d = temp_dir("ids_exact");
  const fs::path f = write_file(d, "s.csv",
                                kHeader + "9223372036854775807,1e-3,1e-3,1e-3,7.5e-5,0,0,0\n" +
                                    "0,2e-3,1e-3,1e-3,7.5e-5,0,0,0\n" +
                                    "9007199254740993,3e-3,1e-3,1e-3,7.5e-5,0,0,0\n");
  const cohpack::State s = cohpack::read_state_csv(f, 7870);
  REQUIRE(s.size() == 3);
  CHECK(s.id[0] == std::numeric_limits<std::int64_t>::max());
  CHECK(s.id[1] == 0);
  CHECK(s.id[2] == 9007199254740993);  // 2^53 + 1: a double would make it 2^53
  cohpack::write_state_csv(d / "out.csv", s);
  const std::string out = cohpack::test::slurp(d / "out.csv");
  CHECK(out.find("\n9223372036854775807,") != std::string::npos);
  CHECK(out.find("\n9007199254740993,") != std::string::npos);
  CHECK(out.find("-9223372036854775808") == std::string::npos);
  // Written in id order.
  CHECK(cohpack::read_state_csv(d / "out.csv", 7870).id ==
        std::vector<std::int64_t>{0, 9007199254740993, std::numeric_limits<std::int64_t>::max()});
}

TEST_CASE("state csv: an id that is not an integer from 0 to 2^63 - 1 is refused", "[state]") {
  const fs::path d = temp_dir("ids_bad");
  for (const std::string id :
       {"1e300", "9223372036854775808", "18446744073709551616", "-1", "-9223372036854775808", "1.5",
        "3.0", "1e3", "", "abc", "0x10", "nan", "inf", "7 8", "+5"}) {
    INFO("id '" << id << "'");
    const fs::path f = write_file(
        d, "s.csv",
        kHeader + "1,1e-3,1e-3,1e-3,7.5e-5,0,0,0\n" + id + ",2e-3,1e-3,1e-3,7.5e-5,0,0,0\n");
    const std::string m = read_error(f);
    INFO("message: " << m);
    // The file, the line, the column (by name and number) and the value as written.
    CHECK(m.rfind(f.string() + ":3: column id (1) = '" + id + "': ", 0) == 0);
    CHECK(m.find("expected an integer in [0, 9223372036854775807]") != std::string::npos);
  }
}

TEST_CASE("state csv: a repeated id is refused, naming both lines", "[state]") {
  const fs::path d = temp_dir("ids_dup");
  const fs::path f =
      write_file(d, "s.csv",
                 kHeader + "4,1e-3,1e-3,1e-3,7.5e-5,0,0,0\n" + "5,2e-3,1e-3,1e-3,7.5e-5,0,0,0\n" +
                     "\n" + "4,3e-3,1e-3,1e-3,7.5e-5,0,0,0\n");
  const std::string m = read_error(f);
  INFO(m);
  CHECK(m.rfind(f.string() + ":5: column id (1) = '4': ", 0) == 0);
  CHECK(m.find("line 2 has the same id") != std::string::npos);
}

TEST_CASE("state csv: a column named twice in the header is refused", "[state]") {
  const fs::path d = temp_dir("header_dup");
  const fs::path f = write_file(d, "s.csv", "id,x,y,z,radius,x\n1,1e-3,1e-3,1e-3,7.5e-5,5e-3\n");
  const std::string m = read_error(f);
  INFO(m);
  CHECK(m.rfind(f.string() + ":1: the column 'x' appears twice (columns 2 and 6)", 0) == 0);
  // Unnamed columns (trailing commas, as spreadsheets write) are not names: still read.
  const fs::path g = write_file(d, "t.csv", "id,x,y,z,radius,,\n1,1e-3,1e-3,1e-3,7.5e-5,,\n");
  CHECK(read_error(g).empty());
}

TEST_CASE("state csv: a UTF-8 byte order mark before the header is skipped", "[state]") {
  const fs::path d = temp_dir("bom");
  const fs::path f =
      write_file(d, "s.csv", "\xEF\xBB\xBF" + kHeader + "3,1e-3,1e-3,1e-3,7.5e-5,0.5,0,0\n");
  const cohpack::State s = cohpack::read_state_csv(f, 7870);
  REQUIRE(s.size() == 1);
  CHECK(s.id[0] == 3);
  CHECK(s.v[0].x() == 0.5);
}

TEST_CASE("state csv: a non-finite number is refused naming file:line, column and value",
          "[state]") {
  const fs::path d = temp_dir("nonfinite");
  struct Case {
    std::string row, column, value;
  };
  for (const Case& c : std::vector<Case>{{"1,nan,1e-3,1e-3,7.5e-5,0,0,0", "x (2)", "nan"},
                                         {"1,1e-3,inf,1e-3,7.5e-5,0,0,0", "y (3)", "inf"},
                                         {"1,1e-3,1e-3,-inf,7.5e-5,0,0,0", "z (4)", "-inf"},
                                         {"1,1e-3,1e-3,1e-3,NaN,0,0,0", "radius (5)", "NaN"},
                                         {"1,1e-3,1e-3,1e-3,7.5e-5,1e400,0,0", "vx (6)", "1e400"},
                                         {"1,1e-3,1e-3,1e-3,7.5e-5,0,0,-nan", "vz (8)", "-nan"}}) {
    INFO(c.row);
    const fs::path f = write_file(d, "s.csv", kHeader + c.row + "\n");
    const std::string m = read_error(f);
    INFO(m);
    CHECK(m ==
          f.string() + ":2: column " + c.column + " = '" + c.value + "': expected a finite number");
  }
}

TEST_CASE("cli: run with a state file keeps 2^63 - 1 ids and refuses 1e300, exit 2",
          "[cli][state]") {
  const fs::path d = temp_dir("state_ids");
  const auto scene_with = [&](const std::string& rows) {
    write_file(d, "s.csv", "id,x,y,z,radius\n" + rows);
    std::string t = scene_text();
    const std::size_t p = t.find("count = 10\n");
    REQUIRE(p != std::string::npos);
    t.replace(p, std::string("count = 10\n").size(), "initial_state = \"s.csv\"\n");
    return write_file(d, "s.toml", t);
  };
  fs::path scene = scene_with(
      "9223372036854775807,5e-4,1e-3,1e-4,7.5e-5\n"
      "12,1.5e-3,1e-3,1e-4,7.5e-5\n");
  Result r = run_cohpack("run " + shell_quote(scene.string()) + " --out " +
                         shell_quote((d / "ok").string()));
  INFO(r.output);
  REQUIRE(r.code == 0);
  const std::string final_state = cohpack::test::slurp(d / "ok" / "final_state.csv");
  CHECK(final_state.find("\n12,") != std::string::npos);
  CHECK(final_state.find("\n9223372036854775807,") != std::string::npos);
  CHECK(final_state.find("-9223372036854775808") == std::string::npos);

  scene = scene_with("1e300,5e-4,1e-3,1e-4,7.5e-5\n");
  r = run_cohpack("run " + shell_quote(scene.string()) + " --out " +
                  shell_quote((d / "bad").string()));
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find("s.csv:2: column id (1) = '1e300': expected an integer") !=
        std::string::npos);
  CHECK_FALSE(fs::exists(d / "bad"));
}

// ---- B. step counts -----------------------------------------------------------------------

TEST_CASE("scene: a t_end / dt step count above 1e15 is refused, naming t_end and dt", "[scene]") {
  SECTION("t_end = 1e12 s of 1e-8 s") {
    const SceneError e = scene_error(with_run("t_end", "1e12"));
    CHECK(e.key == "run.t_end");
    CHECK(e.line == 4);
    CHECK(e.value == "1e12");
    CHECK(std::string(e.what()) ==
          "s.toml:4: run.t_end = 1e12: a number of at most 1e+15 steps of run.dt = 1e-08 s "
          "(t_end / dt = 1e+20 steps)");
  }
  SECTION("dt = 1e-300 given by --set") {
    const SceneError e = scene_error(scene_text(), {"run.dt=1e-300"});
    CHECK(e.key == "run.t_end");
    const std::string m = e.what();
    CHECK(m.find("run.dt = 1e-300 s") != std::string::npos);
    CHECK(m.find("t_end / dt = 2e+293 steps") != std::string::npos);
  }
  SECTION("a ratio that overflows to inf") {
    const SceneError e = scene_error(with_run("t_end", "1e300"), {"run.dt=1e-300"});
    CHECK(e.key == "run.t_end");
    CHECK(std::string(e.what()).find("(t_end / dt = inf steps)") != std::string::npos);
  }
  SECTION("the limit itself: 1e15 steps load, 1e15 + 2 do not") {
    // dt = 0.5 is exact: t_end / dt is exactly 2 t_end.
    CHECK(parse(with_run("t_end", "5e14"), {"run.dt=0.5"}).run.t_end == 5e14);
    CHECK(cohpack::step_count(5e14, 0.5) == cohpack::kMaxSteps);
    CHECK(scene_error(with_run("t_end", "500000000000001.0"), {"run.dt=0.5"}).key == "run.t_end");
    CHECK_FALSE(cohpack::step_count(500000000000001.0, 0.5));
  }
}

TEST_CASE("scene: t_end below one step of dt is refused", "[scene]") {
  const SceneError e = scene_error(with_run("t_end", "1e-4"), {"run.dt=1e-3"});
  CHECK(e.key == "run.t_end");
  CHECK(std::string(e.what()) ==
        "s.toml:4: run.t_end = 1e-4: a number >= run.dt (0.001 s): a run takes at least one step");
  // Exactly one step loads.
  CHECK(parse(with_run("t_end", "1e-3"), {"run.dt=1e-3"}).run.t_end == 1e-3);
}

TEST_CASE("scene: an output.every / dt frame step count that does not fit is refused", "[scene]") {
  SECTION("more than 1e15 steps between frames") {
    const SceneError e = scene_error(scene_text("", "every = 1e12\n"));
    CHECK(e.key == "output.every");
    CHECK(e.value == "1e12");
    const std::string m = e.what();
    CHECK(m.find("at most 1e+15 steps of run.dt = 1e-08 s (every / dt = 1e+20 steps)") !=
          std::string::npos);
  }
  SECTION("more frames than the frame counter holds") {
    // 1e10 steps with a frame at each one.
    const SceneError e =
        scene_error(scene_text("", "every = 1e-8\n"), {"run.t_end=100.0", "run.dt=1e-8"});
    CHECK(e.key == "output.every");
    CHECK(std::string(e.what()).find("at most 2147483647 frames") != std::string::npos);
  }
  SECTION("a long frame interval and one below dt still load") {
    CHECK(parse(scene_text("", "every = 1e3\n")).output.every == 1e3);
    CHECK(parse(scene_text("", "every = 1e-12\n")).output.every == 1e-12);
  }
}

TEST_CASE("scene: output.checkpoint_every must be finite", "[scene]") {
  for (const std::string v : {"nan", "-nan", "inf", "+inf"}) {
    INFO(v);
    const SceneError e = scene_error(scene_text("", "checkpoint_every = " + v + "\n"));
    CHECK(e.key == "output.checkpoint_every");
    CHECK(e.expected == "a number >= 0");
    const SceneError set = scene_error(scene_text(), {"output.checkpoint_every=" + v});
    CHECK(set.key == "output.checkpoint_every");
    CHECK(set.file == "--set");
  }
}

TEST_CASE("run: run_simulation range-checks its step counts before any step", "[run]") {
  cohpack::Scene scene = parse(scene_text());
  const cohpack::InitialBed bed = cohpack::make_initial_bed(scene);
  struct Count : cohpack::RunObserver {
    int frames = 0;
    void on_frame(const cohpack::ObservedFrame&) override { ++frames; }
  };
  for (const auto& [t_end, every] :
       std::vector<std::pair<double, double>>{{1e300, 0.0},
                                              {1e12, 0.0},
                                              {std::numeric_limits<double>::infinity(), 0.0},
                                              {0.4e-8, 0.0},
                                              {2e-7, 1e300}}) {
    INFO("t_end " << t_end << ", every " << every);
    scene.run.t_end = t_end;
    scene.output.every = every;
    cohpack::System sys(cohpack::solver_params(scene, bed.box), bed.state);
    Count obs;
    CHECK_THROWS_AS(cohpack::run_simulation(scene, sys, obs), SceneError);
    CHECK(obs.frames == 0);
    CHECK(sys.steps() == 0);
  }
  // The scene as loaded runs its 20 steps.
  scene.run.t_end = 2e-7;
  scene.output.every = 0;
  cohpack::System sys(cohpack::solver_params(scene, bed.box), bed.state);
  Count obs;
  CHECK(cohpack::run_simulation(scene, sys, obs).steps == 20);
}

TEST_CASE("cli: check and run refuse a step count that does not fit, exit 2", "[cli]") {
  const fs::path d = temp_dir("steps");
  const fs::path scene = write_file(d, "s.toml", scene_text());
  const std::string s = shell_quote(scene.string());
  Result r = run_cohpack("check " + s + " --set run.t_end=1e12");
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find("--set: run.t_end = 1e12: a number of at most 1e+15 steps of run.dt = "
                      "1e-08 s (t_end / dt = 1e+20 steps)") != std::string::npos);

  r = run_cohpack("run " + s + " --set run.dt=1e-300 --out " + shell_quote((d / "o1").string()));
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find(scene.string() + ":4: run.t_end = 2e-7: a number of at most 1e+15 steps "
                                       "of run.dt = 1e-300 s") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "o1"));

  // --allow-large-dt with dt > t_end: refused, not "reached t_end" after 0 steps.
  r = run_cohpack("run " + s + " --set run.dt=1e-6 --allow-large-dt --out " +
                  shell_quote((d / "o2").string()));
  INFO(r.output);
  CHECK(r.code == 2);
  CHECK(r.output.find("run.t_end = 2e-7: a number >= run.dt (1e-06 s)") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "o2"));
  CHECK(run_cohpack("check " + s + " --set run.dt=1e-6 --allow-large-dt").code == 2);

  r = run_cohpack("check " + s + " --set output.every=1e12");
  CHECK(r.code == 2);
  CHECK(r.output.find("output.every = 1e12") != std::string::npos);
}

// ---- C. --checkpoint-every ----------------------------------------------------------------

TEST_CASE("cli: --checkpoint-every must be a finite number >= 0", "[cli]") {
  const fs::path d = temp_dir("ckpt_every");
  const fs::path scene = write_file(d, "s.toml", scene_text());
  for (const std::string v : {"nan", "NaN", "-nan", "inf", "-1", "abc", "1e400", "5s"}) {
    INFO("--checkpoint-every " << v);
    const fs::path out = d / "o";
    const Result r = run_cohpack("run " + shell_quote(scene.string()) + " --checkpoint-every " +
                                 shell_quote(v) + " --out " + shell_quote(out.string()));
    INFO(r.output);
    CHECK(r.code == 2);
    CHECK(r.output.find("--checkpoint-every") != std::string::npos);
    CHECK(r.output.find("'" + v + "': expected a finite number of seconds >= 0") !=
          std::string::npos);
    CHECK(longest_digit_run(r.output) < 20);  // not DBL_MAX in full
    CHECK_FALSE(fs::exists(out));
  }
  for (const std::string v : {"0", "2.5", "1e9"}) {
    INFO("--checkpoint-every " << v);
    const Result r = run_cohpack("run " + shell_quote(scene.string()) + " --checkpoint-every " + v +
                                 " --out " + shell_quote((d / ("ok" + v)).string()));
    INFO(r.output);
    CHECK(r.code == 0);
  }
}

// ---- D. numbers in messages ---------------------------------------------------------------

TEST_CASE("check: a huge dt or box is printed in %g form, not as hundreds of digits", "[cli]") {
  cohpack::Scene scene = parse(scene_text(), {"run.dt=1e299", "run.t_end=1e299"});
  const cohpack::TimeStepCheck c = cohpack::time_step_check(scene, 75e-6);
  CHECK(c.verdict == cohpack::TimeStepVerdict::Refuse);
  INFO(c.message);
  CHECK(longest_digit_run(c.message) < 20);
  CHECK(c.message.find("% of the Rayleigh time") != std::string::npos);
  CHECK(c.message.find("--allow-large-dt runs it") != std::string::npos);  // not cut short
  // A percentage of an ordinary dt still reads as one.
  scene = parse(scene_text(), {"run.dt=5e-8"});
  CHECK(cohpack::time_step_check(scene, 75e-6).message.find(" is 61.5% of the Rayleigh time") !=
        std::string::npos);

  // The free-fall speed through a 1e300 m box.
  scene = parse(scene_text());
  const cohpack::CheckReport rep = cohpack::check_scene(scene, 1e300, 75e-6, 75e-6, 75e-6, 10);
  for (const cohpack::CheckRow& row : rep.rows) {
    INFO(row.name << ": " << row.note);
    CHECK(longest_digit_run(row.note) < 20);
  }

  const fs::path d = temp_dir("huge_dt");
  const fs::path file = write_file(d, "s.toml", scene_text());
  const Result r = run_cohpack("check " + shell_quote(file.string()) +
                               " --set run.dt=1e299 --set run.t_end=1e299 --allow-large-dt");
  INFO(r.output);
  CHECK(r.code == 0);
  CHECK(longest_digit_run(r.output) < 20);
  CHECK(r.output.find("steps to t_end") != std::string::npos);
}
