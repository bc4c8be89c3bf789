#pragma once
// `cohpack sweep`: a campaign of scenes run as separate `cohpack run` processes, N at a time.
// Finished runs are skipped, interrupted ones resumed from their checkpoints, so the same
// command continues a campaign after any stop. Also writes the Slurm job-array equivalent.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

namespace cohpack::sweep {

enum class RunState {
  New,        // no output yet (or a start killed before its first checkpoint): run from scratch
  Resumable,  // a checkpoint and no finished summary: continue with run --resume
  Finished,   // summary.json of the folder's current run (sim/run_folder.hpp) says t_end or settled
  Failed,     // it says failed (numerical guard): left for the user to inspect
};
const char* to_string(RunState s);

struct Job {
  std::filesystem::path scene_file;  // absolute
  std::string name;                  // run.name
  std::filesystem::path out;         // the run's output folder
  double t_end = 0;                  // [s]
  RunState state = RunState::New;
  std::vector<std::string> overrides;  // --set of every new run ("section.key=value")
};

// The jobs of the inputs (scene_files() of sim/scene.hpp): each scene loaded (SceneError when bad,
// before anything runs), its output folder runs_root/<run.name> (runs_root empty: the scene's own
// output folder), and state. `overrides` (--set) apply to every scene, as `run --set` does, and
// are passed to each new run (a resumed run keeps the scene it saved). Two scenes writing to
// the same folder are an InputError.
std::vector<Job> plan(const std::vector<std::filesystem::path>& inputs,
                      const std::filesystem::path& runs_root,
                      const std::vector<std::string>& overrides = {});

// The state of a run folder, from its summary.json and checkpoint.bin.
RunState run_state(const std::filesystem::path& out);

// Fraction of t_end simulated so far, from the last row of OUT/timeseries.csv (1 when finished).
double progress(const Job& job);

struct Options {
  std::filesystem::path binary;            // the cohpack executable
  int jobs = 1;                            // runs at a time
  int threads_per_job = 1;                 // --threads of each run
  double report_every = 30;                // wall seconds between progress lines
  std::atomic<bool>* interrupt = nullptr;  // set by a signal: forward SIGINT, wait, stop
};

struct Outcome {
  int finished = 0, failed = 0, interrupted = 0, skipped = 0;  // skipped: finished before
};

// Runs every unfinished job (child stdout/stderr appended to OUT/console.txt); prints start,
// end and periodic progress lines with an ETA to `log`.
Outcome run(std::vector<Job> jobs, const Options& options, std::ostream& log);

// A Slurm job-array script: one array task per job (index = position in `jobs`), each
// `cohpack sweep SCENE --jobs 1 --threads-per-job T`, which resumes from the checkpoint when
// the task is requeued or resubmitted. SIGUSR1, 120 s before the time limit, makes the run
// checkpoint and the task requeue itself; SIGTERM (scancel, scontrol requeue, preemption) makes
// the run checkpoint and the task end, leaving the requeue to Slurm.
std::string slurm_script(const std::vector<Job>& jobs, const std::filesystem::path& binary,
                         const std::filesystem::path& workdir,
                         const std::filesystem::path& runs_root, int threads_per_task,
                         const std::string& time_limit);

}  // namespace cohpack::sweep
