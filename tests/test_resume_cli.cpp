// `cohpack run` stopped by a signal and `cohpack run --resume`: exit 130 with valid series, then a
// resumed run that ends byte-identical to an uninterrupted one.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

#include "tests/cli_helpers.hpp"

using namespace cohpack::test;

namespace {

// 40 soft spheres settling for 0.05 s (a few seconds of run time).
std::string settling_scene() {
  return R"([run]
name = "resumable"
dt = 2e-7
t_end = 0.05
seed = 4
settle_check_every = 500

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 40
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

[output]
every = 5e-3
snapshots = false
plots = false
)";
}

}  // namespace

TEST_CASE("cli: interrupted by SIGINT and SIGKILL, resumed, the run ends byte-identical",
          "[cli][checkpoint]") {
  const fs::path d = temp_dir("resume");
  const fs::path scene = write(d, "s.toml", settling_scene());
  const fs::path whole = d / "whole", part = d / "part";
  REQUIRE(run_cohpack("run " + scene.string() + " --out " + whole.string()).code == 0);

  // SIGINT: a clean stop with exit 130, a checkpoint and valid series.
  REQUIRE(run_and_signal({"run", scene.string(), "--out", part.string()}, part, 20, SIGINT) == 130);
  REQUIRE(fs::exists(part / "checkpoint.bin"));
  const std::string pvd = slurp(part / "particles.pvd");
  CHECK(pvd.find("</VTKFile>") != std::string::npos);
  CHECK(slurp(part / "summary.json").find("\"interrupted\"") != std::string::npos);

  // SIGKILL after a periodic checkpoint: the resume goes back to that checkpoint.
  REQUIRE(run_and_signal({"run", "--resume", part.string(), "--checkpoint-every", "0.01"}, part,
                         lines(part / "timeseries.csv") + 5, SIGKILL) < 0);
  const Result r = run_cohpack("run --resume " + part.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("resumed at step") != std::string::npos);
  CHECK(slurp(part / "final_state.csv") == slurp(whole / "final_state.csv"));
  CHECK(slurp(part / "particles.pvd") == slurp(whole / "particles.pvd"));
  CHECK(slurp(part / "contacts.pvd") == slurp(whole / "contacts.pvd"));
  CHECK(slurp(part / "timeseries.csv") == slurp(whole / "timeseries.csv"));

  // A finished run has nothing to resume; bad requests are input errors.
  const Result again = run_cohpack("run --resume " + part.string());
  CHECK(again.code == 0);
  CHECK(again.output.find("already finished") != std::string::npos);
  const Result none = run_cohpack("run --resume " + (d / "nothing").string());
  CHECK(none.code == 2);
  CHECK(none.output.find("nothing") != std::string::npos);
  CHECK(run_cohpack("run " + scene.string() + " --resume " + part.string()).code == 2);
  CHECK(run_cohpack("run").code == 2);
}

namespace {

std::string json_string(const fs::path& summary, const std::string& key) {
  const std::string text = slurp(summary);
  const std::string quoted = "\"" + key + "\": \"";
  const std::size_t at = text.find(quoted);
  if (at == std::string::npos) return {};
  const std::size_t begin = at + quoted.size();
  return text.substr(begin, text.find('"', begin) - begin);
}

// The run id on scene.toml's first line.
std::string scene_run_id(const fs::path& out) {
  std::ifstream in(out / "scene.toml");
  std::string line;
  std::getline(in, line);
  const std::string prefix = "# run_id = \"";
  if (line.rfind(prefix, 0) != 0) return {};
  return line.substr(prefix.size(), line.find('"', prefix.size()) - prefix.size());
}

void check_same_run(const fs::path& a, const fs::path& whole) {
  for (const char* f : {"final_state.csv", "particles.pvd", "contacts.pvd", "timeseries.csv"}) {
    INFO(f);
    CHECK(slurp(a / f) == slurp(whole / f));
  }
}

}  // namespace

TEST_CASE("cli: a re-run killed in a finished run's folder is resumed, not taken as finished",
          "[cli][checkpoint]") {
  const fs::path d = temp_dir("rerun");
  const fs::path scene = write(d, "s.toml", settling_scene());
  const fs::path whole = d / "whole", out = d / "out";
  REQUIRE(run_cohpack("run " + scene.string() + " --out " + whole.string()).code == 0);
  REQUIRE(run_cohpack("run " + scene.string() + " --out " + out.string()).code == 0);
  const std::string first_id = scene_run_id(out);
  REQUIRE_FALSE(first_id.empty());
  CHECK(json_string(out / "summary.json", "run_id") == first_id);
  CHECK(slurp(out / "log.txt").find("run id " + first_id) != std::string::npos);

  // The re-run, killed after a periodic checkpoint: the earlier summary stays, outdated.
  REQUIRE(
      rerun_and_signal({"run", scene.string(), "--out", out.string(), "--checkpoint-every", "0.01"},
                       out, 20, SIGKILL) < 0);
  const std::string second_id = scene_run_id(out);
  CHECK(second_id != first_id);
  CHECK(json_string(out / "summary.json", "stop_reason") == "t_end");
  CHECK(json_string(out / "summary.json", "run_id") == first_id);
  const Result r = run_cohpack("run --resume " + out.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("resumed at step") != std::string::npos);
  CHECK(r.output.find("run id " + second_id) != std::string::npos);
  check_same_run(out, whole);
  CHECK(json_string(out / "summary.json", "run_id") == second_id);

  // Killed before its first checkpoint: nothing to resume, and it says why.
  REQUIRE(
      rerun_and_signal({"run", scene.string(), "--out", out.string(), "--checkpoint-every", "0"},
                       out, 20, SIGKILL) < 0);
  const Result none = run_cohpack("run --resume " + out.string());
  INFO(none.output);
  CHECK(none.code == 2);
  CHECK(none.output.find("stopped before its first checkpoint") != std::string::npos);
  CHECK(none.output.find("already finished") == std::string::npos);
}

TEST_CASE("cli: one run at a time in an output folder", "[cli][checkpoint]") {
  const fs::path d = temp_dir("lock");
  const fs::path scene = write(d, "s.toml", settling_scene());
  const fs::path out = d / "out";
  // A run twice as long as the reference, so it is surely still running when the others start.
  const pid_t first = start_cohpack({"run", scene.string(), "--out", out.string(), "--set",
                                     "run.t_end=0.1", "--checkpoint-every", "0.01"});
  wait_for_rows(out, 5);
  const std::string pid = std::to_string(first);
  const Result again = run_cohpack("run " + scene.string() + " --out " + out.string());
  INFO(again.output);
  CHECK(again.code == 4);
  CHECK(again.output.find(out.string() + " is in use by another cohpack run (pid " + pid + ",") !=
        std::string::npos);
  const Result resume = run_cohpack("run --resume " + out.string());
  INFO(resume.output);
  CHECK(resume.code == 4);
  CHECK(resume.output.find("(pid " + pid + ",") != std::string::npos);
  const Result forced = run_cohpack("run " + scene.string() + " --force --out " + out.string());
  CHECK(forced.code == 4);

  // The kernel drops the lock of a killed run: its resume takes the folder.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past a periodic checkpoint
  kill(first, SIGKILL);
  CHECK(wait_exit(first) == -SIGKILL);
  const Result after = run_cohpack("run --resume " + out.string() + " --checkpoint-every 0");
  INFO(after.output);
  CHECK(after.code == 0);
  CHECK(after.output.find("resumed at step") != std::string::npos);
  CHECK(slurp(out / "summary.json").find("\"t_end\"") != std::string::npos);
}

TEST_CASE("cli: resume refuses a folder whose files are not all of its checkpoint's run",
          "[cli][checkpoint]") {
  const fs::path d = temp_dir("splice");
  const fs::path scene = write(d, "s.toml", settling_scene());
  const fs::path whole = d / "whole", a = d / "a", b = d / "b";
  REQUIRE(run_cohpack("run " + scene.string() + " --out " + whole.string()).code == 0);
  REQUIRE(run_and_signal({"run", scene.string(), "--out", a.string()}, a, 20, SIGINT) == 130);
  // Another run (another bed) of the same name, stopped the same way.
  REQUIRE(run_and_signal({"run", scene.string(), "--out", b.string(), "--set", "run.seed=9",
                          "--set", "particles.count=30"},
                         b, 20, SIGINT) == 130);
  fs::copy(a, d / "a.good", fs::copy_options::recursive);
  const auto restore = [&] {
    fs::remove_all(a);
    fs::copy(d / "a.good", a, fs::copy_options::recursive);
  };
  const auto refused = [&](const std::string& what, const std::string& message) {
    INFO(what);
    // The refused resume did hold the folder (run.lock names it); it wrote nothing else.
    auto before = files_under(a);
    const Result r = run_cohpack("run --resume " + a.string());
    INFO(r.output);
    CHECK(r.code == 2);
    CHECK(r.output.find(message) != std::string::npos);
    auto after = files_under(a);
    before.erase("run.lock");
    after.erase("run.lock");
    CHECK(after == before);
    restore();
  };

  fs::copy_file(b / "checkpoint.bin", a / "checkpoint.bin", fs::copy_options::overwrite_existing);
  refused("another run's checkpoint",
          "checkpoint.bin is of run " + scene_run_id(b) + ", scene.toml of run " + scene_run_id(a));
  fs::copy_file(b / "scene.toml", a / "scene.toml", fs::copy_options::overwrite_existing);
  refused("another run's scene copy", "checkpoint.bin is of run " + scene_run_id(d / "a.good"));
  {
    const std::string series = slurp(a / "timeseries.csv");
    std::size_t cut = 0;
    for (int k = 0; k < 6; ++k) cut = series.find('\n', cut) + 1;
    write(a, "timeseries.csv", series.substr(0, cut));  // the header and 5 rows
  }
  refused("a shortened series", (a / "timeseries.csv").string() + ": rows through step 2000 only");
  fs::remove(a / "timeseries.csv");
  refused("no series", (a / "timeseries.csv").string() + ": missing");
  fs::remove_all(a / "frames");
  refused("no frames", (a / "frames" / "particles_000000.vtp").string() + ": missing");
  {
    const std::string copy = slurp(a / "scene.toml");
    write(a, "scene.toml", copy.substr(copy.find('\n') + 1));
  }
  refused("a scene copy without a run id", "no run id on its first line");
  fs::remove(a / "scene.toml");
  refused("no scene copy", (a / "scene.toml").string() + ": missing");

  // Untouched by the refusals, the folder resumes to the straight run's bytes.
  const Result r = run_cohpack("run --resume " + a.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  check_same_run(a, whole);
}

TEST_CASE("cli: SIGHUP and a closed standard output stop a run as Ctrl-C does",
          "[cli][checkpoint]") {
  const fs::path d = temp_dir("hup");
  const fs::path scene = write(d, "s.toml", settling_scene());
  // Started as nohup does, SIGHUP is ignored: the run goes on to t_end (the reference).
  const fs::path whole = d / "whole";
  REQUIRE(run_and_signal({"run", scene.string(), "--out", whole.string()}, whole, 20, SIGHUP,
                         /*ignore_sighup=*/true) == 0);
  REQUIRE(slurp(whole / "summary.json").find("\"segments\": 1") != std::string::npos);
  REQUIRE(json_string(whole / "summary.json", "stop_reason") == "t_end");

  const fs::path hup = d / "hup";
  REQUIRE(run_and_signal({"run", scene.string(), "--out", hup.string()}, hup, 20, SIGHUP) == 130);
  CHECK(fs::exists(hup / "checkpoint.bin"));
  CHECK(json_string(hup / "summary.json", "stop_reason") == "interrupted");
  CHECK(json_string(hup / "summary.json", "stop_message").find("SIGHUP") != std::string::npos);

  // `cohpack run ... | true`: the first line finds the pipe closed.
  const fs::path pipe = d / "pipe";
  const pid_t pid =
      start_cohpack({"run", scene.string(), "--out", pipe.string()}, ChildOutput::ClosedPipe);
  CHECK(wait_exit(pid) == 130);
  CHECK(fs::exists(pipe / "checkpoint.bin"));
  CHECK(json_string(pipe / "summary.json", "stop_message") ==
        "interrupted by SIGPIPE (standard output was closed)");
  // The lines stdout lost are in the log.
  CHECK(slurp(pipe / "log.txt").find("resume with: cohpack run --resume") != std::string::npos);

  for (const fs::path& out : {hup, pipe}) {
    INFO(out);
    const Result r = run_cohpack("run --resume " + out.string());
    INFO(r.output);
    REQUIRE(r.code == 0);
    check_same_run(out, whole);
  }

  // Other commands just stop printing: `check ... | true` exits 0 (it was 141, killed).
  const pid_t check = start_cohpack({"check", scene.string()}, ChildOutput::ClosedPipe);
  CHECK(wait_exit(check) == 0);
}
