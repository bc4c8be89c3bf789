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
