// The energy account of a settling bed: dissipation and cohesion work are accumulated step by
// step from the contact powers, so kinetic + potential + elastic + dissipated - cohesion work must
// stay constant up to the integrator's error, which falls with dt.
#include <catch2/catch.hpp>

#include "sim/insertion.hpp"
#include "sim/system.hpp"

using namespace cohpack;

namespace {

struct Balance {
  double drift;        // |E_total(end) - E_total(0)| [J]
  double dissipated;   // [J]
  double kinetic_end;  // [J]
};

Balance settle(NormalModel model, double dt, bool cohesion) {
  ParticlesConfig pc;
  pc.count = 150;
  pc.distribution = Distribution::Uniform;
  pc.radius = 75e-6;
  pc.width = 20e-6;
  Rng rng(11);
  const std::vector<double> radii = draw_radii(pc, rng);
  SolverParams p;
  p.dt = dt;
  p.box = {1.0e-3, 1.0e-3, box_height_for_porosity(radii, 1.0e-3, 1.0e-3, 0.8)};
  p.material = {7870, 2e9, 0.29, 0.75, 0.42, 2e-4};
  p.normal = model;
  p.rolling = true;
  p.sjkr = cohesion;
  p.wall_sjkr = cohesion;
  p.k_coh = 3e4;  // strong enough to matter: SJKR ~ 1e-3 of the weight per contact
  System sys(p, insert_random(radii, p.box, p.material.density, rng));
  const Energies e0 = sys.energies();
  const auto steps = std::int64_t(6e-3 / dt);
  for (std::int64_t k = 0; k < steps; ++k) sys.step();
  const Energies e = sys.energies();
  return {std::abs(e.total() - e0.total()), e.dissipated, e.kinetic};
}

}  // namespace

TEST_CASE("energy: the balance of a non-cohesive bed closes and converges with dt", "[energy]") {
  for (NormalModel model : {NormalModel::Hertz, NormalModel::Hooke}) {
    INFO("model " << to_string(model));
    const Balance coarse = settle(model, 4e-8, false);
    const Balance fine = settle(model, 2e-8, false);
    INFO("drift/dissipated: dt 4e-8 " << coarse.drift / coarse.dissipated << ", dt 2e-8 "
                                      << fine.drift / fine.dissipated);
    // Something happened: the bed fell and lost energy in contacts.
    REQUIRE(fine.dissipated > 1e-11);
    // Closed to ~1% of what was dissipated at ~100 steps per contact ...
    CHECK(fine.drift < 0.015 * fine.dissipated);
    // ... and the error is the integrator's: first order in dt.
    CHECK(fine.drift < 0.7 * coarse.drift);
  }
}

TEST_CASE("energy: cohesion work enters the balance", "[energy]") {
  const Balance coarse = settle(NormalModel::Hooke, 4e-8, true);
  const Balance fine = settle(NormalModel::Hooke, 2e-8, true);
  INFO("drift/dissipated: " << coarse.drift / coarse.dissipated << ", "
                            << fine.drift / fine.dissipated);
  CHECK(fine.drift < 0.015 * fine.dissipated);
  CHECK(fine.drift < 0.7 * coarse.drift);
}
