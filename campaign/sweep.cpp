#include "campaign/sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "sim/convert.hpp"
#include "sim/fileio.hpp"
#include "sim/run.hpp"
#include "sim/run_folder.hpp"
#include "sim/scene.hpp"

namespace cohpack::sweep {

namespace fs = std::filesystem;

const char* to_string(RunState s) {
  switch (s) {
    case RunState::New:
      return "new";
    case RunState::Resumable:
      return "resumable";
    case RunState::Finished:
      return "finished";
    case RunState::Failed:
      return "failed";
  }
  return "?";
}

RunState run_state(const fs::path& out) {
  // Only the summary of the run scene.toml names counts: a re-run that stopped early leaves the
  // earlier run's summary behind. A summary cut by a crash counts as none.
  const FolderState folder = read_folder_state(out);
  if (folder.finished()) return RunState::Finished;
  if (folder.summary_is_current() && *folder.stop_reason == to_string(StopReason::Failed))
    return RunState::Failed;
  return fs::exists(out / "checkpoint.bin") ? RunState::Resumable : RunState::New;
}

std::vector<Job> plan(const std::vector<fs::path>& inputs, const fs::path& runs_root,
                      const std::vector<std::string>& overrides) {
  std::vector<Job> jobs;
  std::map<fs::path, fs::path> used;  // output folder -> scene
  for (const fs::path& file : scene_files(inputs)) {
    const Scene scene = load_scene(file, overrides);
    Job j;
    j.overrides = overrides;
    j.scene_file = fs::absolute(file);
    j.name = scene.run.name;
    j.out = runs_root.empty() ? output_dir(scene, "") : runs_root / scene.run.name;
    j.t_end = scene.run.t_end;
    const fs::path key = fs::absolute(j.out).lexically_normal();
    if (const auto it = used.find(key); it != used.end())
      throw InputError(file.string() + ": run.name = \"" + j.name + "\" writes to " +
                       j.out.string() + ", as " + it->second.string() +
                       " does: expected a run.name of its own");
    used[key] = file;
    j.state = run_state(j.out);
    jobs.push_back(std::move(j));
  }
  return jobs;
}

double progress(const Job& job) {
  if (run_state(job.out) == RunState::Finished) return 1.0;
  std::error_code ec;  // a FIFO or device there would block the read: no progress known
  if (!fs::is_regular_file(job.out / "timeseries.csv", ec)) return 0.0;
  std::ifstream in(job.out / "timeseries.csv", std::ios::binary);
  if (!in || job.t_end <= 0) return 0.0;
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  const std::streamoff from = std::max<std::streamoff>(0, size - 4096);
  in.seekg(from);
  std::string tail((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The last complete row: the text between the last two newlines.
  const std::size_t end = tail.rfind('\n');
  if (end == std::string::npos || end == 0) return 0.0;
  const std::size_t begin = tail.rfind('\n', end - 1);
  const std::string row = tail.substr(begin == std::string::npos ? 0 : begin + 1, end);
  double t = 0;
  if (std::sscanf(row.c_str(), "%lf,", &t) != 1) return 0.0;
  return std::clamp(t / job.t_end, 0.0, 1.0);
}

namespace {

std::string hms(double seconds) {
  if (!(seconds >= 0 && seconds < 1e9)) return "--:--:--";
  const long s = long(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

struct Child {
  pid_t pid;
  std::size_t job;
};

pid_t spawn(const Job& job, const Options& opt) {
  std::vector<std::string> args{opt.binary.string(), "run"};
  if (job.state == RunState::Resumable) {
    args.insert(args.end(), {"--resume", job.out.string()});
  } else {
    args.insert(args.end(), {job.scene_file.string(), "--out", job.out.string()});
    for (const std::string& o : job.overrides) args.insert(args.end(), {"--set", o});
  }
  args.insert(args.end(), {"--threads", std::to_string(opt.threads_per_job)});
  ensure_directory(job.out);
  const fs::path console = job.out / "console.txt";
  const int fd = ::open(console.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd < 0) throw OutputError("cannot write " + console.string());
  const pid_t pid = fork();
  if (pid < 0) {
    ::close(fd);
    throw OutputError("sweep: cannot start a run for " + job.scene_file.string());
  }
  if (pid == 0) {
    dup2(fd, 1);
    dup2(fd, 2);
    ::close(fd);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    std::perror("sweep: exec");
    _exit(127);
  }
  ::close(fd);
  return pid;
}

std::string last_lines(const fs::path& file, std::size_t n) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::string out;
  for (std::size_t k = lines.size() > n ? lines.size() - n : 0; k < lines.size(); ++k)
    out += "    " + lines[k] + "\n";
  return out;
}

}  // namespace

Outcome run(std::vector<Job> jobs, const Options& opt, std::ostream& log) {
  using clock = std::chrono::steady_clock;
  Outcome res;
  std::vector<std::size_t> todo;
  for (std::size_t k = 0; k < jobs.size(); ++k) {
    if (jobs[k].state == RunState::Finished) {
      ++res.skipped;
    } else if (jobs[k].state == RunState::Failed) {
      ++res.failed;
      log << "sweep: " << jobs[k].name << " failed in an earlier run (see " << jobs[k].out.string()
          << "/log.txt); not rerun\n";
    } else {
      todo.push_back(k);
    }
  }
  log << "sweep: " << jobs.size() << " scenes: " << res.skipped << " finished, " << todo.size()
      << " to run (";
  const auto resumable = std::count_if(todo.begin(), todo.end(), [&](std::size_t k) {
    return jobs[k].state == RunState::Resumable;
  });
  log << resumable << " resumed from checkpoints), " << res.failed << " failed; " << opt.jobs
      << " at a time x " << opt.threads_per_job << " threads" << std::endl;

  // Work in simulated seconds: the ETA assumes the remaining runs go to t_end (settling stops
  // them earlier, so it is an upper bound).
  double total = 0, done_at_start = 0;
  for (const Job& j : jobs)
    if (j.state != RunState::Failed) {
      total += j.t_end;
      done_at_start += progress(j) * j.t_end;
    }
  const auto t0 = clock::now();
  auto last_report = t0;
  std::vector<Child> running;
  std::size_t next = 0;
  bool stopping = false;
  int forwarded = 0;
  while (next < todo.size() || !running.empty()) {
    if (opt.interrupt && opt.interrupt->load() && !stopping) {
      stopping = true;
      log << "sweep: interrupted: stopping " << running.size()
          << " runs at their next step (they checkpoint)" << std::endl;
    }
    if (stopping && forwarded < int(running.size())) {
      for (const Child& c : running) kill(c.pid, SIGINT);
      forwarded = int(running.size());
    }
    while (!stopping && running.size() < std::size_t(std::max(1, opt.jobs)) && next < todo.size()) {
      const std::size_t k = todo[next++];
      log << "sweep: start " << jobs[k].name << " ("
          << (jobs[k].state == RunState::Resumable ? "resume" : "new") << ") -> "
          << jobs[k].out.string() << std::endl;
      running.push_back({spawn(jobs[k], opt), k});
    }
    if (stopping && next < todo.size()) next = todo.size();

    int status = 0;
    const pid_t pid = waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      const auto it = std::find_if(running.begin(), running.end(),
                                   [pid](const Child& c) { return c.pid == pid; });
      if (it != running.end()) {
        const Job& j = jobs[it->job];
        const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        if (code == 0) {
          ++res.finished;
          log << "sweep: done  " << j.name << std::endl;
        } else if (code == 130) {
          ++res.interrupted;
          log << "sweep: interrupted " << j.name << " (resumable)" << std::endl;
        } else {
          ++res.failed;
          log << "sweep: FAILED " << j.name << " (exit " << code << "), last lines of "
              << (j.out / "console.txt").string() << ":\n"
              << last_lines(j.out / "console.txt", 4) << std::flush;
        }
        running.erase(it);
        forwarded = std::min(forwarded, int(running.size()));
      }
      continue;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const auto now = clock::now();
    if (std::chrono::duration<double>(now - last_report).count() >= opt.report_every) {
      last_report = now;
      double done = 0;
      for (const Job& j : jobs)
        if (j.state != RunState::Failed) done += progress(j) * j.t_end;
      const double elapsed = std::chrono::duration<double>(now - t0).count();
      const double rate = (done - done_at_start) / elapsed;
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "sweep: %d/%zu finished, %zu running, %d failed; %.1f%% of the simulated "
                    "time; elapsed %s, ETA <= %s",
                    res.skipped + res.finished, jobs.size(), running.size(), res.failed,
                    100.0 * done / std::max(total, 1e-300), hms(elapsed).c_str(),
                    hms(rate > 0 ? (total - done) / rate : -1).c_str());
      log << buf;
      for (const Child& c : running)
        log << (c.job == running.front().job ? "  [" : ", ") << jobs[c.job].name << " "
            << clamp_index(100 * progress(jobs[c.job]), 101) << "%";
      log << (running.empty() ? "" : "]") << std::endl;
    }
  }
  return res;
}

std::string slurm_script(const std::vector<Job>& jobs, const fs::path& binary,
                         const fs::path& workdir, const fs::path& runs_root, int threads,
                         const std::string& time_limit) {
  const auto quote = [](const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  std::ostringstream s;
  s << "#!/usr/bin/env bash\n"
    << "# Slurm job array for " << jobs.size()
    << " cohpack scenes, one array task per scene. Written by `cohpack sweep --slurm`.\n"
    << "# Submit: sbatch THIS_FILE. 120 s before the time limit (SIGUSR1) a task checkpoints\n"
    << "# and requeues itself; one stopped by Slurm (SIGTERM: scontrol requeue, preemption,\n"
    << "# scancel) checkpoints and ends, and Slurm requeues it or not. A requeued or resubmitted\n"
    << "# task resumes from its checkpoint, a finished one exits at once.\n"
    << "#SBATCH --job-name=cohpack\n"
    << "#SBATCH --array=0-" << (jobs.empty() ? 0 : jobs.size() - 1) << "\n"
    << "#SBATCH --cpus-per-task=" << threads << "\n"
    << "#SBATCH --time=" << time_limit << "\n"
    << "#SBATCH --requeue\n"
    // USR1, not TERM: TERM also comes from scancel, which a self-requeue would undo.
    << "#SBATCH --signal=B:USR1@120\n"
    << "#SBATCH --output=cohpack-%A_%a.log\n"
    // Slurm truncates the log of a requeued task otherwise: the first attempt's lines would go.
    << "#SBATCH --open-mode=append\n"
    << "set -u\n"
    << "cd " << quote(workdir.string()) << " || exit 1\n"
    << "COHPACK=${COHPACK:-" << quote(binary.string()) << "}\n"
    << "export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-" << threads << "}\n"
    << "export OMP_WAIT_POLICY=passive\n"
    << "SCENES=(\n";
  for (const Job& j : jobs) s << "  " << quote(j.scene_file.string()) << "\n";
  s << ")\n"
    << "scene=${SCENES[${SLURM_ARRAY_TASK_ID:?run this script with sbatch}]}\n"
    << "args=(sweep \"$scene\" --jobs 1 --threads-per-job \"$OMP_NUM_THREADS\")\n";
  if (!runs_root.empty()) s << "args+=(--runs " << quote(runs_root.string()) << ")\n";
  if (!jobs.empty())
    for (const std::string& o : jobs.front().overrides) s << "args+=(--set " << quote(o) << ")\n";
  s << "\"$COHPACK\" \"${args[@]}\" &\n"
    << "child=$!\n"
    << "task=\"${SLURM_ARRAY_JOB_ID:-}_${SLURM_ARRAY_TASK_ID}\"\n"
    << "trap 'echo \"cohpack-slurm: time limit near: checkpointing and requeueing $task\"; "
       "kill -TERM \"$child\"; wait \"$child\"; code=$?; scontrol requeue \"$task\"; exit $code' "
       "USR1\n"
    << "trap 'echo \"cohpack-slurm: SIGTERM: checkpointing $task\"; kill -TERM \"$child\"; "
       "wait \"$child\"; exit $?' TERM\n"
    << "wait \"$child\"\n";
  return s.str();
}

}  // namespace cohpack::sweep
