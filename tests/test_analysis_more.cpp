// The packing analysis past the paper, against known answers: rattlers (force-bearing contacts,
// the recursive rule), wall loads (the solver's own forces: sum over the walls = minus the sum of
// the particles' net contact forces, a resting column's floor carries its weight), the normal
// fabric (a column, a square layer), the force balance and the stress profile beside the
// hydrostatic and Janssen lines (a column's profile is hydrostatic; the fit recovers K).
#include <unistd.h>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sim/analysis.hpp"
#include "sim/material.hpp"
#include "sim/run.hpp"
#include "sim/scene.hpp"
#include "sim/state_io.hpp"
#include "sim/system.hpp"

namespace fs = std::filesystem;
using namespace cohpack;
using namespace cohpack::analysis;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("cohpack_test_analysis_more_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A touching contact record of i on j (j < 0: -1 - wall) with the net normal force `net`
// (F_n - F_coh, compression > 0) along n.
ContactRecord touching(std::uint32_t i, std::int32_t j, double net, const Vec3& n = Vec3::UnitZ(),
                       double F_coh = 0.0) {
  return {i, j, Vec3::Zero(), n, net + F_coh, Vec3::Zero(), F_coh, 1e-9};
}

// N equal spheres stacked on the floor of a 2R x 2R column (0: the bottom), and the contact
// records of the column at rest: each pair carries the weight above it, plus a vdW attraction
// balanced by the normal law (which must cancel out of every load).
struct Column {
  double R = 5e-5, rho = 7870, g = 9.81;
  int N = 5;
  State s;
  std::vector<ContactRecord> c;
  Box box{2 * R, 2 * R, 40 * R};
  double m() const { return s.m[0]; }
  Column() {
    for (int k = 0; k < N; ++k) s.add(k, Vec3(R, R, R + 2 * R * k), R, rho);
    const double W = m() * g, F_att = 1.3e-4;
    for (int k = 0; k + 1 < N; ++k) {
      const double load = double(N - 1 - k) * W;
      c.push_back({std::uint32_t(k + 1), std::int32_t(k), Vec3(R, R, 2 * R * (k + 1)),
                   Vec3::UnitZ(), load + F_att, Vec3::Zero(), F_att, 0.0});
    }
    c.push_back({0, -5, Vec3(R, R, 0), Vec3::UnitZ(), double(N) * W, Vec3::Zero(), 0.0, 0.0});
    for (int k = 0; k < N; ++k) s.f[std::size_t(k)] = Vec3(0, 0, W);  // at rest: F_i = -m g
  }
};

// A cohesive frictional material (the demo's, softer dissipation) and its solver parameters.
SolverParams cohesive_params(const Box& box) {
  SolverParams p;
  p.dt = 2e-8;
  p.box = box;
  p.material = Material{7870, 2e9, 0.29, 0.3, 0.42, 2e-4};
  p.sjkr = true;
  p.k_coh = 0.28;
  p.vdw = true;
  p.vdw_params = {21.1e-20, 1e-10, 1e-6};
  p.rolling = true;
  p.wall_sjkr = true;
  return p;
}

}  // namespace

TEST_CASE("rattlers: force-bearing contacts, walls included, tension counts", "[analysis]") {
  // 0 rests on the floor and carries 1; 1 hangs 6 below it by cohesion (tension); 2 touches 1
  // with a negligible force; 3 is alone; 4 and 5 attract across a vdW gap (no contact).
  State s;
  for (int k = 0; k < 7; ++k) s.add(k, Vec3(1e-3 * (k + 1), 1e-3, 1e-3), 5e-5, 7870);
  std::vector<ContactRecord> c = {touching(0, -5, 10.0), touching(1, 0, 5.0), touching(2, 1, 1e-6),
                                  touching(6, 1, -4.0, Vec3::UnitZ(), 5.0)};
  ContactRecord gap = touching(4, 5, -3.0, Vec3::UnitX(), 3.0);
  gap.d = -1e-9;
  c.push_back(gap);
  const Rattlers r = find_rattlers(s, c);
  CHECK_THAT(r.threshold, WithinRel(1e-3 * (10 + 5 + 1e-6 + 4) / 4, 1e-14));
  CHECK(r.force_bearing == std::vector<int>{2, 2, 0, 0, 0, 0, 1});
  CHECK(r.rattler == std::vector<std::uint8_t>{0, 0, 1, 1, 1, 1, 0});
  CHECK(r.count == 4);
  CHECK_THAT(r.fraction, WithinRel(4.0 / 7, 1e-15));
  RattlerRule two;
  two.min_contacts = 2;
  CHECK(find_rattlers(s, c, two).rattler == std::vector<std::uint8_t>{0, 0, 1, 1, 1, 1, 1});
  // Through analyze(): the fractions below 1, 2, 4 and the coordination of the others.
  const Analysis a = analyze(s, &c, Box{1e-2, 1e-2, 1e-2});
  CHECK(a.rattlers.rattler == r.rattler);
  CHECK_THAT(a.rattler_fraction_below[0].value(), WithinRel(4.0 / 7, 1e-15));
  CHECK_THAT(a.rattler_fraction_below[1].value(), WithinRel(5.0 / 7, 1e-15));
  CHECK(a.rattler_fraction_below[2].value() == 1.0);
  const nlohmann::json j = to_json(a);
  CHECK(j["coordination"]["rattlers"] == 4);
  CHECK_THAT(j["coordination"]["rattler_fraction"].get<double>(), WithinRel(4.0 / 7, 1e-15));
  CHECK_THAT(j["coordination"]["rattler_fraction_below"]["2"].get<double>(),
             WithinRel(5.0 / 7, 1e-15));
  CHECK(j["coordination"]["rattler_rule"]["min_contacts"] == 1);
  // The spheres are 1 mm apart: coordination 0 for all, so 0 without the rattlers too.
  CHECK(j["coordination"]["mean_without_rattlers"].get<double>() == 0.0);
  // Without contact data the rattlers are unknown, not none.
  const nlohmann::json none = to_json(analyze(s, nullptr, Box{1e-2, 1e-2, 1e-2}));
  CHECK(none["coordination"]["rattler_fraction"].is_null());
  CHECK(none["coordination"]["rattler_fraction_below"].is_null());
  // A bed without any contact is all rattlers.
  CHECK(find_rattlers(s, {}).fraction == 1.0);
}

TEST_CASE("rattlers: recursive removal takes a chain apart from its free end", "[analysis]") {
  // Floor - 0 - 1 - 2, a chain: with fewer than 2 contacts only the end (2) qualifies; taken
  // out, 1 is left with one, then 0 with the floor alone. 3 and 4 sit on the floor side by
  // side: two contacts each, they stay.
  State s;
  for (int k = 0; k < 5; ++k) s.add(k, Vec3(1e-4, 1e-4, 1e-4 * (2 * k + 1)), 5e-5, 7870);
  const std::vector<ContactRecord> c = {touching(0, -5, 3.0), touching(1, 0, 2.0),
                                        touching(2, 1, 1.0),  touching(3, -5, 1.0),
                                        touching(4, -5, 1.0), touching(4, 3, 0.5, Vec3::UnitX())};
  RattlerRule rule;
  rule.min_contacts = 2;
  CHECK(find_rattlers(s, c, rule).rattler == std::vector<std::uint8_t>{0, 0, 1, 0, 0});
  rule.recursive = true;
  const Rattlers r = find_rattlers(s, c, rule);
  CHECK(r.rattler == std::vector<std::uint8_t>{1, 1, 1, 0, 0});
  CHECK(r.force_bearing == std::vector<int>{2, 2, 1, 2, 2});  // the counts before any removal
  CHECK(r.fraction == 0.6);
  // With min_contacts 1 the recursion has nothing to take away.
  rule.min_contacts = 1;
  CHECK(find_rattlers(s, c, rule).count == 0);
  // The options reach analyze() and the JSON.
  AnalysisOptions o;
  o.rattlers.min_contacts = 2;
  o.rattlers.recursive = true;
  const nlohmann::json j = to_json(analyze(s, &c, Box{1e-3, 1e-3, 1e-3}, o));
  CHECK(j["coordination"]["rattler_fraction"] == 0.6);
  CHECK(j["coordination"]["rattler_rule"]["recursive"] == true);
  CHECK(j["coordination"]["rattler_fraction_below"]["1"] == 0.0);
  CHECK(j["coordination"]["rattler_fraction_below"]["4"] == 1.0);
}

TEST_CASE("wall loads: the solver's own forces, bit for bit in a corner", "[analysis]") {
  // One sphere pressed into the corner x = 0, y = 0, z = 0: its net contact force is the sum of
  // its three wall forces, so the walls' loads are exactly minus it (same terms, same order).
  const double R = 5e-5;
  SolverParams p = cohesive_params(Box{1e-3, 1e-3, 1e-3});
  State s;
  s.add(0, Vec3(R - 2e-8, R - 1e-8, R - 3e-8), R, p.material.density);
  s.v[0] = Vec3(1e-4, -2e-4, 3e-5);
  s.w[0] = Vec3(10, -20, 5);
  System sys(p, s);
  sys.set_record_contacts(true);
  sys.step();
  const WallForces w = wall_forces(sys.contacts());
  Vec3 total = Vec3::Zero();
  for (const Vec3& f : w) total += f;
  CHECK(total == -sys.state().f[0]);
  CHECK(w[0].x() < 0);  // the sphere pushes x0 outwards (-x), y0 to -y, the floor down
  CHECK(w[2].y() < 0);
  CHECK(w[4].z() < 0);
  for (std::size_t k : {1, 3, 5}) CHECK(w[k] == Vec3::Zero());
}

TEST_CASE("wall loads: sum over the walls = -sum of F_i on a settling bed, to round-off",
          "[analysis]") {
  // 150 cohesive spheres (SJKR, vdW with gap pairs, friction, rolling) pressed into a 5 x 5 x 6
  // pile against the walls, 3000 steps into their settling.
  const double R = 5e-5;
  SolverParams p = cohesive_params(Box{10 * R, 10 * R, 20 * R});
  p.material.restitution = 0.75;
  State s;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 150; ++k) {
    const int ix = k % 5, iy = (k / 5) % 5, iz = k / 25;
    s.add(k, Vec3(R * (1 + 2 * ix), R * (1 + 2 * iy), R * (0.999 + 1.998 * iz)),
          R * (0.995 + 0.01 * u(rng)), p.material.density);
  }
  System sys(p, s);
  for (int k = 0; k < 3000; ++k) sys.step();
  sys.set_record_contacts(true);
  sys.step();
  const std::vector<ContactRecord>& c = sys.contacts();
  const WallForces w = wall_forces(c);
  Vec3 walls = Vec3::Zero(), net = Vec3::Zero();
  for (const Vec3& f : w) walls += f;
  for (const Vec3& f : sys.state().f) net += f;
  // Pair forces enter two particles' sums with opposite signs, and cancel from sum_i F_i only
  // up to the rounding of those sums: recursive summation of n terms errs by at most
  // (n - 1) eps/2 x the sum of their magnitudes (Higham), so per component
  // |walls + net| <= eps (2 k_max + 2 N + n_walls) sum_c |f_c|, k_max the most contacts of a
  // particle (each particle's sum, pairs in two of them), N the particles (the sum over them),
  // n_walls the wall records (the sum over the walls).
  std::vector<int> per(sys.state().size(), 0);
  double magnitude = 0;
  std::size_t wall_records = 0;
  for (const ContactRecord& r : c) {
    magnitude += contact_force_on_i(r).norm();
    ++per[r.i];
    if (r.j >= 0)
      ++per[std::size_t(r.j)];
    else
      ++wall_records;
  }
  const int k_max = *std::max_element(per.begin(), per.end());
  const double bound = kEps * double(2 * k_max + 2 * sys.state().size() + wall_records) * magnitude;
  INFO(c.size() << " records, " << wall_records << " on walls, k_max " << k_max);
  REQUIRE(wall_records > 10);
  CHECK((walls + net).cwiseAbs().maxCoeff() <= bound);
  // And the loads are real: the floor carries most of the pile's weight, pushed down.
  double weight = 0;
  for (double m : sys.state().m) weight += m * 9.81;
  CHECK(-w[4].z() > 0.5 * weight);
}

TEST_CASE("wall loads and force balance: a resting column's floor carries its weight",
          "[analysis]") {
  // Four cohesive spheres (vdW on) stacked on the floor settle under the solver; at rest the
  // floor load equals the weight and every particle's F_i balances m_i g.
  const double R = 5e-5;
  SolverParams p = cohesive_params(Box{1e-3, 1e-3, 1e-3});
  State s;
  for (int k = 0; k < 4; ++k) s.add(k, Vec3(5e-4, 5e-4, R + 2 * R * k), R, p.material.density);
  System sys(p, s);
  const Vec3 g = p.gravity;
  ForceBalance b;
  for (int k = 0; k < 400; ++k) {
    for (int n = 0; n < 999; ++n) sys.step();
    sys.set_record_contacts(true);
    sys.step();
    sys.set_record_contacts(false);
    b = force_balance(sys.state(), g);
    if (b.relative < 1e-9) break;
  }
  INFO("force balance residual " << b.relative << " of the weight after " << sys.steps()
                                 << " steps");
  REQUIRE(b.relative < 1e-7);
  const WallForces w = wall_forces(sys.contacts());
  CHECK_THAT(w[4].z(), WithinRel(-b.weight, 1e-6));
  CHECK(std::abs(w[4].x()) < 1e-6 * b.weight);
  CHECK(std::abs(w[4].y()) < 1e-6 * b.weight);
  for (std::size_t k : {0, 1, 2, 3, 5}) CHECK(w[k] == Vec3::Zero());
  // The same through analyze() and the summary keys.
  AnalysisOptions o;
  o.gravity = g;
  o.wall_friction = p.material.friction;
  const Analysis a = analyze(sys.state(), &sys.contacts(), p.box, o);
  const nlohmann::json j = to_json(a);
  CHECK_THAT(j["walls"]["floor_load_over_weight"].get<double>(), WithinAbs(1.0, 1e-6));
  CHECK(std::abs(j["walls"]["side_load_over_weight"].get<double>()) < 1e-12);
  CHECK_THAT(j["walls"]["force"]["z0"][2].get<double>(), WithinRel(w[4].z(), 1e-15));
  CHECK_THAT(j["walls"]["weight"].get<double>(), WithinRel(4 * sys.state().m[0] * 9.81, 1e-14));
  CHECK(j["force_balance"]["relative"].get<double>() < 1e-7);
  // The column's fabric: every pair normal vertical.
  CHECK(a.fabric.contacts == 3);
  CHECK_THAT(a.fabric.tensor(2, 2), WithinAbs(1.0, 1e-12));
  CHECK_THAT(a.fabric.anisotropy, WithinAbs(7.5, 1e-10));
}

TEST_CASE("force balance: sum_i |F_i + m_i g| by hand", "[analysis]") {
  State s;
  s.add(0, Vec3(1e-4, 1e-4, 1e-4), 5e-5, 7870);
  s.add(1, Vec3(3e-4, 1e-4, 1e-4), 5e-5, 7870);
  s.add(2, Vec3(5e-4, 1e-4, 1e-4), 5e-5, 7870);
  const Vec3 g(0, 0, -9.81);
  const double W = s.m[0] * 9.81;
  s.f[0] = Vec3(0, 0, W);          // held: no residual
  s.f[1] = Vec3::Zero();           // falling: W
  s.f[2] = Vec3(3 * W, 0, 2 * W);  // pushed sideways: |(3W, 0, W)|
  const ForceBalance b = force_balance(s, g);
  CHECK_THAT(b.residual, WithinRel(W + std::sqrt(10.0) * W, 1e-14));
  CHECK_THAT(b.weight, WithinRel(3 * W, 1e-14));
  CHECK_THAT(b.relative, WithinRel((1 + std::sqrt(10.0)) / 3, 1e-14));
  // Unknown without gravity (a state whose masses are not known).
  CHECK(to_json(analyze(s, nullptr, Box{1e-3, 1e-3, 1e-3}))["force_balance"].is_null());
  AnalysisOptions o;
  o.gravity = g;
  CHECK_THAT(to_json(analyze(s, nullptr, Box{1e-3, 1e-3, 1e-3}, o))["force_balance"]["residual"]
                 .get<double>(),
             WithinRel(b.residual, 1e-14));
}

TEST_CASE("fabric: a column gives diag(0, 0, 1), a square layer diag(1/2, 1/2, 0)", "[analysis]") {
  // The column's records, touching (d > 0); the floor record is a wall: left out.
  std::vector<ContactRecord> column = Column().c;
  for (ContactRecord& r : column) r.d = 1e-9;
  const Fabric fc = pair_fabric(column);
  CHECK(fc.contacts == 4);
  CHECK(fc.tensor.isApprox(Eigen::Vector3d(0, 0, 1).asDiagonal().toDenseMatrix(), 1e-15));
  CHECK_THAT(fc.anisotropy, WithinRel(7.5, 1e-14));
  // A 6 x 6 square layer of touching spheres: 30 contacts along x, 30 along y.
  const double R = 5e-5;
  State layer;
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k)
      layer.add(6 * i + k, Vec3(2 * R * (i + 1), 2 * R * (k + 1), R), R * (1 + 1e-9), 7870);
  const Fabric fl = pair_fabric(layer);  // geometric: |x_i - x_j| < R_i + R_j
  CHECK(fl.contacts == 60);
  const Eigen::Matrix3d half = Eigen::Vector3d(0.5, 0.5, 0).asDiagonal();
  CHECK((fl.tensor - half).cwiseAbs().maxCoeff() < 1e-15);
  CHECK_THAT(fl.anisotropy, WithinRel(3.75, 1e-14));
  // The same layer from contact records (n from j to i), and tilted normals: <n n> of
  // (1, 1, 0)/sqrt 2 and (1, -1, 0)/sqrt 2 is again diag(1/2, 1/2, 0) (off-diagonals cancel).
  const double r = 1 / std::sqrt(2.0);
  const Fabric ft = fabric_of({Vec3(r, r, 0), Vec3(r, -r, 0), Vec3(-r, r, 0), Vec3(-r, -r, 0)});
  CHECK((ft.tensor - half).cwiseAbs().maxCoeff() < 1e-15);
  // The six cube directions: isotropic.
  const Fabric fi = fabric_of({Vec3::UnitX(), -Vec3::UnitX(), Vec3::UnitY(), -Vec3::UnitY(),
                               Vec3::UnitZ(), -Vec3::UnitZ()});
  CHECK((fi.tensor - Eigen::Matrix3d::Identity() / 3).cwiseAbs().maxCoeff() < 1e-15);
  CHECK(fi.anisotropy < 1e-14);
  CHECK(fabric_of({}).contacts == 0);
  // In the JSON: from the records with contact data, from geometry without.
  const nlohmann::json j = to_json(analyze(layer, nullptr, Box{14 * R, 14 * R, 4 * R}));
  CHECK(j["fabric"]["source"] == "geometry");
  CHECK(j["fabric"]["contacts"] == 60);
  CHECK_THAT(j["fabric"]["tensor"][0][0].get<double>(), WithinAbs(0.5, 1e-15));
  CHECK_THAT(j["fabric"]["anisotropy"].get<double>(), WithinRel(3.75, 1e-14));
}

TEST_CASE("stress profile: a resting column's sigma_zz is the hydrostatic line", "[analysis]") {
  const Column col;
  const double R = col.R, A = col.box.lx * col.box.ly, W = col.m() * col.g;
  const ParticleStress st = particle_stress(col.s, col.c);
  const double top = 2 * R * col.N;
  const StressProfile p =
      stress_profile(col.s, st, col.box, 2 * R, top, top, Vec3(0, 0, -col.g), 0.42);
  REQUIRE(p.sigma_zz.size() == std::size_t(col.N));
  REQUIRE(p.hydrostatic.size() == std::size_t(col.N));
  for (int k = 0; k < col.N; ++k) {
    const int n = col.N - k;  // n-th from the top: the weight of n - 1/2 spheres above its centre
    INFO("slice " << k);
    CHECK(p.particles[std::size_t(k)] == 1);
    CHECK_THAT(p.sigma_zz[std::size_t(k)], WithinRel(-(n - 0.5) * W / A, 1e-12));
    CHECK_THAT(p.hydrostatic[std::size_t(k)], WithinRel(-(n - 0.5) * W / A, 1e-12));
  }
  // Hydrostatic data: the fitted wall loss is nil.
  REQUIRE(p.janssen_k);
  CHECK(*p.janssen_k < 1e-6);
  CHECK(p.fitted_slices == std::size_t(col.N));
  CHECK(*p.janssen_rms < 1e-10 * col.N * W / A);
  // Without gravity: sigma_zz alone.
  const StressProfile bare = stress_profile(col.s, st, col.box, 2 * R, top, top, {}, {});
  CHECK(bare.sigma_zz == p.sigma_zz);
  CHECK(bare.hydrostatic.empty());
  CHECK_FALSE(bare.janssen_lambda);
  // Through analyze(), into the JSON and analysis/stress_profile.csv.
  AnalysisOptions o;
  o.gravity = Vec3(0, 0, -col.g);
  o.wall_friction = 0.42;
  const Analysis a = analyze(col.s, &col.c, col.box, o);
  CHECK(a.stress_profile.sigma_zz.size() == std::size_t(col.N));
  const nlohmann::json j = to_json(a);
  CHECK(j["stress"]["profile"]["slices"] == col.N);
  CHECK(j["stress"]["profile"]["janssen_k"].get<double>() < 1e-6);
  CHECK(j["force_balance"]["relative"].get<double>() < 1e-15);  // F_i = -m_i g by construction
  const fs::path d = temp_dir("profile");
  write_analysis_csvs(a, d);
  std::ifstream in(d / "stress_profile.csv");
  std::string line;
  std::getline(in, line);
  CHECK(line == "z_lo_m,z_hi_m,z_m,particles,sigma_zz_Pa,hydrostatic_Pa,janssen_Pa");
  int rows = 0;
  while (std::getline(in, line)) {
    std::istringstream cells(line);
    std::string cell;
    std::vector<double> v;
    while (std::getline(cells, cell, ',')) v.push_back(std::stod(cell));
    REQUIRE(v.size() == 7);
    CHECK_THAT(v[4], WithinRel(v[5], 1e-12));  // sigma_zz beside the hydrostatic line
    ++rows;
  }
  CHECK(rows == col.N);
  fs::remove_all(d);
}

TEST_CASE("Janssen: the closed form for a uniform bed, and the fit recovers K", "[analysis]") {
  // A uniform bed of bulk density 4000 kg/m^3, H = 5 mm, in a 2 mm x 2 mm box with mu_w = 0.42.
  const double rho = 4000, g = 9.81, H = 5e-3, lx = 2e-3, ly = 2e-3, mu = 0.42, K = 0.6;
  const double lambda = mu * K * 2 * (lx + ly) / (lx * ly);  // 504 1/m: lambda H = 2.52
  const std::size_t slices = 10, half = 8, layers = 2 * half * slices;
  LayerWeights w;
  w.h = H / double(layers);
  w.w.assign(layers, -rho * g * w.h);
  const auto closed = [&](double z) {
    return -(rho * g / lambda) * -std::expm1(-lambda * (H - z));
  };
  const std::vector<double> J = janssen_at_edges(w, lambda);
  for (std::size_t k = 0; k < layers; ++k) CHECK_THAT(J[k], WithinRel(closed(w.h * k), 1e-12));
  CHECK(J[layers] == 0.0);
  // lambda = 0: the weight above, rho g (H - z).
  const std::vector<double> hydro = janssen_at_edges(w, 0.0);
  CHECK_THAT(hydro[0], WithinRel(-rho * g * H, 1e-12));
  // Data from Janssen's law at the slice centres: the fit returns lambda, so K.
  std::vector<std::size_t> centre;
  std::vector<double> sigma;
  for (std::size_t k = 0; k < slices; ++k) {
    centre.push_back((2 * k + 1) * half);
    sigma.push_back(closed(w.h * double(centre.back())));
  }
  const JanssenFit fit = fit_janssen(w, centre, sigma, 100 / H);
  CHECK_THAT(fit.lambda * lx * ly / (mu * 2 * (lx + ly)), WithinRel(K, 1e-8));
  CHECK(fit.rms < 1e-9 * rho * g * H);
  // With 1% noise (alternating signs) K is still found to a few per cent.
  for (std::size_t k = 0; k < slices; ++k) sigma[k] *= 1 + (k % 2 ? 0.01 : -0.01);
  const JanssenFit noisy = fit_janssen(w, centre, sigma, 100 / H);
  CHECK_THAT(noisy.lambda * lx * ly / (mu * 2 * (lx + ly)), WithinRel(K, 0.05));
  // Hydrostatic data give lambda = 0.
  std::vector<double> flat;
  for (std::size_t e : centre) flat.push_back(hydro[e]);
  CHECK(fit_janssen(w, centre, flat, 100 / H).lambda < 1e-9 * 100 / H);
}

TEST_CASE("time series: wall loads every sample, the forces of that very step", "[analysis]") {
  // A sphere resting on the floor at its equilibrium overlap (no cohesion): every row's floor
  // load is its weight; at the steps with a frame, the row's loads are the frame's contacts'.
  const fs::path d = temp_dir("series");
  const double R = 7.5e-5, rho = 7870, E = 2e9, nu = 0.29, g = 9.81;
  const double m = sphere_mass(rho, R);
  const Material mat{rho, E, nu, 0.75, 0.42, 0.0};
  const double Y = effective_youngs_modulus(mat, mat);
  const double overlap = std::pow(3 * m * g / (4 * Y * std::sqrt(R)), 2.0 / 3.0);
  State s;
  s.add(0, Vec3(5e-4, 5e-4, R - overlap), R, rho);
  write_state_csv(d / "rest.csv", s);
  Scene scene = parse_scene(R"([run]
name = "rest"
dt = 1e-7
t_end = 1e-4
settle_check_every = 100

[box]
lx = 1e-3
ly = 1e-3
lz = 1e-3

[particles]
initial_state = ")" + (d / "rest.csv").string() +
                                R"("

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 0

[contact]
model = "hertz"

[output]
every = 3e-5
)",
                            "rest.toml");
  const InitialBed bed = make_initial_bed(scene);
  System sys(solver_params(scene, bed.box), bed.state);
  struct Watch : RunObserver {
    std::map<std::int64_t, WallForces> frames;
    std::vector<Sample> rows;
    void on_frame(const ObservedFrame& s) override { frames[s.step] = wall_forces(*s.contacts); }
    void on_sample(const Sample& s) override { rows.push_back(s); }
  } watch;
  TimeSeriesWriter series(d / "timeseries.csv");
  ObserverList both;
  both.add(&watch);
  both.add(&series);
  run_simulation(scene, sys, both);
  REQUIRE(watch.rows.size() == 11);  // steps 0, 100, ..., 1000
  int shared = 0;
  for (const Sample& row : watch.rows) {
    INFO("step " << row.step);
    CHECK_THAT(row.wall_force[4].z(), WithinRel(-m * g, 1e-6));
    if (const auto it = watch.frames.find(row.step); it != watch.frames.end()) {
      ++shared;
      for (std::size_t k = 0; k < 6; ++k) CHECK(row.wall_force[k] == it->second[k]);
    }
  }
  CHECK(shared >= 2);  // frame 0 and the final one at least
  // The columns: wall_<x0|x1|y0|y1|z0|z1>_f<x|y|z> after bed_height.
  std::ifstream in(d / "timeseries.csv");
  std::string header, row;
  std::getline(in, header);
  CHECK(header.find(",bed_height,wall_x0_fx,wall_x0_fy,wall_x0_fz,wall_x1_fx,") !=
        std::string::npos);
  CHECK(header.ends_with(",wall_z1_fy,wall_z1_fz"));
  std::getline(in, row);
  CHECK(std::count(row.begin(), row.end(), ',') == 13 + 18);
  fs::remove_all(d);
}
