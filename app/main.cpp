// cohpack command line: parses arguments, calls sim/ (and viz/), maps errors to exit codes.
//   0 success; 2 bad input; 3 numerical failure; 4 output cannot be written; 130 interrupted.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <tuple>

#include <toml++/toml.h>
#include <CLI/CLI.hpp>

#include "campaign/report.hpp"
#include "campaign/sweep.hpp"
#include "sim/analysis.hpp"
#include "sim/check.hpp"
#include "sim/checkpoint.hpp"
#include "sim/fileio.hpp"
#include "sim/input_file.hpp"
#include "sim/memory.hpp"
#include "sim/run.hpp"
#include "sim/run_folder.hpp"
#include "sim/state_io.hpp"
#include "viz/movie.hpp"
#include "viz/report_figures.hpp"
#include "viz/viz.hpp"
#include "voronoi/voronoi.hpp"

namespace {

using namespace cohpack;

enum ExitCode : int { kOk = 0, kBadInput = 2, kNumerical = 3, kOutput = 4, kInterrupted = 130 };

std::atomic<bool> g_interrupt{false};
std::atomic<int> g_signal{0};  // the signal that raised g_interrupt
extern "C" void on_signal(int sig) {
  g_signal.store(sig);
  g_interrupt.store(true);
}

// An option's value must be a finite number above `min` (or at least `min` when `inclusive`):
// CLI11's PositiveNumber lets NaN through (every comparison with it is false) and names DBL_MAX.
CLI::Validator finite_number(double min, bool inclusive, const std::string& expected) {
  return CLI::Validator(
      [=](std::string& text) {
        std::istringstream in(text);
        double v = std::numeric_limits<double>::quiet_NaN();
        const bool number = static_cast<bool>(in >> v) && (in >> std::ws).eof();
        const bool ok = number && std::isfinite(v) && (inclusive ? v >= min : v > min);
        return ok ? std::string() : "'" + text + "': expected " + expected;
      },
      expected);
}

CLI::Validator positive_finite(const std::string& expected) {
  return finite_number(0, false, expected);
}

// The signals that stop a command (exit 130) instead of killing it: Ctrl-C, Ctrl-\, kill, a
// hung-up terminal, the user signals (Slurm's --signal), an alarm and the CPU time limit. Only
// SIGKILL and the signals of a crash end cohpack otherwise.
constexpr int kStopSignals[] = {SIGINT,  SIGTERM, SIGHUP,  SIGQUIT,
                                SIGUSR1, SIGUSR2, SIGALRM, SIGXCPU};

// Until a command takes them over (StopSignals), a stop signal ends it at once with exit 130,
// after removing the temporaries of the files being written (sim/fileio.hpp): each output keeps
// its previous content, as a failed write leaves it.
extern "C" void quit_on_signal(int) {
  remove_temporaries_in_progress();
  _exit(kInterrupted);
}

// From main's start: every stop signal quits (a SIGHUP ignored when cohpack started, nohup,
// stays ignored), and a closed standard output makes writes to it fail (EPIPE) rather than kill
// (`cohpack check ... | head -1`); a run or sweep stops cleanly on it instead (StopSignals).
void quit_on_stop_signals() {
  for (const int sig : kStopSignals)
    if (std::signal(sig, quit_on_signal) == SIG_IGN && sig == SIGHUP) std::signal(sig, SIG_IGN);
  std::signal(SIGPIPE, SIG_IGN);
}

// From its construction to the process's exit, the stop signals stop a run, a sweep or a movie
// cleanly (a checkpoint, the outputs, exit 130): they raise g_interrupt, and so does a closed
// standard output (SIGPIPE: `cohpack run ... | head -1` stops the run rather than letting it run
// on unread). A SIGHUP ignored when cohpack started stays ignored. They are never restored: a
// signal between the outputs and the exit (the sweep forwards the Ctrl-C its runs got too; Slurm
// signals every process of a job) must not kill a finished command.
class StopSignals {
 public:
  StopSignals() {
    for (const int sig : kStopSignals)
      if (std::signal(sig, on_signal) == SIG_IGN && sig == SIGHUP) std::signal(sig, SIG_IGN);
    std::signal(SIGPIPE, on_signal);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
};

// How a run stopped by g_interrupt was stopped, for its summary and last line.
std::string interrupted_by(int sig) {
  switch (sig) {
    case SIGINT:
      return "interrupted by SIGINT (Ctrl-C)";
    case SIGTERM:
      return "interrupted by SIGTERM";
    case SIGHUP:
      return "interrupted by SIGHUP (the terminal hung up)";
    case SIGPIPE:
      return "interrupted by SIGPIPE (standard output was closed)";
    case SIGQUIT:
      return "interrupted by SIGQUIT";
    case SIGUSR1:
      return "interrupted by SIGUSR1";
    case SIGUSR2:
      return "interrupted by SIGUSR2";
    case SIGALRM:
      return "interrupted by SIGALRM";
    case SIGXCPU:
      return "interrupted by SIGXCPU (the CPU time limit)";
    default:
      return "interrupted by a signal";
  }
}

std::string hms(double seconds) {
  if (!(seconds < 1e9)) return "--:--:--";
  const long s = long(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

// A movie's progress on standard error: a bar redrawn in place on a terminal, else a line every
// 2 s and at the end; with the frames done, the time so far and the ETA.
viz::MovieProgress movie_progress_bar() {
  const bool tty = isatty(STDERR_FILENO) == 1;
  auto last = std::make_shared<double>(-1e9);
  return [tty, last](std::size_t done, std::size_t total, double seconds) {
    if (!tty && done < total && seconds - *last < 2) return;
    *last = seconds;
    constexpr std::size_t kWidth = 30;
    const std::size_t filled = total > 0 ? kWidth * done / total : kWidth;
    const double eta = done > 0 ? seconds * double(total - done) / double(done) : 1e300;
    char buf[200];
    std::snprintf(buf, sizeof buf, "movie [%s%s] %zu/%zu frames  %s  ETA %s",
                  std::string(filled, '#').c_str(), std::string(kWidth - filled, '-').c_str(), done,
                  total, hms(seconds).c_str(), hms(eta).c_str());
    std::cerr << (tty ? "\r" : "") << buf << (tty && done < total ? "" : "\n") << std::flush;
  };
}

std::string movie_line(const viz::MovieResult& m, int fps) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "movie: %s (%zu frames at %d fps, %.2f MB) in %.1f s",
                m.file.string().c_str(), m.frames, fps, double(m.bytes) / 1e6, m.seconds);
  return buf;
}

// Prints progress and keeps the same lines in OUT/log.txt. Once standard output fails (EPIPE
// from a closed pipe, a full disk) std::cout stays failed and prints nothing more; the log goes on.
class ConsoleObserver : public RunObserver {
 public:
  explicit ConsoleObserver(std::ostream* log) : log_(log) {}
  void say(const std::string& line) {
    if (std::cout) std::cout << line << std::endl;
    if (log_) *log_ << line << std::endl;
  }
  void on_warning(const std::string& w) override { say("warning: " + w); }
  void on_progress(const Progress& p) override {
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "t = %.4e s (%5.1f%%)  %.3g steps/s  %.3g particle-steps/s  ETA %s  "
                  "KE %.3e J  <|v|> %.3e m/s  contacts %zu  max d/R %.2e",
                  p.time, 100.0 * p.time / p.t_end, p.steps_per_second, p.particle_steps_per_second,
                  hms(p.eta_seconds).c_str(), p.kinetic_energy, p.mean_speed, p.contacts,
                  p.max_overlap_ratio);
    say(buf);
  }

 private:
  std::ostream* log_;
};

// A fresh run writes its log and time series beside the earlier run's (.NAME.tmpPID) and renames
// them into place once it has started cleanly (its first frame and first sample written), so a
// re-run that fails at the start (exit 4) leaves the earlier series whole; if it never gets
// there, the temporaries are removed.
class FreshStart : public RunObserver {
 public:
  explicit FreshStart(std::vector<std::filesystem::path> files) : files_(std::move(files)) {}
  FreshStart(const FreshStart&) = delete;
  FreshStart& operator=(const FreshStart&) = delete;
  ~FreshStart() override {
    if (started_) return;
    std::error_code ec;
    for (const auto& f : files_) std::filesystem::remove(temp_beside(f), ec);
  }
  static std::filesystem::path aside(const std::filesystem::path& f) { return temp_beside(f); }
  void on_sample(const Sample&) override {
    if (started_) return;
    started_ = true;
    for (const auto& f : files_) {
      std::error_code ec;
      std::filesystem::rename(temp_beside(f), f, ec);
      if (ec) throw OutputError("cannot write " + f.string() + ": " + ec.message());
    }
  }

 private:
  std::vector<std::filesystem::path> files_;
  bool started_ = false;
};

// An output folder holding another run's results is left alone unless --force: a re-run of the
// same run (same run.name) overwrites its own outputs.
void refuse_foreign_results(const std::filesystem::path& out, const std::string& name, bool force) {
  const std::filesystem::path previous = out / "scene.toml";
  // A path the system cannot look at (too long, a link loop) fails as an output below (exit 4).
  std::error_code ec;
  if (force || !std::filesystem::exists(previous, ec)) return;
  std::string other = "(unreadable scene.toml)";
  if (unreadable_input(previous, kMaxSceneBytes).empty()) {
    try {
      other = toml::parse_file(previous.string())["run"]["name"].value_or(std::string());
    } catch (const toml::parse_error&) {
    }
  }
  if (other != name)
    throw OutputError(out.string() + " holds the results of run '" + other + "', not of '" + name +
                      "': choose another --out, or --force to write there");
}

Scene load(const std::string& file, const std::vector<std::string>& sets) {
  return load_scene(file, sets);
}

int cmd_check(const std::string& file, const std::vector<std::string>& sets, bool allow_large_dt) {
  const Scene scene = load(file, sets);
  const InitialBed bed = make_initial_bed(scene);
  const CheckReport rep = check_scene(scene, bed.box.lz, bed.radii.mean, bed.radii.min,
                                      bed.radii.max, bed.state.size());
  std::cout << "scene " << scene.file.string() << " (run " << scene.run.name
            << "): " << to_string(scene.contact.model) << ", cohesion "
            << to_string(scene.contact.cohesion) << ", van der Waals "
            << (scene.contact.van_der_waals ? "on" : "off") << ", rolling "
            << to_string(scene.contact.rolling) << ", " << bed.state.size() << " particles ("
            << to_string(scene.particles.distribution) << ")\n";
  for (const CheckRow& r : rep.rows) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "  %-48s %14.6g %-15s %s", r.name.c_str(), r.value,
                  r.unit.c_str(), r.note.c_str());
    std::cout << buf << "\n";
  }
  for (const std::string& w : rep.warnings) std::cout << "warning: " << w << "\n";
  const TimeStepCheck dt = time_step_check(scene, bed.radii.min);
  if (dt.verdict == TimeStepVerdict::Refuse && !allow_large_dt) {
    std::cerr << "error: " << dt.message << "\n";
    return kNumerical;
  }
  return kOk;
}

// What `cohpack run` was asked to do: a fresh run of a scene, or --resume of a run folder.
struct RunRequest {
  std::string scene_file;
  std::vector<std::string> sets;
  std::string out_arg;
  std::string resume_dir;        // non-empty: continue the run in this folder
  int threads = 0;               // 0: the scene's (fresh) or the checkpoint's (resume)
  double checkpoint_every = -1;  // wall seconds; < 0: the scene's [output] checkpoint_every
  bool allow_large_dt = false, force = false;
};

// A prepared run: the scene, its bed, the restored or new solver, where it writes.
struct PreparedRun {
  Scene scene;
  InitialBed bed;
  std::filesystem::path out;
  std::unique_ptr<System> sys;
  std::optional<LoopState> resume;
  std::string run_id;  // sim/run_folder.hpp: a new one, or the checkpoint's
};

// Called with the folder locked. A folder whose files are not all of the checkpoint's run, or
// that lacks the series rows and frames the checkpoint counts on, is refused (InputError, exit 2)
// before anything is written: resuming it would splice two runs.
PreparedRun prepare_resume(const RunRequest& req) {
  PreparedRun p;
  p.out = req.resume_dir;
  const std::filesystem::path file = p.out / "checkpoint.bin";
  const std::filesystem::path scene_file = p.out / "scene.toml";
  const FolderState folder = read_folder_state(p.out);
  if (!std::filesystem::exists(file)) {
    if (folder.has_scene && !folder.summary_is_current())
      throw InputError("--resume " + req.resume_dir + ": the run started there last (run id " +
                       folder.scene_run_id.value_or("none") +
                       " in scene.toml) stopped before its first checkpoint, so there is nothing "
                       "to resume" +
                       (folder.stop_reason ? "; its summary.json is an earlier run's" : "") +
                       ": start the run anew");
    throw InputError("--resume " + req.resume_dir + ": no checkpoint.bin there to resume from");
  }
  Checkpoint ck = read_checkpoint(file);
  if (!folder.has_scene)
    throw InputError(scene_file.string() +
                     ": missing; it names the run the folder's files belong "
                     "to, so checkpoint.bin (run id " +
                     ck.run_id +
                     ") cannot be checked against them: restore it, or start the run anew");
  if (!folder.scene_run_id)
    throw InputError(scene_file.string() +
                     ": no run id on its first line (written by an older cohpack, or edited), so "
                     "checkpoint.bin (run id " +
                     ck.run_id +
                     ") cannot be checked against the folder's files: start the run anew");
  if (*folder.scene_run_id != ck.run_id)
    throw InputError("--resume " + req.resume_dir + ": checkpoint.bin is of run " + ck.run_id +
                     ", scene.toml of run " + *folder.scene_run_id +
                     ": the folder holds the files of two runs, and resuming would splice them "
                     "(put back run " +
                     *folder.scene_run_id + "'s checkpoint, or start the run anew)");
  if (ck.kind == CheckpointKind::Failed)
    throw InputError(file.string() +
                     ": written when the run failed (see its log.txt and summary.json); it is "
                     "for inspection, not for resuming: fix the scene and start the run anew");
  p.scene = parse_scene(ck.resolved_toml, scene_file);
  // The machine resuming may have less memory than the one that started the run.
  const RadiusStats radii = radius_stats(ck.system.state.R);
  check_memory(estimate_memory(p.scene, double(ck.system.state.size()), ck.box.lz, radii.mean,
                               radii.max, false),
               file.string());
  check_series_resumable(p.out / "timeseries.csv", ck.system.steps, p.scene.run.settle_check_every);
  viz::check_frames_resumable(p.scene, p.out, ck.loop.frame_times.size());
  p.run_id = ck.run_id;
  p.scene.run.threads = req.threads > 0 ? req.threads : ck.threads;
  if (req.threads > 0 && req.threads != ck.threads)
    std::cerr << "warning: resuming with " << req.threads << " threads, the run had " << ck.threads
              << ": the result is not bit-identical to an uninterrupted run (same physics)\n";
  p.bed.box = ck.box;
  p.bed.radii = radius_stats(ck.system.state.R);
  p.bed.inserted = ck.inserted;
  p.sys = std::make_unique<System>(solver_params(p.scene, ck.box), ck.system.state);
  p.sys->restore(ck.system);
  p.resume = std::move(ck.loop);
  return p;
}

int cmd_run(const RunRequest& req) {
  PreparedRun p;
  const bool resuming = !req.resume_dir.empty();
  std::optional<FolderLock> lock;  // held until the run has written its last output
  if (resuming) {
    std::error_code ec;
    if (!std::filesystem::is_directory(req.resume_dir, ec))
      throw InputError(
          "--resume " + req.resume_dir + ": " +
          (ec && ec != std::errc::no_such_file_or_directory ? ec.message() : "no such run folder"));
    // Answered without the lock, so a finished run's folder says so even when read-only.
    if (const FolderState folder = read_folder_state(req.resume_dir); folder.finished()) {
      std::cout << req.resume_dir << ": the run has already finished (" << *folder.stop_reason
                << "); nothing to resume\n";
      return kOk;
    }
    lock.emplace(req.resume_dir);
    p = prepare_resume(req);
  } else {
    p.scene = load(req.scene_file, req.sets);
    if (req.threads > 0) p.scene.run.threads = req.threads;
    // Everything that can fail on input happens before anything is written.
    p.bed = make_initial_bed(p.scene);
  }
  Scene& scene = p.scene;
  const InitialBed& bed = p.bed;
  const TimeStepCheck dt = time_step_check(scene, bed.radii.min);
  if (dt.verdict == TimeStepVerdict::Refuse && !req.allow_large_dt && !resuming) {
    std::cerr << "error: " << dt.message << "\n";
    return kNumerical;
  }
  if (dt.verdict != TimeStepVerdict::Ok && !resuming)
    std::cerr << "warning: " << dt.message << "\n";
  if (!resuming) {
    p.out = output_dir(scene, req.out_arg);
    refuse_foreign_results(p.out, scene.run.name, req.force);
  }
  const std::filesystem::path& out = p.out;
  const std::unique_ptr<RunObserver> outputs = viz::make_output_observer(scene, out);
  // From the first write to the folder on, a stop signal stops the run cleanly (at its first
  // step at the latest: a checkpoint and the outputs) rather than ending it between two files;
  // before the first line printed, which may find stdout closed.
  const StopSignals signals;
  ensure_directory(out);
  if (!resuming) {
    lock.emplace(out);
    p.run_id = new_run_id();
    // The first file written: from here on the folder is this run's, and an earlier run's
    // summary.json (another run id) no longer says the folder's run has finished.
    write_file_atomic(out / "scene.toml", scene_copy(p.run_id, scene.resolved_toml));
    // A checkpoint left by an earlier attempt of this run must not be resumed into this one.
    std::error_code ec;
    std::filesystem::remove(out / "checkpoint.bin", ec);
  }
  FreshStart fresh(
      resuming ? std::vector<std::filesystem::path>{}
               : std::vector<std::filesystem::path>{out / "log.txt", out / "timeseries.csv"});
  const auto where = [&](const char* name) {
    return resuming ? out / name : FreshStart::aside(out / name);
  };
  std::ofstream log(where("log.txt"), resuming ? std::ios::app : std::ios::trunc);
  ConsoleObserver console(log ? &log : nullptr);
  TimeSeriesWriter timeseries(out / "timeseries.csv", where("timeseries.csv"));
  ObserverList observers;
  observers.add(&console);
  observers.add(&timeseries);
  observers.add(outputs.get());
  observers.add(&fresh);  // last: after the first frame and sample were written
  {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%zu particles (%s): radius mean %.6g m, std %.4g m, min %.6g m, max %.6g m; "
                  "box %.6g x %.6g x %.6g m",
                  resuming ? p.sys->state().size() : bed.state.size(),
                  to_string(scene.particles.distribution), bed.radii.mean, bed.radii.std,
                  bed.radii.min, bed.radii.max, bed.box.lx, bed.box.ly, bed.box.lz);
    console.say(buf);
  }
  if (!resuming) p.sys = std::make_unique<System>(solver_params(scene, bed.box), bed.state);
  System& sys = *p.sys;
  {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%s %s -> %s  (dt %g s, t_end %g s, skin %g m, %s)",
                  resuming ? "resume" : "run", scene.run.name.c_str(), out.string().c_str(),
                  sys.params().dt, scene.run.t_end, sys.skin(), to_string(scene.contact.model));
    console.say(buf);
    if (resuming) {
      std::snprintf(buf, sizeof buf, "resumed at step %lld (t = %g s), frame %zu, %d threads",
                    (long long)sys.steps(), sys.time(), p.resume->frame_times.size(),
                    sys.threads());
      console.say(buf);
    }
    console.say("run id " + p.run_id);
  }

  RunOptions opts;
  opts.interrupt = &g_interrupt;
  opts.resume = p.resume ? &*p.resume : nullptr;
  opts.checkpoint_every =
      req.checkpoint_every >= 0 ? req.checkpoint_every : scene.output.checkpoint_every;
  opts.checkpoint = [&](const System& s, const LoopState& loop, CheckpointKind kind) {
    Checkpoint ck;
    ck.kind = kind;
    ck.run_id = p.run_id;
    ck.resolved_toml = scene.resolved_toml;
    ck.box = bed.box;
    ck.inserted = bed.inserted;
    ck.threads = s.threads();
    ck.system = s.snapshot();
    ck.loop = loop;
    write_checkpoint(out / "checkpoint.bin", ck);
    if (kind != CheckpointKind::Periodic)
      console.say(std::string("checkpoint (") + to_string(kind) + ") written at step " +
                  std::to_string(s.steps()) + ": " + (out / "checkpoint.bin").string());
  };
  RunResult res = run_simulation(scene, sys, observers, opts);
  if (res.stop == StopReason::Interrupted) res.message = interrupted_by(g_signal.load());

  write_state_csv(out / "final_state.csv", sys.state());
  // The plots were made from the final frame's analysis; reuse it rather than analyse twice.
  const analysis::Analysis* plotted = viz::final_analysis(*outputs);
  const analysis::Analysis an =
      plotted ? *plotted
              : analysis::analyze(sys.state(), &res.final_contacts, sys.params().box,
                                  analysis::run_analysis_options(sys.params()));
  const voronoi::Voronoi* tessellated = viz::final_voronoi(*outputs);
  const voronoi::Voronoi cells =
      tessellated ? *tessellated : voronoi::analyze(sys.state(), sys.params().box);
  analysis::write_analysis_csvs(an, out / "analysis");
  voronoi::write_csv(out / "analysis" / "voronoi.csv", sys.state(), cells);
  nlohmann::json summary = run_summary(scene, bed, sys, res);
  summary["run"]["run_id"] = p.run_id;
  summary["analysis"] = analysis::to_json(an);
  summary["analysis"]["voronoi"] = voronoi::to_json(cells);
  write_file_atomic(out / "summary.json", summary.dump(2) + "\n");
  char buf[256];
  std::snprintf(buf, sizeof buf, "stopped: %s (%s); %lld steps in %.1f s, %.3g particle-steps/s",
                to_string(res.stop), res.message.c_str(), (long long)res.steps, res.wall_seconds,
                res.particle_steps_per_second);
  console.say(buf);
  if (res.stop == StopReason::Interrupted)
    console.say("resume with: cohpack run --resume " + out.string());
  if (res.stop == StopReason::TEnd || res.stop == StopReason::Settled) {
    // The settling movie, from the frames on disk. A stop signal meanwhile abandons it (the
    // run's results are all written) and the run exits as interrupted.
    struct MovieStopped {};
    const viz::MovieProgress bar = movie_progress_bar();
    try {
      const std::optional<viz::MovieResult> movie = viz::write_run_movie(
          scene, out, [&](std::size_t done, std::size_t total, double seconds) {
            if (g_interrupt.load()) throw MovieStopped{};
            bar(done, total, seconds);
          });
      if (movie) console.say(movie_line(*movie, viz::MovieOptions{}.fps));
    } catch (const MovieStopped&) {
      console.say("movie: " + interrupted_by(g_signal.load()) +
                  "; renders/settling.ogv not written");
      return kInterrupted;
    }
  }
  switch (res.stop) {
    case StopReason::Interrupted:
      return kInterrupted;
    case StopReason::Failed:
      return kNumerical;
    default:
      return kOk;
  }
}

// The bed box and density of a saved state: --box/--density, else the run folder's summary.json;
// gravity and the wall friction from summary.json only (unknown without it).
struct StateContext {
  Box box;
  double density = 0;
  std::optional<Vec3> gravity;
  std::optional<double> friction;
};

StateContext state_context(const std::filesystem::path& state, const std::string& box_arg,
                           double density_arg, bool box_from_frame) {
  StateContext ctx;
  // A run folder holds summary.json; a frame sits one level down, in frames/.
  std::filesystem::path summary_file = state.parent_path() / "summary.json";
  std::error_code ec;
  if (!std::filesystem::exists(summary_file, ec))
    summary_file = state.parent_path().parent_path() / "summary.json";
  nlohmann::json summary;
  if (std::filesystem::exists(summary_file, ec)) {
    require_data_file(summary_file, "the run's summary");
    std::ifstream in(summary_file);
    try {
      summary = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw InputError(summary_file.string() + ": not valid JSON (" + e.what() +
                       "); pass --box and --density instead");
    }
  }
  if (!box_arg.empty()) {
    double l[3];
    char tail = 0;
    if (std::sscanf(box_arg.c_str(), "%lf,%lf,%lf%c", &l[0], &l[1], &l[2], &tail) != 3 ||
        !(l[0] > 0 && l[1] > 0 && l[2] > 0))
      throw InputError("--box = '" + box_arg + "': expected three lengths > 0, lx,ly,lz in m");
    ctx.box = {l[0], l[1], l[2]};
  } else if (summary.contains("bed") && summary["bed"].contains("box")) {
    const auto& b = summary["bed"]["box"];
    ctx.box = {b.at(0).get<double>(), b.at(1).get<double>(), b.at(2).get<double>()};
  } else if (!box_from_frame) {
    throw InputError(state.string() + ": no box size: pass --box lx,ly,lz (no summary.json in " +
                     state.parent_path().string() + ")");
  }
  // Without a density the geometry (porosity, coordination, RDF, Voronoi) and the forces are
  // still known; only what needs masses (weights, force balance, hydrostatic line) is not.
  if (density_arg > 0)
    ctx.density = density_arg;
  else if (summary.contains("inputs") && summary["inputs"].contains("material"))
    ctx.density = summary["inputs"]["material"]["density"].get<double>();
  if (summary.contains("inputs")) {
    const nlohmann::json& in = summary["inputs"];
    try {
      if (in.contains("gravity") && in["gravity"].contains("g")) {
        const auto& g = in["gravity"]["g"];
        ctx.gravity = Vec3(g.at(0).get<double>(), g.at(1).get<double>(), g.at(2).get<double>());
      }
      if (in.contains("material") && in["material"].contains("friction"))
        ctx.friction = in["material"]["friction"].get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw InputError(summary_file.string() + ": inputs.gravity.g or inputs.material.friction " +
                       "is not what a run writes (" + e.what() + ")");
    }
  }
  return ctx;
}

struct AnalyzeRequest {
  std::string state, box, out_dir;
  bool json = false;
  double density = 0;
  int rattler_min_contacts = 1;
  bool rattlers_recursive = false;
};

int cmd_analyze(const AnalyzeRequest& req) {
  const std::string& state = req.state;
  const std::string& box_arg = req.box;
  const std::string& out_dir = req.out_dir;
  const bool json = req.json;
  const double density = req.density;
  const std::filesystem::path path(state);
  require_data_file(path, "the state");
  const bool frame = path.extension() == ".vtp";
  if (!frame && path.extension() != ".csv")
    throw InputError(state + ": expected a state CSV (.csv) or a particle frame (.vtp)");
  const StateContext ctx = state_context(path, box_arg, density, frame);
  analysis::AnalysisOptions options;
  options.rattlers.min_contacts = req.rattler_min_contacts;
  options.rattlers.recursive = req.rattlers_recursive;
  if (ctx.density > 0) options.gravity = ctx.gravity;  // the weights need real masses
  options.wall_friction = ctx.friction;
  analysis::Analysis an;
  State s;
  Box box;
  if (frame) {
    const viz::Frame fr = viz::read_frame(path, ctx.density > 0 ? ctx.density : 1.0);
    box = box_arg.empty() ? fr.box : ctx.box;
    an = analysis::analyze(fr.state, fr.has_contacts ? &fr.contacts : nullptr, box, options);
    s = fr.state;
  } else {
    box = ctx.box;
    const double density = ctx.density > 0 ? ctx.density : 1.0;  // masses unused without one
    an = analysis::analyze_state_csv(path, density, box, options);
    s = read_state_csv(path, density);
  }
  const voronoi::Voronoi cells = voronoi::analyze(s, box);
  nlohmann::json j = analysis::to_json(an);
  j["voronoi"] = voronoi::to_json(cells);
  j["density"] = ctx.density > 0 ? nlohmann::json(ctx.density) : nlohmann::json();
  if (!(ctx.density > 0) || !ctx.gravity) {
    std::string missing = !(ctx.density > 0) ? "no particle density (pass --density)" : "";
    if (!ctx.gravity)
      missing += std::string(missing.empty() ? "" : " and ") +
                 "no gravity (read from the run's summary.json)";
    j["mass_based"] = "unknown: " + missing +
                      "; the force balance, the weights and the hydrostatic and Janssen lines "
                      "are null";
  }
  if (!out_dir.empty()) {
    analysis::write_analysis_csvs(an, out_dir);
    voronoi::write_csv(std::filesystem::path(out_dir) / "voronoi.csv", s, cells);
    write_file_atomic(std::filesystem::path(out_dir) / "analysis.json", j.dump(2) + "\n");
  }
  if (json) {
    std::cout << j.dump(2) << "\n";
    return kOk;
  }
  const auto num = [](const nlohmann::json& v) {
    if (v.is_null()) return std::string("n/a");
    std::ostringstream s;
    s.precision(6);
    s << v.get<double>();
    return s.str();
  };
  std::cout << state << ": " << an.particles << " particles\n"
            << "  porosity bulk " << num(j["porosity"]["bulk"]) << ", bulk (max height) "
            << num(j["porosity"]["bulk_max_height"]) << ", core " << num(j["porosity"]["core"])
            << ", bed height " << num(j["porosity"]["bed_height"]) << " m\n"
            << "  coordination mean " << num(j["coordination"]["mean"]) << ", core "
            << num(j["coordination"]["mean_core"]) << ", touching "
            << num(j["coordination"]["mean_touching"]) << "\n"
            << "  net contact force mean |F| " << num(j["net_contact_force"]["mean_magnitude"])
            << " N\n"
            << "  pair normal force mean " << num(j["contact_force"]["mean_normal"]) << " N\n"
            << "  local solid fraction (radical Voronoi) mean " << num(j["voronoi"]["mean"])
            << ", std " << num(j["voronoi"]["std"]) << ", core " << num(j["voronoi"]["mean_core"])
            << "\n";
  const nlohmann::json& c = j["coordination"];
  std::cout << "  rattler fraction " << num(c["rattler_fraction"]) << " (fewer than "
            << c["rattler_rule"]["min_contacts"].get<int>() << " force-bearing contacts"
            << (c["rattler_rule"]["recursive"].get<bool>() ? ", recursive" : "")
            << "), coordination without them " << num(c["mean_without_rattlers"]) << "\n";
  if (c["rattler_fraction_below"].is_object())
    std::cout << "  fewer than 1, 2, 4 force-bearing contacts: "
              << num(c["rattler_fraction_below"]["1"]) << ", "
              << num(c["rattler_fraction_below"]["2"]) << ", "
              << num(c["rattler_fraction_below"]["4"]) << "\n";
  const nlohmann::json& fab = j["fabric"];
  std::cout << "  fabric <n n> diagonal " << num(fab["tensor"][0][0]) << ", "
            << num(fab["tensor"][1][1]) << ", " << num(fab["tensor"][2][2]) << ", anisotropy "
            << num(fab["anisotropy"]) << " (" << fab["contacts"].get<std::size_t>()
            << " touching pairs, from " << fab["source"].get<std::string>() << ")\n";
  if (j["walls"].is_object()) {
    const nlohmann::json& w = j["walls"];
    std::cout << "  wall loads [N]:";
    for (const char* name : analysis::kWallNames) {
      const nlohmann::json& f = w["force"][name];
      std::cout << " " << name << " (" << num(f[0]) << ", " << num(f[1]) << ", " << num(f[2])
                << ")";
    }
    std::cout << "\n  floor load / weight " << num(w["floor_load_over_weight"])
              << ", side walls' / weight " << num(w["side_load_over_weight"]) << "\n";
  } else {
    std::cout << "  wall loads n/a (no contact data)\n";
  }
  if (j["force_balance"].is_object())
    std::cout << "  force balance sum |F_i + m_i g| " << num(j["force_balance"]["residual"])
              << " N, " << num(j["force_balance"]["relative"]) << " of the weight\n";
  else
    std::cout << "  force balance n/a (needs the net forces, density and gravity)\n";
  if (j.contains("stress") && j["stress"].contains("profile")) {
    const nlohmann::json& p = j["stress"]["profile"];
    std::cout << "  stress profile: " << p["slices"].get<std::size_t>() << " slices, Janssen K "
              << num(p["janssen_k"]) << " (lambda " << num(p["janssen_lambda"]) << " 1/m)\n";
  }
  if (j.contains("note")) std::cout << "  note: " << j["note"].get<std::string>() << "\n";
  if (j.contains("mass_based"))
    std::cout << "  mass-based results " << j["mass_based"].get<std::string>() << "\n";
  return kOk;
}

}  // namespace

// `cohpack report SCENES... [--runs DIR] -o REPORT_DIR [--paper-tables CSV]`: the paper's
// Tables 2-7 and Figures 5-14 from a campaign's finished runs (campaign/report,
// viz/report_figures).
namespace {

struct ReportRequest {
  std::vector<std::string> scenes;  // scene folders and files
  std::string runs;                 // empty: each scene's output folder
  std::string out;
  std::string paper_tables;  // empty: the built-in data/paper/paper-tables.csv
};

CLI::App* add_report_command(CLI::App& app, ReportRequest& req) {
  CLI::App* cmd = app.add_subcommand(
      "report", "compare a campaign's finished runs with the paper: REPORT.md, results.csv");
  cmd->add_option("scenes", req.scenes, "the campaign's scene folders or files (scenes/paper/)")
      ->required();
  cmd->add_option("--runs", req.runs,
                  "folder holding the runs as <run.name>/ (default: each scene's output folder, "
                  "out/<run.name>)");
  cmd->add_option("-o,--out", req.out, "report folder (REPORT.md, results.csv, figures/)")
      ->required();
  cmd->add_option("--paper-tables", req.paper_tables,
                  "the paper's numbers as CSV (default: data/paper/paper-tables.csv, built in)");
  return cmd;
}

int cmd_report(const ReportRequest& req) {
  const report::PaperTables paper = req.paper_tables.empty()
                                        ? report::builtin_paper_tables()
                                        : report::load_paper_tables(req.paper_tables);
  const std::vector<std::filesystem::path> inputs(req.scenes.begin(), req.scenes.end());
  const report::Campaign camp = report::collect(inputs, req.runs, paper);
  const std::filesystem::path out(req.out);
  ensure_directory(out);
  report::write_results_csv(camp, out / "results.csv");
  const std::vector<report::FigurePlan> figures = report::figure_plans(camp);
  viz::write_report_figures(figures, out);
  write_file_atomic(out / "REPORT.md", report::markdown(camp, figures));
  std::cout << "report: " << camp.finished_count() << " of " << camp.cases.size()
            << " cases finished" << (camp.complete() ? "" : " (a PARTIAL report)") << " -> "
            << (out / "REPORT.md").string() << ", " << (out / "results.csv").string() << ", "
            << figures.size() << " figures in " << (out / "figures").string() << "\n";
  return kOk;
}

}  // namespace

namespace {

// `cohpack sweep SCENES... [--jobs N] [--threads-per-job M] [--runs DIR] [--slurm FILE]`.
struct SweepRequest {
  std::vector<std::string> inputs;  // scene folders and files
  int jobs = 1, threads_per_job = 1;
  std::string runs;   // empty: each scene's own output folder (out/<run.name>)
  std::string slurm;  // non-empty: write the Slurm job-array script here instead of running
  std::string time_limit = "24:00:00";
  double report_every = 30;
  std::vector<std::string> overrides;  // --set, for every scene
};

CLI::App* add_sweep_command(CLI::App& app, SweepRequest& req) {
  CLI::App* cmd = app.add_subcommand(
      "sweep", "run every scene of a campaign, skipping finished runs and resuming stopped ones");
  cmd->add_option("scenes", req.inputs, "scene folders (every *.toml inside) and scene files")
      ->required();
  cmd->add_option("--jobs,-j", req.jobs, "runs at a time (default 1)")->check(CLI::Range(1, 256));
  cmd->add_option("--threads-per-job", req.threads_per_job, "solver threads of each run")
      ->check(CLI::Range(1, 1024));
  cmd->add_option("--runs", req.runs, "put the runs in DIR/<run.name> (default: out/<run.name>)");
  cmd->add_option("--slurm", req.slurm,
                  "write a Slurm job-array script (one task per scene) to this file; run nothing");
  cmd->add_option("--time", req.time_limit, "Slurm time limit per task (default 24:00:00)");
  cmd->add_option("--report-every", req.report_every, "seconds between progress lines")
      ->check(positive_finite("a finite number of seconds > 0"));
  cmd->add_option("--set", req.overrides,
                  "override a key of every scene, section.key=value (value in TOML syntax); "
                  "repeatable");
  return cmd;
}

int cmd_sweep(const SweepRequest& req) {
  const std::vector<std::filesystem::path> inputs(req.inputs.begin(), req.inputs.end());
  const std::vector<sweep::Job> jobs = sweep::plan(inputs, req.runs, req.overrides);
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe");
  if (!req.slurm.empty()) {
    const std::filesystem::path runs =
        req.runs.empty() ? std::filesystem::path() : std::filesystem::absolute(req.runs);
    write_file_atomic(req.slurm, sweep::slurm_script(jobs, self, std::filesystem::current_path(),
                                                     runs, req.threads_per_job, req.time_limit));
    std::cout << "wrote " << req.slurm << ": " << jobs.size()
              << " array tasks; submit with: sbatch " << req.slurm << "\n";
    return kOk;
  }
  sweep::Options opt;
  opt.binary = self;
  opt.jobs = req.jobs;
  opt.threads_per_job = req.threads_per_job;
  opt.report_every = req.report_every;
  opt.interrupt = &g_interrupt;
  const StopSignals signals;
  const sweep::Outcome o = sweep::run(jobs, opt, std::cout);
  std::cout << "sweep: " << o.skipped + o.finished << "/" << jobs.size() << " finished ("
            << o.finished << " now), " << o.interrupted << " interrupted, " << o.failed << " failed"
            << std::endl;
  if (o.interrupted > 0 || g_interrupt.load()) return kInterrupted;
  return o.failed > 0 ? kNumerical : kOk;
}

}  // namespace

int main(int argc, char** argv) {
  // A file size limit (ulimit -f) must fail the write (exit 4, a message naming the file), not
  // kill the process and leave a temporary behind.
  std::signal(SIGXFSZ, SIG_IGN);
  quit_on_stop_signals();
  // An exception no handler below sees (one thrown in a solver thread or a destructor) ends the
  // command with its message and exit 2 too, not with abort().
  std::set_terminate([] {
    std::string what = "an unknown exception";
    if (const std::exception_ptr e = std::current_exception()) {
      try {
        std::rethrow_exception(e);
      } catch (const std::exception& x) {
        what = x.what();
      } catch (...) {
      }
    }
    remove_temporaries_in_progress();
    std::fprintf(stderr, "error: %s (unexpected: please report it with the command)\n",
                 what.c_str());
    std::_Exit(kBadInput);
  });
  CLI::App app{"cohpack: DEM packing of cohesive micro-sized particles"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "cohpack 0.1");

  std::string scene_file;
  std::vector<std::string> sets;

  CLI::App* run = app.add_subcommand("run", "run a scene: settle the bed and write its outputs");
  RunRequest run_req;
  CLI::Option* run_scene = run->add_option("scene", run_req.scene_file, "scene file (TOML)");
  CLI::Option* run_out = run->add_option("--out,-o", run_req.out_arg,
                                         "output folder (default: [output] dir, else out/<name>)");
  CLI::Option* run_set =
      run->add_option("--set", run_req.sets, "override a scene value: section.key=TOML value")
          ->type_name("KEY=VALUE");
  CLI::Option* run_resume = run->add_option(
      "--resume", run_req.resume_dir,
      "continue the run in this output folder from its checkpoint.bin (no scene argument)");
  run_resume->excludes(run_scene)->excludes(run_out)->excludes(run_set);
  run->add_option("--threads", run_req.threads,
                  "solver threads (overrides [run] threads; on --resume, the checkpoint's)")
      ->check(CLI::Range(1, 1024));
  run->add_option("--checkpoint-every", run_req.checkpoint_every,
                  "wall-clock seconds between checkpoints (overrides [output] checkpoint_every; "
                  "0: only when stopped)")
      ->check(finite_number(0, true, "a finite number of seconds >= 0"));
  bool allow_large_dt = false;
  run->add_flag("--allow-large-dt", run_req.allow_large_dt,
                "run even when dt > 50% of the Rayleigh time");
  run->add_flag("--force", run_req.force, "write into a folder that holds another run's results");

  CLI::App* check = app.add_subcommand("check", "validate a scene and print derived quantities");
  check->add_option("scene", scene_file, "scene file (TOML)")->required();
  check->add_option("--set", sets, "override a scene value: section.key=TOML value")
      ->type_name("KEY=VALUE");
  check->add_flag("--allow-large-dt", allow_large_dt, "exit 0 even when dt > 50% of t_R");

  std::string frame_file, color_by = "pressure", camera = "iso", size = "1200x900", png_out;
  CLI::App* render = app.add_subcommand("render", "render a saved .vtp frame to a PNG (headless)");
  render->add_option("frame", frame_file, "a particle frame (OUT/frames/particles_NNNNNN.vtp)")
      ->required();
  CLI::Option* render_color =
      render->add_option("--color-by", color_by, "point array to colour by (default pressure)");
  CLI::Option* render_camera =
      render->add_option("--camera", camera, "iso, front or top (default iso)");
  bool render_network = false;
  std::string render_cut;
  render
      ->add_flag("--network", render_network,
                 "draw the force network (from the contacts_NNNNNN.vtp beside the frame): tubes "
                 "scaled and coloured by net_normal_force")
      ->excludes(render_color);
  CLI::Option* render_cut_opt =
      render
          ->add_option("--cut", render_cut,
                       "cut-away view: leave out the spheres in front of the vertical plane "
                       "AXIS=FRACTION of the box (x or y, e.g. x=0.5) and face the cut")
          ->type_name("AXIS=FRACTION")
          ->excludes(render_camera);
  bool render_no_ssao = false;
  render->add_flag("--no-ssao", render_no_ssao,
                   "no ambient occlusion (the darkening of the crevices between spheres)");
  std::string render_mapper = "imposter", render_zoom = "1";
  render
      ->add_option("--mapper", render_mapper,
                   "how the spheres are drawn: imposter (ray-cast true spheres, the default) or "
                   "glyph (polygon spheres, slower)")
      ->type_name("imposter|glyph");
  render
      ->add_option("--zoom", render_zoom,
                   "zoom on the camera fitted to the bed, towards its middle (e.g. 4 for a "
                   "quarter of the width; default 1)")
      ->type_name("F");
  render->add_option("--size", size, "image size WxH (default 1200x900)");
  render->add_option("-o,--out", png_out, "output PNG")->required();

  AnalyzeRequest analyze_req;
  CLI::App* analyze =
      app.add_subcommand("analyze", "porosity, coordination, RDF and forces of a saved state");
  analyze
      ->add_option("state", analyze_req.state,
                   "a state CSV (OUT/final_state.csv) or a frame (OUT/frames/particles_N.vtp)")
      ->required();
  analyze->add_flag("--json", analyze_req.json, "print the analysis as JSON");
  analyze->add_option("--box", analyze_req.box,
                      "box lx,ly,lz in m (default: the run's summary.json)");
  analyze
      ->add_option("--density", analyze_req.density,
                   "particle density in kg/m^3 (default: the run's; without one the "
                   "mass-based results are unknown)")
      ->check(positive_finite("a particle density > 0 in kg/m^3"));
  analyze->add_option("--out,-o", analyze_req.out_dir,
                      "also write the CSVs and analysis.json here");
  analyze
      ->add_option("--rattler-contacts", analyze_req.rattler_min_contacts,
                   "a rattler has fewer force-bearing contacts than this (default 1)")
      ->check(CLI::Range(1, 1000));
  analyze->add_flag("--rattlers-recursive", analyze_req.rattlers_recursive,
                    "take the rattlers out and recount their partners until none is new");

  std::string movie_dir, movie_file, movie_color = "pressure", movie_size = "1200x900";
  int movie_fps = viz::MovieOptions{}.fps;
  bool movie_no_ssao = false;
  CLI::App* movie = app.add_subcommand(
      "movie", "render every frame of a run's particles.pvd into a movie (headless)");
  movie->add_option("outdir", movie_dir, "a run's output folder (holding particles.pvd)")
      ->required();
  movie->add_option("-o,--out", movie_file,
                    "the movie: .ogv (Ogg/Theora) or .mp4 (H.264, needs ffmpeg on the PATH); "
                    "default OUTDIR/renders/movie.ogv");
  movie->add_option("--color-by", movie_color, "point array to colour by (default pressure)");
  movie->add_option("--fps", movie_fps, "frames per second (default 10)")
      ->check(CLI::Range(1, 120));
  movie->add_option("--size", movie_size, "frame size WxH, both even (default 1200x900)");
  movie->add_flag("--no-ssao", movie_no_ssao, "no ambient occlusion");

  ReportRequest report_req;
  CLI::App* report_cmd = add_report_command(app, report_req);

  SweepRequest sweep_req;
  CLI::App* sweep_cmd = add_sweep_command(app, sweep_req);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kBadInput;
  }

  try {
    if (*run) {
      if (run_req.scene_file.empty() && run_req.resume_dir.empty())
        throw InputError("run: give a scene file, or --resume OUTDIR");
      return cmd_run(run_req);
    }
    if (*report_cmd) return cmd_report(report_req);
    if (*sweep_cmd) return cmd_sweep(sweep_req);
    if (*check) return cmd_check(scene_file, sets, allow_large_dt);
    if (*analyze) return cmd_analyze(analyze_req);
    if (*movie) {
      viz::MovieOptions o;
      o.color_by = movie_color;
      o.fps = movie_fps;
      std::tie(o.width, o.height) = viz::parse_image_size(movie_size);
      o.ssao = !movie_no_ssao;
      // A stop signal abandons the movie after the frame being rendered (its temporary and the
      // ffmpeg child are cleaned up by write_movie): an earlier movie stays as it was.
      const StopSignals signals;
      struct MovieStopped {};
      const viz::MovieProgress bar = movie_progress_bar();
      try {
        const viz::MovieResult m = viz::write_movie(
            movie_dir, movie_file, o, [&](std::size_t done, std::size_t total, double seconds) {
              if (g_interrupt.load()) throw MovieStopped{};
              bar(done, total, seconds);
            });
        std::cout << movie_line(m, o.fps) << "\n";
      } catch (const MovieStopped&) {
        std::cerr << "movie: " << interrupted_by(g_signal.load()) << "; nothing written\n";
        return kInterrupted;
      }
      return kOk;
    }
    if (*render) {
      const auto [w, h] = viz::parse_image_size(size);
      viz::FrameView view;
      view.network = render_network;
      view.ssao = !render_no_ssao;
      if (render_cut_opt->count() > 0) view.cut = viz::parse_cut(render_cut, "--cut");
      view.mapper = viz::parse_sphere_mapper(render_mapper, "--mapper");
      view.zoom = viz::parse_zoom(render_zoom, "--zoom");
      return viz::render_frame_command(frame_file, color_by, camera, w, h, png_out, view);
    }
  } catch (const SceneError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kBadInput;
  } catch (const InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kBadInput;
  } catch (const OutputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kOutput;
  } catch (const std::bad_alloc&) {
    // An allocation the scene's estimate (sim/memory.hpp) did not foresee, or other processes
    // took the memory meanwhile.
    std::cerr << "error: out of memory (" << bytes_text(memory_limit().bytes) << ", "
              << memory_limit().source
              << "): the input needs more than the machine has free; use fewer particles or a "
                 "smaller box\n";
    return kBadInput;
  } catch (const std::filesystem::filesystem_error& e) {
    // A path the command was given that the system refuses to look at (too long, a symbolic link
    // loop, a component that is not a folder): the writes themselves report exit 4 by name.
    std::cerr << "error: " << e.path1().string() << ": " << e.code().message() << "\n";
    return kBadInput;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << " (unexpected: please report it with the command)\n";
    return kBadInput;
  }
  return kBadInput;
}
