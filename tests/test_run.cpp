// The run loop's small pieces: the nominal time written for a step; the progress rate.
#include <catch2/catch.hpp>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "sim/run.hpp"

using namespace cohpack;

namespace {
std::string shortest(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}
}  // namespace

TEST_CASE("nominal_time: step x dt rounded to dt's decimals", "[run]") {
  // The product itself is 0.013999999999999999 and 0.20000000000000001 or worse.
  CHECK(shortest(140000 * 1e-7) != "0.014");
  CHECK(shortest(nominal_time(140000, 1e-7)) == "0.014");
  CHECK(nominal_time(140000, 1e-7) == 0.014);
  CHECK(nominal_time(20000000, 1e-8) == 0.2);
  CHECK(shortest(nominal_time(123456789, 1e-8)) == "1.23456789");
  CHECK(nominal_time(3, 2.5e-8) == 7.5e-8);
  CHECK(nominal_time(33333, 3e-8) == 0.00099999);  // not a multiple of 1e-3: the true time
  CHECK(nominal_time(7, 0.25) == 1.75);
  CHECK(nominal_time(0, 1e-8) == 0.0);
  for (std::int64_t k = 1; k <= 200; ++k) {
    INFO(k);
    CHECK(nominal_time(k * 100000, 1e-8) == double(k) / 1000);
  }
  // A dt with more digits than a double's decimals keeps the plain product.
  CHECK(nominal_time(3, 1.0 / 3.0) == 3 * (1.0 / 3.0));
}

namespace {
// Slow at frame 0 (as a first render is), recording the progress reports' rates.
class SlowStart : public RunObserver {
 public:
  void on_frame(const ObservedFrame& s) override {
    if (s.frame == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  }
  void on_progress(const Progress& p) override { rates.push_back(p.steps_per_second); }
  std::vector<double> rates;
};
}  // namespace

TEST_CASE("run: the first progress report's rate leaves out the set-up before the first step",
          "[run]") {
  Scene scene = parse_scene(R"([run]
name = "rate"
dt = 2e-7
t_end = 1.0
settle_check_every = 50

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
rolling_friction = 0

[contact]
model = "hooke"
)",
                            "rate.toml");
  const InitialBed bed = make_initial_bed(scene);
  System sys(solver_params(scene, bed.box), bed.state);
  SlowStart obs;
  std::atomic<bool> stop{false};
  RunOptions opt;
  opt.interrupt = &stop;
  opt.progress_interval = 0.3;
  struct Stopper : RunObserver {
    SlowStart& inner;
    std::atomic<bool>& flag;
    Stopper(SlowStart& i, std::atomic<bool>& f) : inner(i), flag(f) {}
    void on_frame(const ObservedFrame& s) override { inner.on_frame(s); }
    void on_progress(const Progress& p) override {
      inner.on_progress(p);
      if (inner.rates.size() >= 4) flag.store(true);
    }
  } stopper(obs, stop);
  run_simulation(scene, sys, stopper, opt);
  REQUIRE(obs.rates.size() >= 4);
  std::vector<double> later(obs.rates.begin() + 1, obs.rates.end());
  std::sort(later.begin(), later.end());
  // Counting the 1.5 s at frame 0 in the first 0.3 s interval would make it ~6x slower.
  CHECK(obs.rates.front() > 0.5 * later[later.size() / 2]);
}
