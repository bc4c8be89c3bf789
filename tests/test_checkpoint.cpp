// Checkpoint and restart: a run stopped at any step and resumed from its checkpoint ends
// bit-identical to an uninterrupted run; damaged checkpoints are rejected.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "sim/checkpoint.hpp"
#include "sim/fileio.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"

using namespace cohpack;
namespace fs = std::filesystem;

namespace {

// 80 soft spheres with every history-carrying piece on: SJKR, vdW, CDT, walls; a 4 ms fall.
std::string scene_text(const char* model) {
  return std::string(R"([run]
name = "ckpt"
dt = 2e-7
t_end = 4e-3
seed = 5
settle_check_every = 250

[box]
lx = 1.0e-3
ly = 1.0e-3
initial_porosity = 0.8

[particles]
count = 80
distribution = "gaussian"
radius = 75e-6
sigma = 7e-6

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
model = ")") +
         model + R"("
cohesion = "sjkr"
cohesion_energy_density = 0.28
van_der_waals = true
hamaker = 21.1e-20
rolling = "cdt"

[output]
every = 1e-3
)";
}

// Raises the interrupt flag at the first sample at or after a given step.
class StopAt : public RunObserver {
 public:
  StopAt(std::int64_t step, std::atomic<bool>& flag) : step_(step), flag_(flag) {}
  void on_sample(const Sample& s) override {
    if (s.step >= step_) flag_.store(true);
  }

 private:
  std::int64_t step_;
  std::atomic<bool>& flag_;
};

template <class T, class A, class B>
bool same_bits(const std::vector<T, A>& a, const std::vector<T, B>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

struct Run {
  Scene scene;
  InitialBed bed;
};

Run prepare(const char* model, int threads) {
  Run r{parse_scene(scene_text(model), "ckpt.toml"), {}};
  r.scene.run.threads = threads;
  r.bed = make_initial_bed(r.scene);
  return r;
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("cohpack_ckpt_" + std::to_string(getpid()) + "_" + name);
}

}  // namespace

TEST_CASE("checkpoint: interrupted and resumed runs end bit-identical", "[checkpoint]") {
  const char* model = GENERATE("hertz", "hooke");
  const int threads = GENERATE(1, 2);
  CAPTURE(model, threads);
  Run ref = prepare(model, threads);
  System whole(solver_params(ref.scene, ref.bed.box), ref.bed.state);
  RunObserver quiet;
  const RunResult full = run_simulation(ref.scene, whole, quiet);
  REQUIRE(full.stop == StopReason::TEnd);
  REQUIRE(whole.touching_count() > 10);  // the bed is in contact: history matters

  // Stop twice, each time through a checkpoint file, at steps that are not sample steps' ends
  // of anything in particular (the flag is seen at the top of the next step).
  Run run = prepare(model, threads);
  auto sys = std::make_unique<System>(solver_params(run.scene, run.bed.box), run.bed.state);
  const fs::path file = temp_file(std::string(model) + std::to_string(threads) + ".bin");
  std::optional<LoopState> resume;
  int segments = 0;
  for (std::int64_t stop_at : {std::int64_t(5250), std::int64_t(12000), std::int64_t(1) << 40}) {
    std::atomic<bool> flag{false};
    StopAt stopper(stop_at, flag);
    RunOptions opts;
    opts.interrupt = &flag;
    opts.resume = resume ? &*resume : nullptr;
    opts.checkpoint = [&](const System& s, const LoopState& loop, CheckpointKind kind) {
      CHECK(kind == CheckpointKind::Interrupted);
      write_checkpoint(file, {kind, "ckpt-run", run.scene.resolved_toml, run.bed.box,
                              run.bed.inserted, s.threads(), s.snapshot(), loop});
    };
    const RunResult r = run_simulation(run.scene, *sys, stopper, opts);
    ++segments;
    if (r.stop == StopReason::TEnd) break;
    REQUIRE(r.stop == StopReason::Interrupted);
    // Throw the solver away and rebuild it from the file alone.
    Checkpoint ck = read_checkpoint(file);
    CHECK(ck.system.steps == sys->steps());
    CHECK(ck.run_id == "ckpt-run");
    const Scene scene = parse_scene(ck.resolved_toml, "ckpt.toml");
    SolverParams p = solver_params(scene, ck.box);
    p.threads = ck.threads;
    sys = std::make_unique<System>(p, ck.system.state);
    sys->restore(ck.system);
    resume = ck.loop;
  }
  REQUIRE(segments == 3);
  CHECK(sys->steps() == whole.steps());
  CHECK(same_bits(sys->state().x, whole.state().x));
  CHECK(same_bits(sys->state().v, whole.state().v));
  CHECK(same_bits(sys->state().w, whole.state().w));
  CHECK(same_bits(sys->neighbours().history, whole.neighbours().history));
  CHECK(sys->energies().dissipated == whole.energies().dissipated);
  fs::remove(file);
}

TEST_CASE("checkpoint: damaged files are rejected naming the file", "[checkpoint]") {
  Run run = prepare("hertz", 1);
  System sys(solver_params(run.scene, run.bed.box), run.bed.state);
  for (int k = 0; k < 200; ++k) sys.step();
  const fs::path file = temp_file("damaged.bin");
  LoopState loop;
  loop.frame_times = {0.0};
  write_checkpoint(file, {CheckpointKind::Periodic, "20250102T030405Z-0123456789abcdef",
                          run.scene.resolved_toml, run.bed.box, true, 1, sys.snapshot(), loop});
  std::string good;
  {
    std::ifstream in(file, std::ios::binary);
    good.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const Checkpoint back = read_checkpoint(file);
  CHECK(back.system.steps == 200);
  CHECK(back.run_id == "20250102T030405Z-0123456789abcdef");
  CHECK(back.loop.frame_times == loop.frame_times);
  CHECK(same_bits(back.system.state.x, sys.state().x));

  const auto rejected = [&](const std::string& bytes, const std::string& why) {
    write_file_atomic(file, bytes);
    try {
      read_checkpoint(file);
      FAIL("accepted a damaged checkpoint: " << why);
    } catch (const InputError& e) {
      const std::string msg = e.what();
      CHECK(msg.find(file.string()) != std::string::npos);
      CHECK(msg.find(why) != std::string::npos);
    }
  };
  rejected(good.substr(0, good.size() / 2), "checksum");       // cut short
  rejected(good.substr(0, 10), "not a cohpack checkpoint");    // hardly anything
  rejected("scene = 1\n" + good, "not a cohpack checkpoint");  // another file
  std::string flipped = good;
  flipped[flipped.size() / 3] ^= 0x10;
  rejected(flipped, "checksum");
  std::string version = good;
  version[19] = 9;  // the format version follows the 19-byte header line
  rejected(version, "format version 9");
  version[19] = 1;  // the format before the run id
  rejected(version, "format version 1, written by an older cohpack (without a run id)");
  fs::remove(file);
  CHECK_THROWS_AS(read_checkpoint(file), InputError);
}
