// `cohpack sweep`: skips finished runs, resumes interrupted ones, runs the rest; its Slurm script.
#include <signal.h>

#include <regex>
#include <set>

#include "campaign/sweep.hpp"
#include "tests/cli_helpers.hpp"

using namespace cohpack::test;

namespace {

// Starts ARGV (argv[0] a path) in a process group of its own, with `env` ("NAME=value") added to
// the environment and stdout + stderr appended to `log`.
pid_t start(const std::vector<std::string>& argv, const std::vector<std::string>& env,
            const fs::path& log) {
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    setpgid(0, 0);
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    dup2(fd, 1);
    dup2(fd, 2);
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  setpgid(pid, pid);  // as the child does: whichever runs first, the group exists for kill(-pid)
  return pid;
}

// Waits (up to 120 s) until `file` has more than `n` lines.
void wait_lines(const fs::path& file, std::size_t n) {
  const auto t0 = std::chrono::steady_clock::now();
  while (lines(file) <= n && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  REQUIRE(lines(file) > n);
}

// The exit code of `pid`, -signal when a signal killed it.
int exit_code(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::string scene(const std::string& name, int seed, double t_end) {
  return R"([run]
name = ")" +
         name + R"("
dt = 2e-7
t_end = )" +
         std::to_string(t_end) +
         R"(
seed = )" +
         std::to_string(seed) +
         R"(
settle_check_every = 500

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 40
distribution = "mono"
radius = 75e-6

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = "hooke"
cohesion = "sjkr"
cohesion_energy_density = 0.28
rolling = "cdt"

[output]
every = 0.01
snapshots = false
plots = false
)";
}

}  // namespace

TEST_CASE("cli: sweep skips finished runs, resumes interrupted ones, runs new ones",
          "[cli][sweep]") {
  const fs::path d = temp_dir("sweep");
  fs::create_directories(d / "scenes");
  write(d / "scenes", "a.toml", scene("sw-a", 1, 0.01));
  write(d / "scenes", "b.toml", scene("sw-b", 2, 0.06));
  write(d / "scenes", "c.toml", scene("sw-c", 3, 0.01));
  write(d / "scenes", "notes.txt", "not a scene");
  const fs::path runs = d / "runs";
  // The reference for b, uninterrupted.
  REQUIRE(
      run_cohpack("run " + (d / "scenes" / "b.toml").string() + " --out " + (d / "ref-b").string())
          .code == 0);
  // a finished before the sweep; b interrupted; c never started.
  REQUIRE(run_cohpack("sweep " + (d / "scenes" / "a.toml").string() + " --runs " + runs.string())
              .code == 0);
  const std::string summary_a = slurp(runs / "sw-a" / "summary.json");
  REQUIRE(
      run_and_signal({"run", (d / "scenes" / "b.toml").string(), "--out", (runs / "sw-b").string()},
                     runs / "sw-b", 20, SIGINT) == 130);

  const Result r =
      run_cohpack("sweep " + (d / "scenes").string() + " --jobs 2 --runs " + runs.string());
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(r.output.find("3 scenes: 1 finished, 2 to run (1 resumed") != std::string::npos);
  CHECK(r.output.find("start sw-a") == std::string::npos);
  CHECK(slurp(runs / "sw-a" / "summary.json") == summary_a);
  CHECK(slurp(runs / "sw-b" / "console.txt").find("resumed at step") != std::string::npos);
  CHECK(slurp(runs / "sw-b" / "final_state.csv") == slurp(d / "ref-b" / "final_state.csv"));
  CHECK(slurp(runs / "sw-c" / "summary.json").find("\"t_end\"") != std::string::npos);
  CHECK(r.output.find("3/3 finished (2 now)") != std::string::npos);

  // Nothing left to do; two scenes that would share a folder are refused before anything runs.
  CHECK(run_cohpack("sweep " + (d / "scenes").string() + " --runs " + runs.string()).code == 0);
  fs::create_directories(d / "dup");
  write(d / "dup", "x.toml", scene("same", 1, 0.01));
  write(d / "dup", "y.toml", scene("same", 2, 0.01));
  const Result dup = run_cohpack("sweep " + (d / "dup").string());
  CHECK(dup.code == 2);
  CHECK(dup.output.find("run.name = \"same\"") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "dup" / "out"));
  CHECK(run_cohpack("sweep " + (d / "nowhere").string()).code == 2);
}

TEST_CASE("cli: sweep --slurm writes valid bash naming every scene once", "[cli][sweep]") {
  const fs::path d = temp_dir("slurm");
  const fs::path scenes = fs::path(COHPACK_SOURCE_DIR) / "scenes" / "paper";
  const Result r = run_cohpack("sweep " + scenes.string() + " --slurm " + (d / "job.sh").string() +
                               " --threads-per-job 2");
  INFO(r.output);
  REQUIRE(r.code == 0);
  CHECK(run_cohpack("--version").code == 0);
  REQUIRE(std::system(("bash -n " + (d / "job.sh").string()).c_str()) == 0);
  const std::string text = slurp(d / "job.sh");
  std::multiset<std::string> named;
  const std::regex line("\\n  '([^']+\\.toml)'");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator();
       ++it)
    named.insert((*it)[1]);
  std::set<std::string> expected;
  for (const auto& e : fs::directory_iterator(scenes))
    if (e.path().extension() == ".toml") expected.insert(fs::absolute(e.path()).string());
  REQUIRE(expected.size() == 60);
  CHECK(named.size() == 60);
  CHECK(std::set<std::string>(named.begin(), named.end()) == expected);
  CHECK(text.find("#SBATCH --array=0-59\n") != std::string::npos);
  CHECK(text.find("#SBATCH --cpus-per-task=2\n") != std::string::npos);
  CHECK(text.find("--requeue") != std::string::npos);
  // A requeued task appends to its log: a real Slurm truncates it otherwise.
  CHECK(text.find("#SBATCH --open-mode=append\n") != std::string::npos);
}

TEST_CASE("cli: a signal to a sweep's whole process group, repeated, lets its run finish writing",
          "[cli][sweep]") {
  // A terminal's Ctrl-C, and Slurm's SIGTERM to a job, reach the sweep and its runs at once, and
  // then the sweep forwards it: that second signal must not kill a run between its checkpoint
  // and its summary (a real Slurm showed it did). Signalled every 0.1 ms until the sweep exits.
  const fs::path d = temp_dir("sweep_group_signal");
  const fs::path file = write(d, "g.toml", scene("grp", 2, 0.06));
  const fs::path run = d / "runs" / "grp";
  const pid_t pid = start({COHPACK_BINARY, "sweep", file.string(), "--runs", (d / "runs").string()},
                          {}, d / "sweep.txt");
  wait_lines(run / "timeseries.csv", 21);
  int status = 0, signals = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (waitpid(pid, &status, WNOHANG) == 0 &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    kill(-pid, SIGINT);
    ++signals;
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
  INFO(slurp(d / "sweep.txt") << slurp(run / "console.txt") << signals << " signals");
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  CHECK(slurp(run / "console.txt").find("stopped: interrupted") != std::string::npos);
  CHECK(slurp(run / "summary.json").find("\"stop_reason\": \"interrupted\"") != std::string::npos);
  CHECK(fs::exists(run / "final_state.csv"));
  CHECK(cohpack::sweep::run_state(run) == cohpack::sweep::RunState::Resumable);
}

TEST_CASE("cli: the Slurm task's traps: SIGTERM checkpoints and ends it, SIGUSR1 also requeues it",
          "[cli][sweep]") {
  // The script run by bash as Slurm would (its variables set, `scontrol` a stand-in that notes
  // its arguments), signalled on its shell only, as `--signal=B:` and `scancel --batch` do.
  // SIGTERM (scancel, preemption) must not requeue, or scancel would be undone; SIGUSR1 (the
  // time limit near) must. The twice-stopped run must end as an uninterrupted one does.
  const fs::path d = temp_dir("slurm_traps");
  const fs::path file = write(d, "t.toml", scene("trap", 4, 0.06));
  REQUIRE(run_cohpack("run " + file.string() + " --threads 1 --out " + (d / "ref").string()).code ==
          0);
  fs::create_directories(d / "bin");
  write(d / "bin", "scontrol", "#!/bin/sh\necho \"$@\" >> " + (d / "scontrol.txt").string() + "\n");
  fs::permissions(d / "bin" / "scontrol", fs::perms::owner_all);
  REQUIRE(run_cohpack("sweep " + file.string() + " --runs " + (d / "runs").string() + " --slurm " +
                      (d / "job.sh").string())
              .code == 0);
  const fs::path run = d / "runs" / "trap";
  const std::vector<std::string> env{"PATH=" + (d / "bin").string() + ":/usr/bin:/bin",
                                     "SLURM_ARRAY_JOB_ID=7", "SLURM_ARRAY_TASK_ID=0",
                                     "SLURM_CPUS_PER_TASK=1"};
  const auto attempt = [&](int sig) {
    const std::size_t rows = lines(run / "timeseries.csv");
    const pid_t pid = start({"/bin/bash", (d / "job.sh").string()}, env, d / "task.log");
    if (sig == 0) return exit_code(pid);
    wait_lines(run / "timeseries.csv", rows + 20);
    kill(pid, sig);
    return exit_code(pid);
  };

  CHECK(attempt(SIGTERM) == 130);
  INFO(slurp(d / "task.log"));
  CHECK_FALSE(fs::exists(d / "scontrol.txt"));
  CHECK(cohpack::sweep::run_state(run) == cohpack::sweep::RunState::Resumable);
  CHECK(attempt(SIGUSR1) == 130);
  CHECK(slurp(d / "scontrol.txt") == "requeue 7_0\n");
  CHECK(cohpack::sweep::run_state(run) == cohpack::sweep::RunState::Resumable);
  CHECK(attempt(0) == 0);
  const std::string log = slurp(run / "log.txt");
  std::size_t resumes = 0;
  for (std::size_t at = log.find("resumed at step"); at != std::string::npos;
       at = log.find("resumed at step", at + 1))
    ++resumes;
  CHECK(resumes == 2);
  CHECK(slurp(run / "final_state.csv") == slurp(d / "ref" / "final_state.csv"));
}

TEST_CASE("cli: sweep --set changes every scene's runs, and its Slurm tasks'", "[cli][sweep]") {
  const fs::path d = temp_dir("sweep_set");
  fs::create_directories(d / "scenes");
  write(d / "scenes", "a.toml", scene("set-a", 1, 0.01));
  write(d / "scenes", "b.toml", scene("set-b", 2, 0.01));
  const fs::path runs = d / "runs";
  const Result r = run_cohpack("sweep " + (d / "scenes").string() + " --jobs 2 --runs " +
                               runs.string() + " --set output.every=5e-3 --set run.t_end=0.015");
  INFO(r.output);
  REQUIRE(r.code == 0);
  for (const char* name : {"set-a", "set-b"}) {
    INFO(name);
    const std::string resolved = slurp(runs / name / "scene.toml");
    CHECK(resolved.find("every = 0.005") != std::string::npos);
    CHECK(resolved.find("t_end = 0.015") != std::string::npos);
    // Frames at 0, 5e-3, 1e-2 and the final one at 1.5e-2.
    const std::string pvd = slurp(runs / name / "particles.pvd");
    CHECK(std::count(pvd.begin(), pvd.end(), '\n') == 5 + 4);
  }
  // A bad override is refused before anything runs, naming the key.
  const Result bad = run_cohpack("sweep " + (d / "scenes").string() + " --runs " +
                                 (d / "runs2").string() + " --set output.every=-1");
  CHECK(bad.code == 2);
  CHECK(bad.output.find("output.every") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "runs2"));
  // The Slurm tasks get the same overrides.
  REQUIRE(run_cohpack("sweep " + (d / "scenes").string() + " --slurm " + (d / "job.sh").string() +
                      " --set output.every=5e-3")
              .code == 0);
  CHECK(slurp(d / "job.sh").find("args+=(--set 'output.every=5e-3')") != std::string::npos);
  REQUIRE(std::system(("bash -n " + (d / "job.sh").string()).c_str()) == 0);
}

TEST_CASE("cli: sweep reruns or resumes a finished run's folder whose re-run stopped early",
          "[cli][sweep]") {
  const fs::path d = temp_dir("sweep_rerun");
  fs::create_directories(d / "scenes");
  const fs::path r = write(d / "scenes", "r.toml", scene("sw-r", 5, 0.06));
  const fs::path s = write(d / "scenes", "s.toml", scene("sw-s", 6, 0.06));
  const fs::path runs = d / "runs";
  REQUIRE(
      run_cohpack("sweep " + (d / "scenes").string() + " --jobs 2 --runs " + runs.string()).code ==
      0);
  // Re-runs killed: sw-r before its first checkpoint, sw-s after one. Each leaves the earlier
  // run's summary.json ("t_end") beside its own scene.toml.
  REQUIRE(rerun_and_signal(
              {"run", r.string(), "--out", (runs / "sw-r").string(), "--checkpoint-every", "0"},
              runs / "sw-r", 20, SIGKILL) < 0);
  REQUIRE(rerun_and_signal(
              {"run", s.string(), "--out", (runs / "sw-s").string(), "--checkpoint-every", "0.01"},
              runs / "sw-s", 20, SIGKILL) < 0);
  for (const char* name : {"sw-r", "sw-s"})
    REQUIRE(slurp(runs / name / "summary.json").find("\"t_end\"") != std::string::npos);

  const Result again =
      run_cohpack("sweep " + (d / "scenes").string() + " --jobs 2 --runs " + runs.string());
  INFO(again.output);
  CHECK(again.code == 0);
  CHECK(again.output.find("2 scenes: 0 finished, 2 to run (1 resumed") != std::string::npos);
  CHECK(again.output.find("2/2 finished (2 now)") != std::string::npos);
  CHECK(slurp(runs / "sw-s" / "console.txt").find("resumed at step") != std::string::npos);
  for (const char* name : {"sw-r", "sw-s"}) {
    INFO(name);
    const Result done = run_cohpack("run --resume " + (runs / name).string());
    CHECK(done.code == 0);
    CHECK(done.output.find("already finished") != std::string::npos);
  }
}
