#include "sim/run.hpp"

#include "sim/text.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <sstream>

#include <toml++/toml.h>

#include "sim/analysis.hpp"
#include "sim/check.hpp"
#include "sim/fileio.hpp"
#include "sim/memory.hpp"
#include "sim/state_io.hpp"
#include "sim/text.hpp"

namespace cohpack {

const char* to_string(StopReason r) {
  switch (r) {
    case StopReason::TEnd:
      return "t_end";
    case StopReason::Settled:
      return "settled";
    case StopReason::Interrupted:
      return "interrupted";
    case StopReason::Failed:
      return "failed";
  }
  return "?";
}

const char* to_string(CheckpointKind k) {
  switch (k) {
    case CheckpointKind::Periodic:
      return "periodic";
    case CheckpointKind::Interrupted:
      return "interrupted";
    case CheckpointKind::Failed:
      return "failed";
  }
  return "?";
}

SolverParams solver_params(const Scene& scene, const Box& box) {
  SolverParams p;
  p.dt = scene.run.dt;
  p.gravity = scene.gravity;
  p.box = box;
  p.material = scene.material;
  p.normal = scene.contact.model;
  p.v_ch = scene.contact.characteristic_velocity;
  p.sjkr = scene.contact.cohesion == Cohesion::Sjkr;
  p.k_coh = scene.contact.cohesion_energy_density;
  p.vdw = scene.contact.van_der_waals;
  p.vdw_params = {scene.contact.hamaker, scene.contact.h_min, scene.contact.vdw_cutoff};
  p.rolling = scene.contact.rolling == Rolling::Cdt;
  p.wall_sjkr = scene.walls.cohesion;
  p.wall_vdw = scene.walls.van_der_waals;
  p.skin = scene.run.skin;
  p.threads = scene.run.threads;
  return p;
}

InitialBed make_initial_bed(const Scene& scene) {
  InitialBed bed;
  bed.box.lx = scene.box.lx;
  bed.box.ly = scene.box.ly;
  const std::string file = scene.file.string();
  if (scene.particles.initial_state) {
    bed.state = read_state_csv(*scene.particles.initial_state, scene.material.density);
    const RadiusStats r = radius_stats(bed.state.R);
    check_memory(
        estimate_memory(scene, double(bed.state.size()),
                        scene.box.lz ? *scene.box.lz
                                     : box_height_for_porosity(bed.state.R, bed.box.lx, bed.box.ly,
                                                               *scene.box.initial_porosity),
                        r.mean, r.max, false),
        file);
    if (scene.particles.count > 0 && std::size_t(scene.particles.count) != bed.state.size())
      throw SceneError(file, 0, "particles.count", std::to_string(scene.particles.count),
                       "the number of rows in " + scene.particles.initial_state->string() + " (" +
                           std::to_string(bed.state.size()) + ")");
    bed.radii = radius_stats(bed.state.R);
    bed.box.lz = scene.box.lz ? *scene.box.lz
                              : box_height_for_porosity(bed.state.R, bed.box.lx, bed.box.ly,
                                                        *scene.box.initial_porosity);
    // A settled state overlaps the walls slightly; only a centre outside the box is wrong.
    for (std::size_t i = 0; i < bed.state.size(); ++i) {
      const Vec3& x = bed.state.x[i];
      if (!(x.x() > 0 && x.y() > 0 && x.z() > 0 && x.x() < bed.box.lx && x.y() < bed.box.ly &&
            x.z() < bed.box.lz))
        throw InputError(scene.particles.initial_state->string() + ": particle id " +
                         std::to_string(bed.state.id[i]) + " at (" + general(x.x()) + ", " +
                         general(x.y()) + ", " + general(x.z()) +
                         ") has its centre outside the box " + general(bed.box.lx) + " x " +
                         general(bed.box.ly) + " x " + general(bed.box.lz) + " m");
    }
    return bed;
  }
  // Before the first allocation: 2e9 particles, or a box of 1e10 m, are refused at once.
  check_memory(estimate_memory(scene), file);
  Rng rng(scene.run.seed);
  const std::vector<double> radii = draw_radii(scene.particles, rng);
  bed.radii = radius_stats(radii);
  bed.box.lz = scene.box.lz ? *scene.box.lz
                            : box_height_for_porosity(radii, bed.box.lx, bed.box.ly,
                                                      *scene.box.initial_porosity);
  try {
    bed.state = insert_random(radii, bed.box, scene.material.density, rng);
  } catch (const InsertionError& e) {
    if (scene.box.initial_porosity)
      throw SceneError(file, 0, "box.initial_porosity", general(*scene.box.initial_porosity),
                       std::string("a looser bed: ") + e.what() +
                           " (random placement fills at most ~0.35 of the volume, so "
                           "initial_porosity should be >= ~0.65)");
    throw SceneError(file, 0, "box.lz", general(*scene.box.lz),
                     std::string("a taller box: ") + e.what());
  }
  bed.inserted = true;
  return bed;
}

namespace {
// `contacts`: those of the state's last force evaluation (the wall loads are theirs).
Sample sample(const System& sys, double v_mean, const std::vector<ContactRecord>& contacts) {
  Sample row;
  row.time = sys.time();
  row.step = sys.steps();
  row.energy = sys.energies();
  row.mean_speed = v_mean;
  row.contacts = sys.touching_count();
  row.coordination = analysis::mean_of(analysis::coordination_numbers(sys.state())).value_or(0);
  const State& s = sys.state();
  row.bed_height = analysis::bed_height(s, sys.params().box, 4.0 * s.mean_radius()).mean;
  row.wall_force = analysis::wall_forces(contacts);
  return row;
}
}  // namespace

namespace {
// The contacts of the current state, without advancing the system's tangential history (a force
// evaluation does, so it runs on a copy).
std::vector<ContactRecord> contacts_now(const System& sys) {
  System copy = sys;
  copy.set_record_contacts(true);
  copy.compute_forces();
  return copy.contacts();
}

std::string where(const System& sys) {
  return "at step " + std::to_string(sys.steps()) + " (t = " + general(sys.time()) + " s)";
}

// NaN/Inf anywhere, or a centre outside the box: the run has gone wrong.
std::string state_failure(const System& sys) {
  const State& s = sys.state();
  const Box& box = sys.params().box;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const bool finite = s.x[i].allFinite() && s.v[i].allFinite() && s.w[i].allFinite() &&
                        s.f[i].allFinite() && s.t[i].allFinite();
    if (!finite)
      return "particle id " + std::to_string(s.id[i]) + " has a non-finite state (NaN/Inf) " +
             where(sys) +
             ": the time step is probably too large for the stiffness (see cohpack "
             "check: dt / t_R)";
    const Vec3& x = s.x[i];
    if (x.x() < 0 || x.y() < 0 || x.z() < 0 || x.x() > box.lx || x.y() > box.ly || x.z() > box.lz)
      return "particle id " + std::to_string(s.id[i]) + " left the box at (" + general(x.x()) +
             ", " + general(x.y()) + ", " + general(x.z()) + ") " + where(sys) +
             ": it passed through a wall, so the time step is too large for the impact speed";
  }
  return {};
}

// The largest overlap exceeded max_overlap x R: name the pair (from a non-advancing re-evaluation).
std::string overlap_failure(const System& sys, double limit) {
  const std::vector<ContactRecord> contacts = contacts_now(sys);
  const State& s = sys.state();
  const ContactRecord* worst = nullptr;
  double worst_ratio = 0;
  for (const ContactRecord& c : contacts) {
    const double R = c.j >= 0 ? std::min(s.R[c.i], s.R[std::size_t(c.j)]) : s.R[c.i];
    if (c.d / R > worst_ratio) {
      worst_ratio = c.d / R;
      worst = &c;
    }
  }
  std::string who = "a contact";
  if (worst)
    who = "particle id " + std::to_string(s.id[worst->i]) + " and " +
          (worst->j >= 0 ? "particle id " + std::to_string(s.id[std::size_t(worst->j)])
                         : "wall " + std::to_string(-1 - worst->j));
  return who + " overlap by " + general(sys.max_overlap_ratio()) +
         " R (limit run.max_overlap = " + general(limit) + ") " + where(sys) +
         ": the time step is too large for the impact, or the material too soft for its load";
}

// Warn once when the fastest particle's Hertz contact spans < 10 steps, or the skin is crossed in
// < 10 steps (a neighbour-list rebuild nearly every step).
void speed_warnings(const System& sys, RunObserver& observer, bool& warned_contact_time,
                    bool& warned_skin) {
  const State& s = sys.state();
  double v_max = 0;
  for (const Vec3& v : s.v) v_max = std::max(v_max, v.norm());
  if (v_max <= 0) return;
  const SolverParams& p = sys.params();
  const double dt = p.dt;
  if (!warned_contact_time) {
    const double R = s.min_radius();
    const double m = sphere_mass(p.material.density, R);
    const double t_c = hertz_contact_time(
        0.5 * R, 0.5 * m, effective_youngs_modulus(p.material, p.material), 2.0 * v_max);
    if (t_c < 10.0 * dt) {
      observer.on_warning("the fastest particle (" + general(v_max) + " m/s) " + where(sys) +
                          " makes Hertz contacts of " + general(t_c) + " s, only " +
                          general(t_c / dt) + " steps: results may be inaccurate");
      warned_contact_time = true;
    }
  }
  if (!warned_skin && v_max * dt * 10.0 > 0.5 * sys.skin()) {
    observer.on_warning("the fastest particle (" + general(v_max) + " m/s) " + where(sys) +
                        " crosses half the skin (" + general(sys.skin()) +
                        " m) in under 10 steps: raise run.skin");
    warned_skin = true;
  }
}
}  // namespace

namespace {
// The series of runs made before the wall columns: a resume keeps their rows, those columns empty.
const char* const kTimeSeriesHeaderNoWalls =
    "t,step,kinetic,rotational,potential,elastic_normal,elastic_tangential,dissipated,"
    "cohesion_work,total,mean_speed,contacts,coordination,bed_height\n";
const std::string kTimeSeriesHeader = [] {
  std::string h = kTimeSeriesHeaderNoWalls;
  h.pop_back();
  for (const char* w : analysis::kWallNames)
    for (const char* c : {"x", "y", "z"}) h += std::string(",wall_") + w + "_f" + c;
  return h + "\n";
}();
constexpr const char* kNoWallFields = ",,,,,,,,,,,,,,,,,,";  // 18 empty fields
}  // namespace

TimeSeriesWriter::TimeSeriesWriter(const std::filesystem::path& file,
                                   const std::filesystem::path& write_to)
    : file_(file), write_to_(write_to.empty() ? file : write_to) {}

void TimeSeriesWriter::on_resume(const ResumePoint& r) {
  // Keep the header and the regular rows up to the checkpoint; later rows (and a row written
  // when the run stopped between samples) are redone by the resumed run.
  std::string kept = kTimeSeriesHeader;
  std::ifstream in(file_);
  std::string line;
  bool header = true, no_walls = false;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      no_walls = line + "\n" == kTimeSeriesHeaderNoWalls;
      continue;
    }
    const std::size_t comma = line.find(',');
    if (comma == std::string::npos || in.eof()) break;  // a cut last line (no newline)
    long long step = -1;
    if (std::sscanf(line.c_str() + comma + 1, "%lld", &step) != 1) break;
    if (step > r.step) break;
    if (step % std::max<std::int64_t>(1, r.sample_every) == 0)
      kept += line + (no_walls ? kNoWallFields : "") + "\n";
  }
  in.close();
  write_file_atomic(file_, kept);
  out_ = std::make_unique<std::ofstream>(file_, std::ios::app);
  if (!*out_) throw OutputError("cannot write " + file_.string());
}

void check_series_resumable(const std::filesystem::path& file, std::int64_t step,
                            std::int64_t sample_every) {
  const std::int64_t every = std::max<std::int64_t>(1, sample_every);
  const std::int64_t last = step / every * every;
  const std::string needs = "the checkpoint is at step " + std::to_string(step) +
                            ", so the series needs a row every " + std::to_string(every) +
                            " steps from step 0 through step " + std::to_string(last);
  const std::string advice =
      ": it was changed since the run stopped; resuming would splice two series (restore it, or "
      "start the run anew)";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    throw InputError(file.string() + ": missing; " + needs + advice);
  std::ifstream in(file);
  std::string line;
  if (!std::getline(in, line) ||
      (line + "\n" != kTimeSeriesHeader && line + "\n" != kTimeSeriesHeaderNoWalls))
    throw InputError(file.string() + ": does not start with the time-series header; " + needs +
                     advice);
  // The same rows TimeSeriesWriter::on_resume keeps: regular ones, up to the checkpoint.
  std::int64_t expected = 0;
  while (expected <= last && std::getline(in, line)) {
    if (in.eof()) break;  // a cut last line (no newline)
    long long row = -1;
    const std::size_t comma = line.find(',');
    if (comma == std::string::npos || std::sscanf(line.c_str() + comma + 1, "%lld", &row) != 1)
      break;
    if (row > step) break;
    if (row % every != 0) continue;
    if (row != expected) break;
    expected += every;
  }
  if (expected <= last)
    throw InputError(file.string() + ": " +
                     (expected == 0
                          ? std::string("no row at step 0")
                          : "rows through step " + std::to_string(expected - every) + " only") +
                     "; " + needs + advice);
}

void TimeSeriesWriter::on_sample(const Sample& s) {
  if (!out_) {
    out_ = std::make_unique<std::ofstream>(write_to_, std::ios::trunc);
    if (!*out_) throw OutputError("cannot write " + file_.string());
    *out_ << kTimeSeriesHeader;
  }
  char buf[512];
  const Energies& e = s.energy;
  std::snprintf(buf, sizeof buf,
                "%.10g,%lld,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.6g,%zu,%.6g,%.8g",
                s.time, (long long)s.step, e.kinetic, e.rotational, e.potential, e.elastic_normal,
                e.elastic_tangential, e.dissipated, e.cohesion_work, e.total(), s.mean_speed,
                s.contacts, s.coordination, s.bed_height);
  std::string row = buf;
  for (const Vec3& f : s.wall_force) {
    std::snprintf(buf, sizeof buf, ",%.10g,%.10g,%.10g", f.x(), f.y(), f.z());
    row += buf;
  }
  *out_ << row << '\n';
  out_->flush();
  if (!*out_) throw OutputError("cannot write " + file_.string() + " (disk full?)");
}

double nominal_time(std::int64_t step, double dt) {
  // dt = m x 10^-d with m an integer: its shortest decimal form has d decimals.
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, dt, std::chars_format::scientific);
  const std::string text(buf, r.ptr);
  const std::size_t e = text.find('e');
  const std::size_t dot = text.find('.');
  const int fraction = dot == std::string::npos || dot > e ? 0 : int(e - dot - 1);
  const int d = fraction - std::atoi(text.c_str() + e + 1);
  const double product = double(step) * dt;
  if (d < 0 || d > 22) return product;
  const double scale = std::pow(10.0, d);
  const double m = std::round(dt * scale);
  const double n = double(step) * m;  // exact while below 2^53
  if (!(n < 9007199254740992.0)) return product;
  return n / scale;
}

RunResult run_simulation(const Scene& scene, System& sys, RunObserver& observer,
                         const RunOptions& options) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const double dt = sys.params().dt;  // the System's, from scene.run.dt through solver_params
  const std::int64_t first_step = sys.steps();
  // The scene loader refuses step counts out of [1, kMaxSteps]; a Scene made otherwise is checked
  // here too, before anything is written (no out-of-range double -> integer conversion).
  const auto steps_of = [&](const char* key, double duration, std::int64_t least) {
    const std::optional<std::int64_t> n = step_count(duration, dt);
    if (!n || *n < least)
      throw SceneError(scene.file.string(), 0, key, general(duration),
                       "a duration of " + std::to_string(least) + " to " +
                           std::to_string(kMaxSteps) + " steps of run.dt = " + general(dt) +
                           " s (here " + general(duration / dt) + " steps)");
    return *n;
  };
  const std::int64_t last_step = steps_of("run.t_end", scene.run.t_end, 1);
  const std::int64_t frame_steps =
      scene.output.every > 0
          ? std::max<std::int64_t>(1, steps_of("output.every", scene.output.every, 0))
          : 0;
  const std::int64_t settle_every = std::max<std::int64_t>(1, scene.run.settle_check_every);
  const double N = double(sys.state().size());

  LoopState loop = options.resume ? *options.resume : LoopState{};
  if (options.resume) ++loop.segments;
  int frame = int(loop.frame_times.size());
  std::int64_t last_frame_step = -1;  // the step of this segment's last regular frame
  std::int64_t recorded_step = -1;    // the last step this segment recorded the contacts of
  const auto emit = [&](bool final, const std::vector<ContactRecord>& contacts) {
    const double t = nominal_time(sys.steps(), dt);
    ObservedFrame snap;
    if (final && sys.steps() == last_frame_step) {
      snap.frame = frame - 1;  // the run stopped on a frame step: that frame becomes the final one
    } else {
      snap.frame = frame++;
      if (!final) loop.frame_times.push_back(t);
    }
    if (!final) last_frame_step = sys.steps();
    snap.time = t;
    snap.step = sys.steps();
    snap.final = final;
    snap.state = &sys.state();
    snap.contacts = &contacts;
    snap.box = sys.params().box;
    snap.params = &sys.params();
    observer.on_frame(snap);
  };
  const auto elapsed = [&] { return std::chrono::duration<double>(clock::now() - t0).count(); };
  const auto save = [&](CheckpointKind kind) {
    if (!options.checkpoint) return;
    LoopState now = loop;
    now.steps_before = loop.steps_before + (sys.steps() - first_step);
    now.wall_before = loop.wall_before + elapsed();
    options.checkpoint(sys, now, kind);
  };
  if (options.resume) {
    // The restored System already holds the forces of its step: no evaluation, no frame 0.
    observer.on_resume({sys.steps(), settle_every, loop.frame_times});
  } else {
    // Frames and samples need the contact list of the last force evaluation: it is recorded at
    // their steps only (recording does not change the results, see System).
    sys.set_record_contacts(true);
    sys.compute_forces();
    recorded_step = sys.steps();
    emit(false, sys.contacts());
    sys.set_record_contacts(false);
    observer.on_sample(sample(sys, sys.mean_speed(), sys.contacts()));
  }

  RunResult res;
  bool& armed = loop.settle_armed;  // the settle test starts once the bed has moved
  bool& warned_contact_time = loop.warned_contact_time;
  bool& warned_skin = loop.warned_skin;
  // The rate (and so the ETA) is measured from the first step: frame 0 and its render are set-up.
  auto last_report = clock::now();
  auto last_checkpoint = t0;
  std::int64_t last_report_step = sys.steps();
  while (true) {
    if (sys.steps() >= last_step) {
      res.stop = StopReason::TEnd;
      res.message = "reached t_end = " + general(scene.run.t_end) + " s";
      break;
    }
    if (options.interrupt && options.interrupt->load()) {
      res.stop = StopReason::Interrupted;
      res.message = "interrupted by a signal";
      break;
    }
    const std::int64_t next = sys.steps() + 1;
    const bool frame_step = frame_steps > 0 && next % frame_steps == 0 && next < last_step;
    // Sample steps too: their wall loads are the forces the solver applied at that step.
    const bool record = frame_step || next == last_step || next % settle_every == 0;
    sys.set_record_contacts(record);
    sys.step();
    if (record) recorded_step = sys.steps();
    if (frame_step) emit(false, sys.contacts());
    if (sys.max_overlap_ratio() > scene.run.max_overlap) {
      // A particle that went through a wall in one step is the more telling report.
      res.stop = StopReason::Failed;
      res.message = state_failure(sys);
      if (res.message.empty()) res.message = overlap_failure(sys, scene.run.max_overlap);
      break;
    }

    if (sys.steps() % settle_every == 0) {
      if (const std::string bad = state_failure(sys); !bad.empty()) {
        res.stop = StopReason::Failed;
        res.message = bad;
        break;
      }
      const double v_mean = sys.mean_speed();
      observer.on_sample(sample(sys, v_mean, sys.contacts()));
      speed_warnings(sys, observer, warned_contact_time, warned_skin);
      if (scene.run.settle_speed > 0) {
        if (v_mean > scene.run.settle_speed)
          armed = true;
        else if (armed) {
          res.stop = StopReason::Settled;
          res.message = "settled: mean speed " + general(v_mean) + " m/s < settle_speed " +
                        general(scene.run.settle_speed) + " m/s at t = " + general(sys.time()) +
                        " s";
          break;
        }
      }
      const auto now = clock::now();
      const double since = std::chrono::duration<double>(now - last_report).count();
      if (since >= options.progress_interval) {
        Progress p;
        p.time = sys.time();
        p.t_end = scene.run.t_end;
        p.step = sys.steps();
        p.steps_per_second = double(sys.steps() - last_report_step) / since;
        p.particle_steps_per_second = p.steps_per_second * N;
        p.eta_seconds = double(last_step - sys.steps()) / std::max(p.steps_per_second, 1e-30);
        p.kinetic_energy = sys.kinetic_energy();
        p.mean_speed = v_mean;
        p.contacts = sys.touching_count();
        p.max_overlap_ratio = sys.max_overlap_ratio();
        observer.on_progress(p);
        last_report = now;
        last_report_step = sys.steps();
      }
      if (options.checkpoint_every > 0 &&
          std::chrono::duration<double>(now - last_checkpoint).count() >=
              options.checkpoint_every) {
        save(CheckpointKind::Periodic);
        last_checkpoint = clock::now();
      }
    }
  }
  if (res.stop == StopReason::Interrupted) save(CheckpointKind::Interrupted);
  if (res.stop == StopReason::Failed) save(CheckpointKind::Failed);
  // The final sample and frame show the contacts of the last step. A run stopped early did not
  // record them (unless it stopped on a frame or sample step); a force evaluation advances the
  // tangential history, so re-evaluate on a copy.
  res.final_contacts = sys.steps() == recorded_step ? sys.contacts() : contacts_now(sys);
  if (sys.steps() % settle_every != 0)
    observer.on_sample(sample(sys, sys.mean_speed(), res.final_contacts));
  emit(true, res.final_contacts);
  sys.set_record_contacts(false);

  res.steps = loop.steps_before + (sys.steps() - first_step);
  res.time = sys.time();
  res.wall_seconds = loop.wall_before + elapsed();
  res.segments = loop.segments;
  res.particle_steps_per_second =
      res.wall_seconds > 0 ? double(res.steps) * N / res.wall_seconds : 0.0;
  res.threads = sys.threads();
  return res;
}

nlohmann::json run_summary(const Scene& scene, const InitialBed& bed, const System& sys,
                           const RunResult& r) {
  nlohmann::json j;
  {
    std::ostringstream js;
    js << toml::json_formatter{toml::parse(scene.resolved_toml)};
    j["inputs"] = nlohmann::json::parse(js.str());
  }
  j["inputs"]["scene_file"] = scene.file.string();
  j["bed"] = {{"particles", sys.state().size()},
              {"box", {bed.box.lx, bed.box.ly, bed.box.lz}},
              {"radius_mean", bed.radii.mean},
              {"radius_std", bed.radii.std},
              {"radius_min", bed.radii.min},
              {"radius_max", bed.radii.max},
              {"inserted", bed.inserted},
              {"seed", scene.run.seed},
              {"skin", sys.skin()}};
  j["run"] = {{"steps", r.steps},
              {"time", r.time},
              {"stop_reason", to_string(r.stop)},
              {"stop_message", r.message},
              {"wall_seconds", r.wall_seconds},
              {"particle_steps_per_second", r.particle_steps_per_second},
              {"threads", r.threads},
              {"segments", r.segments},
              {"neighbour_builds", sys.neighbours().builds()},
              {"contacts", sys.touching_count()},
              {"mean_speed", sys.mean_speed()},
              {"kinetic_energy", sys.kinetic_energy()}};
  return j;
}

std::filesystem::path output_dir(const Scene& scene, const std::string& cli_out) {
  if (!cli_out.empty()) return cli_out;
  if (scene.output.dir) return *scene.output.dir;
  return std::filesystem::path("out") / scene.run.name;
}

}  // namespace cohpack
