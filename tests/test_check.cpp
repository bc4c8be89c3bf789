// `cohpack check`'s numbers (sim/check.hpp), typed, against hand computation for a mono iron bed.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <string>

#include "sim/check.hpp"
#include "sim/scene.hpp"

using namespace cohpack;

namespace {
Scene cohesive_scene(const std::string& extra_sets = "") {
  std::vector<std::string> sets = {"contact.cohesion=\"sjkr\"",
                                   "contact.cohesion_energy_density=3e5",
                                   "contact.van_der_waals=true", "contact.hamaker=21.1e-20"};
  if (!extra_sets.empty()) sets.push_back(extra_sets);
  return parse_scene(R"([run]
name = "c"
dt = 1e-8
t_end = 2e-3
[box]
lx = 1e-3
ly = 1e-3
lz = 2e-3
[particles]
count = 10
radius = 75e-6
[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
[contact]
model = "hertz"
)",
                     "c.toml", sets);
}

const CheckRow* row(const CheckReport& rep, const std::string& name) {
  for (const CheckRow& r : rep.rows)
    if (r.name == name) return &r;
  return nullptr;
}
}  // namespace

TEST_CASE("check: the typed numbers of a cohesive mono bed, by hand", "[check]") {
  const Scene sc = cohesive_scene();
  const double R = 75e-6, rho = 7870, g = 9.81;
  const CheckReport rep = check_scene(sc, 2e-3, R, R, R, 10);
  const SceneNumbers& n = rep.numbers;

  const double m = 4.0 / 3.0 * std::numbers::pi * R * R * R * rho;
  CHECK(n.m == Approx(m).epsilon(1e-14));
  CHECK(n.weight == Approx(m * g).epsilon(1e-14));
  // Floor: Hertz 4/3 Y* sqrt(R) d^(3/2) = m g with Y* = Y / (2 (1 - nu^2)) for equal materials.
  const double Y_star = 2e9 / (2 * (1 - 0.29 * 0.29));
  CHECK(n.Y_star == Approx(Y_star).epsilon(1e-14));
  const double d = std::pow(m * g / (4.0 / 3.0 * Y_star * std::sqrt(R)), 2.0 / 3.0);
  CHECK(n.d_rest == Approx(d).epsilon(1e-12));
  // SJKR: F = k A, A = pi a^2 of the lens of two spheres at centre distance r = 2R - d:
  // a^2 = R^2 - (r/2)^2.
  const double r = 2 * R - d;
  const double A = std::numbers::pi * (R * R - r * r / 4);
  REQUIRE(n.sjkr_force);
  CHECK(*n.sjkr_force == Approx(3e5 * A).epsilon(1e-9));
  // vdW between equal spheres at gap h << R: H R / (12 h^2), to relative order h / R (the law is
  // Hamaker's full sphere-sphere form).
  REQUIRE(n.vdw_force);
  CHECK(*n.vdw_force == Approx(21.1e-20 * R / (12 * 1e-10 * 1e-10)).epsilon(1e-5));
  REQUIRE(n.vdw_jump);
  CHECK(*n.vdw_jump == Approx(21.1e-20 * R / (12 * 1e-6 * 1e-6)).epsilon(3e-2));
  CHECK(*n.vdw_jump < 21.1e-20 * R / (12 * 1e-6 * 1e-6));
  CHECK(n.steps == 2e5);
  CHECK(n.cost() == 2e6);
  CHECK(n.impact_speed == Approx(std::sqrt(2 * g * 2e-3)).epsilon(1e-14));

  // The display rows are the numbers.
  REQUIRE(row(rep, "SJKR / weight"));
  CHECK(row(rep, "SJKR / weight")->value == *n.sjkr_force / n.weight);
  REQUIRE(row(rep, "vdW at h_min / weight"));
  CHECK(row(rep, "vdW at h_min / weight")->value == *n.vdw_force / n.weight);
  CHECK(row(rep, "steps to t_end")->value == n.steps);
}

TEST_CASE("check: without cohesion the cohesive numbers are absent", "[check]") {
  Scene sc = cohesive_scene();
  sc.contact.cohesion = Cohesion::None;
  sc.contact.van_der_waals = false;
  const CheckReport rep = check_scene(sc, 2e-3, 75e-6, 75e-6, 75e-6, 10);
  CHECK_FALSE(rep.numbers.sjkr_force);
  CHECK_FALSE(rep.numbers.vdw_force);
  CHECK_FALSE(rep.numbers.vdw_jump);
  CHECK(row(rep, "SJKR / weight") == nullptr);
  CHECK(row(rep, "vdW jump / weight") == nullptr);
}
