#pragma once
// A whole run: scene -> initial state -> time loop with stop tests -> outputs. viz/ plugs in
// through RunObserver, so the solver never depends on it.
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/insertion.hpp"
#include "sim/scene.hpp"
#include "sim/steps.hpp"
#include "sim/system.hpp"

namespace cohpack {

enum class StopReason { TEnd, Settled, Interrupted, Failed };
const char* to_string(StopReason r);

// The physics of a scene, in the solver's terms.
SolverParams solver_params(const Scene& scene, const Box& box);

struct InitialBed {
  State state;
  Box box;
  RadiusStats radii;
  bool inserted = false;  // false: read from particles.initial_state
};
// Insert the particles (or read initial_state). Bad input -> SceneError / InputError.
InitialBed make_initial_bed(const Scene& scene);

// What an observer sees at an output frame: a read-only view of the solver.
struct ObservedFrame {
  int frame = 0;    // 0, 1, 2, ...
  double time = 0;  // simulated time [s]
  std::int64_t step = 0;
  bool final = false;  // the last frame of the run
  const State* state = nullptr;
  const std::vector<ContactRecord>* contacts = nullptr;
  Box box;
  const SolverParams* params = nullptr;
};

struct Progress {
  double time = 0, t_end = 0;  // [s]
  std::int64_t step = 0;
  double steps_per_second = 0;
  double particle_steps_per_second = 0;
  double eta_seconds = 0;     // to t_end at the current rate
  double kinetic_energy = 0;  // [J]
  double mean_speed = 0;      // [m/s]
  std::size_t contacts = 0;
  double max_overlap_ratio = 0;  // max d / R
};

// A row of the time series, taken every run.settle_check_every steps.
struct Sample {
  double time = 0;  // [s]
  std::int64_t step = 0;
  Energies energy;
  double mean_speed = 0;     // [m/s]
  std::size_t contacts = 0;  // touching pairs and wall contacts
  double coordination = 0;   // mean coordination number (1.01 (R_i + R_j))
  double bed_height = 0;     // mean column height of the free surface [m]
  // The force of the bed on each wall (x0, x1, y0, y1, z0 = the floor, z1), from the contacts
  // the solver evaluated at this step [N].
  std::array<Vec3, 6> wall_force = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(),
                                    Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
};

// Where a resumed run picks up: observers drop what was written after it and continue.
struct ResumePoint {
  std::int64_t step = 0;            // the checkpoint's step
  std::int64_t sample_every = 1;    // steps between regular samples (run.settle_check_every)
  std::vector<double> frame_times;  // the regular frames written before it, in order [s]
};

class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void on_resume(const ResumePoint&) {}
  virtual void on_frame(const ObservedFrame&) {}
  virtual void on_progress(const Progress&) {}
  virtual void on_sample(const Sample&) {}
  virtual void on_warning(const std::string&) {}
};

// Forwards every event to each observer in turn.
class ObserverList : public RunObserver {
 public:
  void add(RunObserver* o) { list_.push_back(o); }
  void on_resume(const ResumePoint& r) override {
    for (RunObserver* o : list_) o->on_resume(r);
  }
  void on_frame(const ObservedFrame& s) override {
    for (RunObserver* o : list_) o->on_frame(s);
  }
  void on_progress(const Progress& p) override {
    for (RunObserver* o : list_) o->on_progress(p);
  }
  void on_sample(const Sample& s) override {
    for (RunObserver* o : list_) o->on_sample(s);
  }
  void on_warning(const std::string& w) override {
    for (RunObserver* o : list_) o->on_warning(w);
  }

 private:
  std::vector<RunObserver*> list_;
};

// Writes OUT/timeseries.csv, one flushed row per sample (a stopped run keeps every row so far;
// a killed one may leave a cut last line, which a resume drops). A fresh run starts the file at
// its first sample; a resumed one keeps the regular rows up to the checkpoint and appends.
// A fresh run's rows can go to another file (`write_to`, renamed to `file` by its owner once the
// run has started); messages always name `file`.
class TimeSeriesWriter : public RunObserver {
 public:
  explicit TimeSeriesWriter(const std::filesystem::path& file,
                            const std::filesystem::path& write_to = {});
  void on_resume(const ResumePoint& r) override;
  void on_sample(const Sample& s) override;

 private:
  std::filesystem::path file_, write_to_;
  std::unique_ptr<std::ofstream> out_;
};

// Throws InputError unless `file` can continue a series at checkpoint step `step`: it exists,
// starts with the header (or the one before the wall columns, whose rows a resume keeps with
// those columns empty) and holds a row every `sample_every` steps from step 0 through the last
// one at or before `step` (rows after it are redone by the resumed run). A series that was
// removed, cut or replaced since the checkpoint would otherwise be spliced.
void check_series_resumable(const std::filesystem::path& file, std::int64_t step,
                            std::int64_t sample_every);

// The time loop's own counters: with a SystemSnapshot, what a checkpoint holds.
struct LoopState {
  std::vector<double> frame_times;  // the regular frames written so far [s]
  bool settle_armed = false;        // the mean speed has exceeded settle_speed once
  bool warned_contact_time = false, warned_skin = false;
  std::int64_t steps_before = 0;  // steps of the run's earlier segments
  double wall_before = 0;         // wall seconds of the run's earlier segments [s]
  int segments = 1;               // 1 + the resumes so far
};

// Why a checkpoint was written: a failed run's is for inspection, not for resuming.
enum class CheckpointKind : std::uint8_t { Periodic = 0, Interrupted = 1, Failed = 2 };
const char* to_string(CheckpointKind k);

struct RunOptions {
  std::atomic<bool>* interrupt = nullptr;  // set by a signal handler to stop cleanly
  double progress_interval = 2.0;          // wall seconds between progress reports
  const LoopState* resume = nullptr;       // continue from a checkpoint (System restored)
  double checkpoint_every = 0;             // wall seconds between periodic checkpoints; 0: none
  // Called with the state to save: periodically, and when interrupted or failed.
  std::function<void(const System&, const LoopState&, CheckpointKind)> checkpoint;
};

struct RunResult {
  StopReason stop = StopReason::TEnd;
  std::string message;      // why it stopped, in words
  std::int64_t steps = 0;   // steps taken by the run (all segments, when resumed)
  double time = 0;          // simulated time at the end [s]
  double wall_seconds = 0;  // all segments
  int segments = 1;         // 1 + the number of resumes
  double particle_steps_per_second = 0;
  int threads = 1;
  std::vector<ContactRecord> final_contacts;  // the contacts of the final state
};

// The time of step `step` as written in frames and .pvd files: step x dt rounded to the decimals
// dt is given with (140000 steps of 1e-7 s: 0.014, not the product's 0.013999999999999999).
double nominal_time(std::int64_t step, double dt);

// Step until t_end, settling, or an interrupt; frames every output.every (and first and last;
// a run that stops on a frame step writes that frame once, as the final one).
RunResult run_simulation(const Scene& scene, System& system, RunObserver& observer,
                         const RunOptions& options = {});

// summary.json content: inputs (the resolved scene), the bed, and the run block.
nlohmann::json run_summary(const Scene& scene, const InitialBed& bed, const System& system,
                           const RunResult& result);

// The output folder of a scene: --out, else [output] dir, else out/<run.name>.
std::filesystem::path output_dir(const Scene& scene, const std::string& cli_out);

}  // namespace cohpack
