// Packing analysis against known answers: exact sphere-box volumes (closed forms, Monte Carlo,
// additivity), lattices (coordination 6/8/12, porosities 1 - pi/6, 1 - sqrt(3) pi/8,
// 1 - pi/(3 sqrt 2), RDF shell counts), the ideal gas g(r) = 1 in a thin bed, and forces.
#include <unistd.h>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "sim/analysis.hpp"
#include "sim/material.hpp"
#include "sim/state_io.hpp"
#include "sim/system.hpp"

namespace fs = std::filesystem;
using namespace cohpack;
using namespace cohpack::analysis;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kPi = std::numbers::pi;
double ball(double R) {
  return 4.0 / 3.0 * kPi * R * R * R;
}

// Monte Carlo estimate of |sphere ∩ box| (sampling the sphere's bounding cube) and its 1-sigma.
std::pair<double, double> monte_carlo_volume(const Vec3& c, double R, const Aabb& b,
                                             std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int hit = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3 d(u(rng), u(rng), u(rng));
    if (d.squaredNorm() >= 1.0) continue;
    const Vec3 p = c + R * d;
    if ((p.array() >= b.lo.array()).all() && (p.array() <= b.hi.array()).all()) ++hit;
  }
  const double cube = 8 * R * R * R, pr = double(hit) / n;
  return {cube * pr, cube * std::sqrt(pr * (1 - pr) / n)};
}

// Lattice sites: `basis` (fractions of the cubic cell a) repeated n x n x n times, spheres of
// radius R at a (cell + basis + offset).
State lattice(const std::vector<Vec3>& basis, double a, double R, int n, const Vec3& offset) {
  State s;
  std::int64_t id = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (const Vec3& b : basis) s.add(id++, a * (Vec3(i, j, k) + b + offset), R, 2500.0);
  return s;
}
const std::vector<Vec3> kSc{Vec3(0, 0, 0)};
const std::vector<Vec3> kBcc{Vec3(0, 0, 0), Vec3(0.5, 0.5, 0.5)};
const std::vector<Vec3> kFcc{Vec3(0, 0, 0), Vec3(0.5, 0.5, 0), Vec3(0.5, 0, 0.5),
                             Vec3(0, 0.5, 0.5)};

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("cohpack_test_analysis_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

TEST_CASE("circle-rectangle area: closed-form cases and Monte Carlo", "[analysis]") {
  const double r = 2.0;
  CHECK_THAT(circle_rect_area(r, -5, 5, -5, 5), WithinRel(kPi * r * r, 1e-15));
  CHECK_THAT(circle_rect_area(r, 0, 5, -5, 5), WithinRel(kPi * r * r / 2, 1e-15));
  CHECK_THAT(circle_rect_area(r, 0, 5, 0, 5), WithinRel(kPi * r * r / 4, 1e-15));
  CHECK_THAT(circle_rect_area(r, -1, 1, -1, 1), WithinRel(4.0, 1e-15));  // square inside
  CHECK(circle_rect_area(r, 2.5, 5, -5, 5) == 0.0);
  // segment beyond the chord x = h: r^2 acos(h/r) - h sqrt(r^2 - h^2)
  const double h = 0.7;
  CHECK_THAT(circle_rect_area(r, h, 9, -9, 9),
             WithinRel(r * r * std::acos(h / r) - h * std::sqrt(r * r - h * h), 1e-14));
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  for (int c = 0; c < 20; ++c) {
    double x0 = u(rng), x1 = u(rng), y0 = u(rng), y1 = u(rng);
    if (x0 > x1) std::swap(x0, x1);
    if (y0 > y1) std::swap(y0, y1);
    const int n = 200000;
    int hit = 0;
    std::uniform_real_distribution<double> v(-r, r);
    for (int k = 0; k < n; ++k) {
      const double x = v(rng), y = v(rng);
      hit += (x * x + y * y < r * r && x > x0 && x < x1 && y > y0 && y < y1);
    }
    const double p = double(hit) / n, mc = 4 * r * r * p;
    const double sigma = 4 * r * r * std::sqrt(p * (1 - p) / n);
    CHECK(std::abs(circle_rect_area(r, x0, x1, y0, y1) - mc) <= 5 * sigma + 1e-12);
  }
}

TEST_CASE("sphere-box volume: inside, hemisphere, quarter, octant, cap", "[analysis]") {
  const double R = 3e-5;
  const Vec3 c(1e-4, 2e-4, 3e-4);
  const double V = ball(R);
  const auto box = [&](Vec3 lo, Vec3 hi) { return Aabb{c + lo, c + hi}; };
  const double L = 1.0;  // far beyond the sphere
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, -L, -L), Vec3(L, L, L))), WithinRel(V, 1e-14));
  // half-space cuts through the centre, along z (closed-form path) and along x and y (quadrature)
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, -L, 0), Vec3(L, L, L))), WithinRel(V / 2, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(0, -L, -L), Vec3(L, L, L))), WithinRel(V / 2, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, -L, -L), Vec3(L, 0, L))),
             WithinRel(V / 2, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(0, 0, -L), Vec3(L, L, L))), WithinRel(V / 4, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(0, -L, 0), Vec3(L, L, L))), WithinRel(V / 4, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(0, 0, 0), Vec3(L, L, L))), WithinRel(V / 8, 1e-14));
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, 0, -L), Vec3(0, L, 0))), WithinRel(V / 8, 1e-14));
  // the octant box touching the sphere exactly: [0, R]^3
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(0, 0, 0), Vec3(R, R, R))), WithinRel(V / 8, 1e-14));
  // caps of height hc = R - h cut by x = h: pi hc^2 (3R - hc) / 3
  for (double h : {-0.8 * R, -0.3 * R, 0.1 * R, 0.55 * R, 0.99 * R}) {
    const double hc = R - h, cap = kPi * hc * hc * (3 * R - hc) / 3;
    // machine precision relative to the sphere volume (a thin cap is a small difference)
    CHECK_THAT(sphere_box_volume(c, R, box(Vec3(h, -L, -L), Vec3(L, L, L))),
               WithinAbs(cap, 1e-14 * V));
    CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, -L, h), Vec3(L, L, L))),
               WithinAbs(cap, 1e-14 * V));
    CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-L, -L, -L), Vec3(L, L, -h))),
               WithinAbs(cap, 1e-14 * V));
    CHECK_THAT(sphere_slab_volume(0.0, R, h, 1.0), WithinRel(cap, 1e-13));
  }
  // a box inside the sphere: its own volume
  const double e = 0.5 * R;
  CHECK_THAT(sphere_box_volume(c, R, box(Vec3(-e, -e, -e), Vec3(e, 0.3 * e, e))),
             WithinRel(2 * e * 1.3 * e * 2 * e, 1e-14));
  // disjoint, empty
  CHECK(sphere_box_volume(c, R, box(Vec3(R, -L, -L), Vec3(L, L, L))) == 0.0);
  CHECK(sphere_box_volume(c, R, Aabb{Vec3(0, 0, 0), Vec3(1, 0, 1)}) == 0.0);
  // slab formula
  CHECK_THAT(sphere_slab_volume(c.z(), R, c.z(), 1.0), WithinRel(V / 2, 1e-15));
  CHECK_THAT(sphere_slab_volume(c.z(), R, -1.0, 1.0), WithinRel(V, 1e-15));
}

TEST_CASE("sphere-box volume: additivity and Monte Carlo on random cases", "[analysis]") {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  const Vec3 c(0.1, -0.2, 0.3);
  const double R = 1.0;
  for (int t = 0; t < 40; ++t) {
    Vec3 lo(u(rng), u(rng), u(rng)), hi(u(rng), u(rng), u(rng));
    for (int a = 0; a < 3; ++a)
      if (lo[a] > hi[a]) std::swap(lo[a], hi[a]);
    const Aabb b{c + lo, c + hi};
    const double V = sphere_box_volume(c, R, b);
    // additivity: split the box at a random interior point into 8 boxes
    Vec3 m;
    for (int a = 0; a < 3; ++a)
      m[a] = b.lo[a] + (b.hi[a] - b.lo[a]) * std::uniform_real_distribution<double>(0, 1)(rng);
    double sum = 0;
    for (int k = 0; k < 8; ++k) {
      Aabb part = b;
      for (int a = 0; a < 3; ++a) ((k >> a) & 1 ? part.lo[a] : part.hi[a]) = m[a];
      sum += sphere_box_volume(c, R, part);
    }
    CHECK_THAT(sum, WithinAbs(V, 1e-13 * ball(R)));
    if (t < 12) {
      const auto [mc, sigma] = monte_carlo_volume(c, R, b, rng, 400000);
      CHECK(std::abs(V - mc) <= 5 * sigma + 1e-12);
    }
  }
}

TEST_CASE("sphere-box volume: the closed form at side walls agrees with the quadrature",
          "[analysis]") {
  // Spheres whose centre column is inside the rectangle, cut by one or two side planes and by
  // z planes anywhere (no vertical edge through the sphere): the closed form. The same box
  // split at the centre's x and y gives four boxes each with the centre on an edge: quadrature.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  const double R = 7.5e-5;
  for (int t = 0; t < 200; ++t) {
    const double lx = 6e-4, ly = 5e-4;
    // A centre within R of a wall (or of two opposite walls' sides), height well inside.
    const Vec3 c(u(rng) < 0.5 ? R * (0.05 + 0.95 * u(rng)) : lx - R * (0.05 + 0.95 * u(rng)),
                 ly * (0.2 + 0.6 * u(rng)), 3e-4);
    // The z range cuts the caps too (a thin bed, an RDF shell): each end anywhere from 1.1 R
    // beyond the centre on its side to 0.9 R past it.
    const Aabb b{Vec3(0, 0, 3e-4 - R * (2.0 * u(rng) - 0.9)),
                 Vec3(lx, ly, 3e-4 + R * (2.0 * u(rng) - 0.9))};
    if (b.empty()) continue;
    const double V = sphere_box_volume(c, R, b);
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      Aabb part = b;
      (k & 1 ? part.lo.x() : part.hi.x()) = c.x();
      (k & 2 ? part.lo.y() : part.hi.y()) = c.y();
      sum += sphere_box_volume(c, R, part);
    }
    INFO(std::setprecision(17) << "t " << t << " V/ball " << V / ball(R) << " sum/ball "
                               << sum / ball(R) << " (V - sum)/ball " << (V - sum) / ball(R)
                               << " x " << c.x() / R << " y " << c.y() / R << " zl "
                               << (b.lo.z() - c.z()) / R << " zh " << (b.hi.z() - c.z()) / R);
    CHECK_THAT(V, WithinAbs(sum, 1e-13 * ball(R)));
  }
  // A thin wall overlap: the cap of height 1e-3 R removed exactly.
  const Vec3 c(R * (1 - 1e-3), 2e-4, 3e-4);
  const double hc = 1e-3 * R, cap = kPi * hc * hc * (3 * R - hc) / 3;
  CHECK_THAT(sphere_box_volume(c, R, Aabb{Vec3(0, 0, 0), Vec3(1e-3, 1e-3, 1e-3)}),
             WithinRel(ball(R) - cap, 1e-15));
}

TEST_CASE("lattices: coordination 6, 8, 12 and exact core porosities", "[analysis]") {
  struct Case {
    const std::vector<Vec3>* basis;
    double R_over_a;  // touching spheres
    int z;
    double porosity;
  };
  const Case cases[] = {{&kSc, 0.5, 6, 1 - kPi / 6},
                        {&kBcc, std::sqrt(3.0) / 4, 8, 1 - std::sqrt(3.0) * kPi / 8},
                        {&kFcc, 1 / (2 * std::sqrt(2.0)), 12, 1 - kPi / (3 * std::sqrt(2.0))}};
  const double a = 1e-4;
  const int n = 5;
  for (const Case& cs : cases) {
    const double R = cs.R_over_a * a;
    const State s = lattice(*cs.basis, a, R, n, Vec3(0.25, 0.25, 0.25));
    const std::vector<int> z = coordination_numbers(s, 1.01);
    // sites whose whole first shell exists: more than one cell from the lattice's edges
    int interior = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const Vec3 f = s.x[i] / a;
      if ((f.array() > 1.2).all() && (f.array() < n - 1.0).all()) {
        CHECK(z[i] == cs.z);
        ++interior;
      }
      CHECK(z[i] <= cs.z);
    }
    CHECK(interior > 0);
    // the core box spans whole lattice periods (3 x 3 x 3 cells), every sphere meeting it exists
    const Aabb core{Vec3(1, 1, 1) * a, Vec3(4, 4, 4) * a};
    CHECK_THAT(porosity_in_box(s, core).value(), WithinAbs(cs.porosity, 1e-12));
    // a period box with another origin gives the same
    const Aabb shifted{Vec3(1.37, 1.11, 1.5) * a, Vec3(3.37, 3.11, 3.5) * a};
    CHECK_THAT(porosity_in_box(s, shifted).value(), WithinAbs(cs.porosity, 1e-12));
    // touching only (d > 0): exact contact is no overlap; squeezed by 1e-6 all first-shell pairs
    State sq = lattice(*cs.basis, a, R * (1 + 1e-6), n, Vec3(0.25, 0.25, 0.25));
    const auto zt = coordination_numbers(sq, 1.0), z0 = coordination_numbers(s, 1.0);
    CHECK(zt == coordination_numbers(sq, 1.01));
    CHECK(std::accumulate(z0.begin(), z0.end(), 0) <= std::accumulate(zt.begin(), zt.end(), 0));
  }
}

TEST_CASE("simple cubic bed: bulk, core, profile, coordination through analyze()", "[analysis]") {
  const double R = std::ldexp(1.0, -14), D = 2 * R;  // ~61 um, binary: lattice distances exact
  const int n = 6;
  // touching spheres filling the box [0, nD]^2 x [0, nD], centres at D (k + 1/2)
  const State s = lattice(kSc, D, R, n, Vec3(0.5, 0.5, 0.5));
  const Box box{n * D, n * D, 2 * n * D};
  AnalysisOptions o;
  o.band_wall = o.band_floor = o.band_surface = 2.0;  // one diameter: whole lattice periods
  const Analysis an = analyze(s, nullptr, box, o);
  CHECK_THAT(an.height.mean, WithinRel(n * D, 1e-15));
  CHECK_THAT(an.height.max, WithinRel(n * D, 1e-15));
  CHECK(an.height.nx == 3);
  CHECK_THAT(an.porosity_bulk.value(), WithinAbs(1 - kPi / 6, 1e-12));
  CHECK_THAT(an.porosity_bulk_max.value(), WithinAbs(1 - kPi / 6, 1e-12));
  REQUIRE(an.porosity_core);
  CHECK_THAT(*an.porosity_core, WithinAbs(1 - kPi / 6, 1e-12));
  CHECK_THAT(an.core.lo.x(), WithinRel(D, 1e-13));
  CHECK_THAT(an.core.hi.z(), WithinRel((n - 1) * D, 1e-14));
  // interior particles have 6, faces 5, edges 4, corners 3
  const double mean = (6.0 * 64 + 5.0 * 96 + 4.0 * 48 + 3.0 * 8) / 216.0;
  CHECK_THAT(an.coordination_mean, WithinRel(mean, 1e-14));
  CHECK_THAT(an.coordination_mean_core.value(), WithinRel(6.0, 1e-15));  // centres in the core
  CHECK(an.coordination_histogram.counts == std::vector<std::size_t>{0, 0, 0, 8, 48, 96, 64});
  CHECK(an.coordination_mean_touching == 0.0);  // exactly touching: d = 0
  CHECK(an.touching_wall_contacts == 0);
  // profile slices of 0.1 D: each layer of slices averages to 1 - pi/6; the centre slice is
  // 1 - pi (R^2 - ...)/(4 R^2) from the slab formula
  REQUIRE(an.profile.porosity.size() == std::size_t(10 * n));
  double layer = 0;
  for (int k = 0; k < 10; ++k) layer += an.profile.porosity[std::size_t(k)];
  CHECK_THAT(layer / 10, WithinAbs(1 - kPi / 6, 1e-12));
  const double z0 = 0.4 * D, z1 = 0.5 * D;  // slice 4 of the first layer, centre at z = R
  CHECK_THAT(an.profile.porosity[4],
             WithinAbs(1 - sphere_slab_volume(R, R, z0, z1) / (D * D * (z1 - z0)), 1e-12));
  // the same by hand: z' = z - R from -0.1 D to 0, pi (R^2 0.1 D - (0.1 D)^3 / 3)
  const double t = 0.1 * D;
  CHECK_THAT(an.profile.porosity[4],
             WithinAbs(1 - kPi * (R * R * t - t * t * t / 3) / (D * D * t), 1e-12));
  // a thin bed (two layers) has an empty core: reported as null
  const State thin = lattice(kSc, D, R, 2, Vec3(0.5, 0.5, 0.5));
  const Analysis at = analyze(thin, nullptr, Box{2 * D, 2 * D, 4 * D}, o);
  CHECK(at.core.empty());
  CHECK_FALSE(at.porosity_core);
  CHECK_FALSE(at.coordination_mean_core);
  const nlohmann::json j = to_json(at);
  CHECK(j["porosity"]["core"].is_null());
  CHECK(j["coordination"]["mean_core"].is_null());
  CHECK(j["contact_force"]["mean_normal"].is_null());
  CHECK(j["contact_force"]["source"] == "geometry");
}

TEST_CASE("bed height: mean of column tops and the max variant", "[analysis]") {
  const double R = 1e-5;
  State s;
  // a 4 x 1 grid of columns over lx = 8R (cell 2R): tops 2R, 4R, 6R and an empty column
  s.add(0, Vec3(1 * R, R, R), R, 1000);
  s.add(1, Vec3(3 * R, R, 3 * R), R, 1000);
  s.add(2, Vec3(3 * R, R, R), R, 1000);
  s.add(3, Vec3(5 * R, R, 5 * R), R, 1000);
  const BedHeight h = bed_height(s, Box{8 * R, 2 * R, 10 * R}, 2 * R);
  CHECK(h.nx == 4);
  CHECK(h.ny == 1);
  CHECK_THAT(h.column_top[0], WithinRel(2 * R, 1e-15));
  CHECK_THAT(h.column_top[1], WithinRel(4 * R, 1e-15));
  CHECK_THAT(h.column_top[2], WithinRel(6 * R, 1e-15));
  CHECK(h.column_top[3] == 0.0);
  CHECK_THAT(h.mean, WithinRel(3 * R, 1e-15));
  CHECK_THAT(h.max, WithinRel(6 * R, 1e-15));
}

TEST_CASE("RDF of lattices: shells at the right r with the right counts", "[analysis]") {
  const double a = 1e-4, R = 0.5 * a;
  const int n = 6;
  const State s = lattice(kSc, a, R, n, Vec3(0.5, 0.5, 0.5));
  const Aabb bed{Vec3::Zero(), Vec3(n, n, n) * a};
  // bins of 0.0677 a: no shell distance (1, sqrt 2, sqrt 3, 2) a sits on an edge
  const Rdf g = radial_distribution(s, bed, 2.1 * a, 31);
  CHECK(g.particles == s.size());
  CHECK_THAT(g.mean_diameter, WithinRel(a, 1e-13));
  const double dr = 2.1 * a / 31;
  const auto bin = [&](double r) { return std::size_t(r / dr); };
  // ordered pair counts of an n^3 simple cubic lattice
  const double N1 = 2.0 * 3 * n * n * (n - 1), N2 = 2.0 * 6 * n * (n - 1) * (n - 1);
  const double N3 = 2.0 * 4 * std::pow(n - 1, 3), N4 = 2.0 * 3 * n * n * (n - 2);
  CHECK(double(g.pair_counts[bin(a)]) == N1);
  CHECK(double(g.pair_counts[bin(std::sqrt(2.0) * a)]) == N2);
  CHECK(double(g.pair_counts[bin(std::sqrt(3.0) * a)]) == N3);
  CHECK(double(g.pair_counts[bin(2 * a)]) == N4);
  const std::size_t total =
      std::accumulate(g.pair_counts.begin(), g.pair_counts.end(), std::size_t(0));
  CHECK(double(total) == N1 + N2 + N3 + N4);  // nothing else below 2.1 a (next: sqrt 5 a)
  // the first peak is the nearest-neighbour shell
  CHECK(std::size_t(std::max_element(g.g.begin(), g.g.end()) - g.g.begin()) == bin(a));
  // FCC: 12 at a/sqrt 2, 6 at a, 24 at sqrt(3/2) a per interior site; peak at a/sqrt 2
  const State f = lattice(kFcc, a, a / (2 * std::sqrt(2.0)), 4, Vec3(0.25, 0.25, 0.25));
  // bins of 0.0481 a: the shells (0.707, 1, 1.225) a are off the edges
  const Rdf gf = radial_distribution(f, Aabb{Vec3::Zero(), Vec3(4, 4, 4) * a}, 1.3 * a, 27);
  const double dfr = 1.3 * a / 27;
  const auto fb = [&](double r) { return std::size_t(r / dfr); };
  CHECK(gf.mean_diameter == Approx(a / std::sqrt(2.0)).epsilon(1e-14));
  CHECK(std::size_t(std::max_element(gf.g.begin(), gf.g.end()) - gf.g.begin()) ==
        fb(a / std::sqrt(2.0)));
  std::size_t in_shells = gf.pair_counts[fb(a / std::sqrt(2.0))] + gf.pair_counts[fb(a)] +
                          gf.pair_counts[fb(std::sqrt(1.5) * a)];
  CHECK(in_shells == std::accumulate(gf.pair_counts.begin(), gf.pair_counts.end(), std::size_t(0)));
  // 256 sites; nearest-neighbour ordered pairs = sum of coordination numbers at factor 1.01
  const auto zf = coordination_numbers(f, 1.01);
  CHECK(gf.pair_counts[fb(a / std::sqrt(2.0))] ==
        std::size_t(std::accumulate(zf.begin(), zf.end(), 0)));
}

TEST_CASE("RDF: an ideal gas in a thin bed gives g = 1 out to 5 diameters", "[analysis]") {
  const double D = 1e-4;
  const Box box{20 * D, 20 * D, 3 * D};  // a bed 3 diameters deep, like the paper's 75 um beds
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ux(0, box.lx), uy(0, box.ly), uz(0, box.lz);
  State s;
  for (int i = 0; i < 4000; ++i) s.add(i, Vec3(ux(rng), uy(rng), uz(rng)), 0.5 * D, 2500);
  const Aabb bed{Vec3::Zero(), Vec3(box.lx, box.ly, box.lz)};
  const Rdf g = radial_distribution(s, bed, 5 * D, 25);
  CHECK(g.particles == 4000);
  double pairs = 0, ideal = 0;
  for (std::size_t k = 0; k < g.g.size(); ++k) {
    // ordered pair counts: variance ~ 2 x expectation
    const double sigma = std::sqrt(2.0 / g.ideal_counts[k]);
    CHECK(std::abs(g.g[k] - 1) < 5 * sigma);
    if (k >= 5) CHECK(std::abs(g.g[k] - 1) < 0.03);
    pairs += double(g.pair_counts[k]);
    ideal += g.ideal_counts[k];
  }
  CHECK(std::abs(pairs / ideal - 1) < 0.01);
  // the correction matters: at 5 D the shell inside a 3 D deep bed is ~ 1/3 of the full shell
  const double r = g.r_edges[24], r2 = g.r_edges[25];
  const double full = g.number_density * 4000 * 4.0 / 3 * kPi * (r2 * r2 * r2 - r * r * r);
  CHECK(g.ideal_counts[24] < 0.5 * full);
}

TEST_CASE("histograms: edges, counts, density, integers", "[analysis]") {
  const Histogram h = histogram({-1.0, 0.0, 0.25, 0.5, 0.99, 1.0, 2.0}, 0.0, 1.0, 4);
  REQUIRE(h.bins() == 4);
  CHECK(h.edges == std::vector<double>{0.0, 0.25, 0.5, 0.75, 1.0});
  CHECK(h.counts == std::vector<std::size_t>{1, 1, 1, 2});  // the last bin is closed
  CHECK(h.underflow == 1);
  CHECK(h.overflow == 1);
  CHECK(h.total() == 5);
  double integral = 0;
  const auto d = h.density();
  for (std::size_t k = 0; k < h.bins(); ++k) integral += d[k] * (h.edges[k + 1] - h.edges[k]);
  CHECK_THAT(integral, WithinRel(1.0, 1e-15));
  CHECK_THAT(d[3], WithinRel(2.0 / (5 * 0.25), 1e-15));
  const Histogram hi = histogram_integers({3, 0, 3, 5});
  CHECK(hi.counts == std::vector<std::size_t>{1, 0, 0, 2, 0, 1});
  CHECK(hi.edges.front() == -0.5);
  CHECK(hi.edges.back() == 5.5);
  CHECK(hi.centres()[3] == 3.0);
  const Histogram hz = histogram_from_zero({0.0, 2.0, 4.0}, 2);
  CHECK(hz.edges == std::vector<double>{0.0, 2.0, 4.0});
  CHECK(hz.counts == std::vector<std::size_t>{1, 2});
  CHECK(histogram_from_zero({}, 3).edges.back() == 1.0);
}

TEST_CASE("pair normal forces: touching only, walls by flag, P(f/<f>)", "[analysis]") {
  std::vector<ContactRecord> c;
  const auto rec = [](std::int32_t j, double F_n, double F_coh, double d) {
    return ContactRecord{0, j, Vec3::Zero(), Vec3::UnitZ(), F_n, Vec3::Zero(), F_coh, d};
  };
  c.push_back(rec(1, 3e-6, 1e-6, 1e-9));   // |F_n - F_coh| = 2e-6
  c.push_back(rec(2, 5e-6, 0.0, 2e-9));    // 5e-6
  c.push_back(rec(3, 1e-6, 2e-6, 1e-10));  // net attractive: |.| = 1e-6
  c.push_back(rec(4, 0.0, 4e-6, -1e-8));   // vdW across a gap: not a contact
  c.push_back(rec(-5, 8e-6, 0.0, 3e-9));   // floor
  const auto pairs = normal_force_magnitudes(c, false);
  REQUIRE(pairs.size() == 3);
  CHECK_THAT(pairs[0], WithinRel(2e-6, 1e-12));
  CHECK_THAT(pairs[2], WithinRel(1e-6, 1e-12));
  const auto all = normal_force_magnitudes(c, true);
  REQUIRE(all.size() == 4);
  CHECK_THAT(mean_of(all).value(), WithinRel(4e-6, 1e-12));
  const Histogram p = normalised_histogram(all, 4, 2.0);  // f/<f> = 0.5, 1.25, 0.25, 2
  CHECK(p.counts == std::vector<std::size_t>{1, 1, 1, 1});
  double integral = 0;
  for (double v : p.density()) integral += v * 0.5;
  CHECK_THAT(integral, WithinRel(1.0, 1e-15));
  CHECK(normalised_histogram({}, 4).bins() == 0);

  State s;
  s.add(0, Vec3(1e-4, 1e-4, 1e-4), 5e-5, 2500);
  const Box box{1e-3, 1e-3, 1e-3};
  const Analysis a = analyze(s, &c, box);
  CHECK(a.contact_forces_known);
  CHECK(a.contact_count == 3);
  CHECK_THAT(a.normal_force_mean.value(), WithinRel(8e-6 / 3, 1e-12));
  const nlohmann::json j = analysis_json(s, c, box);
  CHECK(j["contact_force"]["count"] == 3);
  CHECK(j["contact_force"]["include_walls"] == false);
  CHECK_THAT(j["contact_force"]["mean_normal"].get<double>(), WithinRel(8e-6 / 3, 1e-12));
}

TEST_CASE("net normal force: signed load, tensile apart, the strong network", "[analysis]") {
  std::vector<ContactRecord> c;
  const auto rec = [](std::int32_t j, double F_n, double F_coh, double d) {
    return ContactRecord{0, j, Vec3::Zero(), Vec3::UnitZ(), F_n, Vec3::Zero(), F_coh, d};
  };
  // A touching vdW pair: F_n is mostly elastic repulsion balancing the attraction.
  c.push_back(rec(1, 1.3e-4 + 2e-7, 1.3e-4, 1e-9));  // load 2e-7
  c.push_back(rec(2, 1e-6, 0.0, 2e-9));              // 1e-6
  c.push_back(rec(3, 4e-7, 0.0, 2e-9));              // 4e-7
  c.push_back(rec(4, 1e-7, 3e-7, 1e-10));            // tensile: -2e-7
  c.push_back(rec(5, 0.0, 4e-6, -1e-8));             // vdW across a gap: not a contact
  c.push_back(rec(-5, 8e-6, 0.0, 3e-9));             // floor: walls left out
  const std::vector<double> f = net_normal_forces(c, false);
  REQUIRE(f.size() == 4);
  CHECK_THAT(f[0], WithinRel(2e-7, 1e-6));
  CHECK(f[3] < 0);
  const ForceNetworkSplit w = force_network_split(f);
  CHECK(w.compressive == 3);
  CHECK(w.tensile == 1);
  // <f> over the compressive = (2e-7 + 1e-6 + 4e-7) / 3 = 5.333e-7: one strong contact (1e-6).
  CHECK_THAT(w.mean_compressive, WithinRel(1.6e-6 / 3, 1e-6));
  CHECK(w.strong == 1);
  CHECK_THAT(w.strong_fraction_contacts, WithinRel(1.0 / 3, 1e-12));
  CHECK_THAT(w.strong_fraction_load, WithinRel(1e-6 / 1.6e-6, 1e-6));
  CHECK(force_network_split({}).compressive == 0);
  CHECK(force_network_split({-1.0}).strong_fraction_load == 0);

  State s;
  s.add(0, Vec3(1e-4, 1e-4, 1e-4), 5e-5, 2500);
  const Box box{1e-3, 1e-3, 1e-3};
  const Analysis a = analyze(s, &c, box);
  // P(f/<f>) of the compressive contacts only: 3 values, the tensile one not folded in.
  CHECK(a.normal_force_pdf.total() == 3);
  const nlohmann::json j = analysis_json(s, c, box);
  CHECK(j["contact_force"]["tensile"] == 1);
  CHECK(j["contact_force"]["strong"] == 1);
  CHECK_THAT(j["contact_force"]["strong_fraction_load"].get<double>(), WithinRel(0.625, 1e-6));
}

TEST_CASE("net contact force: a particle resting on the floor has |F| = m g", "[analysis]") {
  SolverParams p;
  p.box = Box{1e-3, 1e-3, 1e-3};
  p.material = Material{2500, 5e6, 0.45, 0.3, 0.5, 0.0};
  p.normal = NormalModel::Hertz;
  const double R = 1e-4, g = 9.81;
  State s;
  s.add(0, Vec3(5e-4, 5e-4, R), R, p.material.density);
  const double m = s.m[0];
  // Hertz with the wall (R* = R): m g = 4/3 Y* sqrt(R d) d -> the equilibrium overlap d
  const double Y = effective_youngs_modulus(p.material, p.material);
  const double d = std::pow(3 * m * g / (4 * Y * std::sqrt(R)), 2.0 / 3.0);
  s.x[0].z() = R - d;
  // and a second pair in free space: two spheres overlapping by d2, far from the walls
  s.add(1, Vec3(2e-4, 2e-4, 6e-4), R, p.material.density);
  const double d2 = 1e-7;
  s.add(2, Vec3(2e-4 + 2 * R - d2, 2e-4, 6e-4), R, p.material.density);
  System sys(p, s);
  sys.set_record_contacts(true);
  sys.compute_forces();
  const auto F = net_contact_force_magnitudes(sys.state());
  CHECK_THAT(F[0], WithinRel(m * g, 1e-9));  // gravity excluded, the floor's push included
  const double Rs = R / 2, Fpair = 4.0 / 3.0 * Y * std::sqrt(Rs * d2) * d2;
  CHECK_THAT(F[1], WithinRel(Fpair, 1e-9));
  CHECK_THAT(F[2], WithinRel(Fpair, 1e-9));
  const Analysis a = analyze(sys.state(), &sys.contacts(), p.box);
  CHECK_THAT(a.net_force_mean, WithinRel((m * g + 2 * Fpair) / 3, 1e-9));
  CHECK(a.contact_count == 1);  // walls excluded by default
  CHECK_THAT(a.normal_force_mean.value(), WithinRel(Fpair, 1e-9));
  AnalysisOptions with_walls;
  with_walls.contact_force_include_walls = true;
  const Analysis aw = analyze(sys.state(), &sys.contacts(), p.box, with_walls);
  CHECK(aw.contact_count == 2);
  CHECK_THAT(aw.normal_force_mean.value(), WithinRel((Fpair + m * g) / 2, 1e-9));
  // geometry agrees: one touching pair, one wall overlap
  CHECK(a.touching_pairs == 1);
  CHECK(a.touching_wall_contacts == 1);
  CHECK_THAT(a.coordination_mean_touching, WithinRel(2.0 / 3.0, 1e-15));
}

TEST_CASE("analyze a state CSV and write the analysis CSVs", "[analysis]") {
  const fs::path dir = temp_dir("csv");
  const double R = 5e-5, D = 2 * R;
  State s = lattice(kSc, D, R * (1 + 1e-6), 4, Vec3(0.5, 0.5, 0.5));
  for (std::size_t i = 0; i < s.size(); ++i) s.f[i] = Vec3(0, 0, 1e-9 * double(i % 3));
  write_state_csv(dir / "final_state.csv", s);
  const Box box{4 * D, 4 * D, 8 * D};
  const Analysis a = analyze_state_csv(dir / "final_state.csv", 2500, box);
  CHECK_FALSE(a.contact_forces_known);
  CHECK(a.net_force_known);
  CHECK_THAT(a.net_force_mean, WithinRel(1e-9 * (21 * 1 + 21 * 2) / 64.0, 1e-12));
  CHECK(a.contact_count == 3 * 16 * 3);  // geometric touching pairs of a 4^3 lattice
  CHECK(a.note.find("pair contact forces are unknown") != std::string::npos);
  const nlohmann::json j = to_json(a);
  CHECK(j["contact_force"]["mean_normal"].is_null());
  CHECK(j["contact_force"]["count"] == 144);
  // the tops stick out by 1e-6 R: H = 8 R (1 + 1e-6 / 8); the 1e-6 R wall caps are ~1e-12 of a ball
  const double Rp = R * (1 + 1e-6), H = 7 * R + Rp;
  CHECK_THAT(j["porosity"]["bulk"].get<double>(),
             WithinAbs(1 - 64 * ball(Rp) / (box.lx * box.ly * H), 1e-11));
  CHECK_THAT(j["porosity"]["bed_height"].get<double>(), WithinRel(H, 1e-14));
  CHECK(j["coordination"]["mean_touching"].get<double>() == Approx(2.0 * 144 / 64));
  write_analysis_csvs(a, dir / "plots");
  for (const char* f :
       {"coordination.csv", "rdf.csv", "porosity_profile.csv", "net_contact_force.csv"})
    CHECK(fs::exists(dir / "plots" / f));
  CHECK_FALSE(fs::exists(dir / "plots" / "contact_force.csv"));
  const std::string coord = read_text(dir / "plots" / "coordination.csv");
  CHECK(coord.rfind("coordination_lo,coordination_hi,coordination_centre,count,density\n", 0) == 0);
  CHECK(coord.find("\n5.5,6.5,6,8,") != std::string::npos);  // 8 interior sites with 6
  const std::string rdf = read_text(dir / "plots" / "rdf.csv");
  CHECK(rdf.rfind("r_lo_m,r_hi_m,r_m,r_over_d,g,pairs,ideal\n", 0) == 0);
  CHECK(std::count(rdf.begin(), rdf.end(), '\n') == 251);  // header + 5 D / 0.02 D bins
  // without force columns the net force is unknown, not zero
  {
    std::ofstream out(dir / "bare.csv");
    out << "id,x,y,z,radius\n0,1e-4,1e-4,5e-5,5e-5\n";
  }
  const Analysis b = analyze_state_csv(dir / "bare.csv", 2500, box);
  CHECK_FALSE(b.net_force_known);
  CHECK(to_json(b)["net_contact_force"]["mean_magnitude"].is_null());
  write_analysis_csvs(b, dir / "bare");
  CHECK_FALSE(fs::exists(dir / "bare" / "net_contact_force.csv"));
  fs::remove_all(dir);
}

TEST_CASE("an empty state gives nulls, not numbers", "[analysis]") {
  const Analysis a = analyze(State{}, nullptr, Box{1e-3, 1e-3, 1e-3});
  CHECK_FALSE(a.porosity_bulk);
  CHECK_FALSE(a.porosity_core);
  const nlohmann::json j = to_json(a);
  CHECK(j["porosity"]["bulk"].is_null());
  CHECK(j["coordination"]["mean"] == 0.0);
  CHECK(j["contact_force"]["count"] == 0);
}

TEST_CASE("stress: a resting column, by hand: sigma_zz of the n-th from the top", "[analysis]") {
  // Five equal spheres stacked on the floor, each contact carrying the weight above it (plus a
  // vdW attraction balanced by the normal law, which must cancel out of the stress).
  const double R = 5e-5, rho = 7870, g = 9.81;
  const double m = sphere_mass(rho, R), W = m * g, V = 4.0 / 3.0 * std::numbers::pi * R * R * R;
  const int N = 5;
  State s;
  for (int k = 0; k < N; ++k) s.add(k, Vec3(1e-4, 1e-4, R + 2 * R * k), R, rho);  // 0: bottom
  std::vector<ContactRecord> c;
  const double F_att = 1.3e-4;  // vdW at h_min, ~1000 weights
  for (int k = 0; k + 1 < N; ++k) {
    // i = the upper one (k + 1), j = the lower (k); n from j to i = +z; load = weight above j.
    const double load = double(N - 1 - k) * W;
    c.push_back({std::uint32_t(k + 1), std::int32_t(k), Vec3(1e-4, 1e-4, 2 * R * (k + 1)),
                 Vec3::UnitZ(), load + F_att, Vec3::Zero(), F_att, 0.0});
  }
  c.push_back({0, -5, Vec3(1e-4, 1e-4, 0), Vec3::UnitZ(), double(N) * W, Vec3::Zero(), 0.0, 0.0});
  s.add(N, Vec3(5e-4, 5e-4, 5e-4), R, rho);  // a particle without contacts: pressure +0
  const ParticleStress st = particle_stress(s, c);
  CHECK(st.pressure.back() == 0.0);
  CHECK_FALSE(std::signbit(st.pressure.back()));
  for (int n = 1; n <= N; ++n) {  // n-th from the top
    const std::size_t i = std::size_t(N - n);
    INFO("n = " << n);
    CHECK_THAT(st.sigma[i](2, 2), WithinRel(-(2.0 * n - 1) * R * m * g / V, 1e-12));
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (a != 2 || b != 2)
          CHECK(std::abs(st.sigma[i](a, b)) < 1e-12 * std::abs(st.sigma[i](2, 2)));
    CHECK_THAT(st.pressure[i], WithinRel((2.0 * n - 1) * R * m * g / V / 3, 1e-12));
  }
  // The contact load sum of the bottom one: the floor (N W) and the one above ((N - 1) W).
  CHECK_THAT(st.contact_force_sum[0], WithinRel((2.0 * N - 1) * W, 1e-12));
}

TEST_CASE("stress: sum of V_i sigma_i = wall terms - sum x_i (outer) F_i on a settling bed",
          "[analysis]") {
  // 150 cohesive spheres (SJKR, vdW with its gap pairs, friction, rolling) in a 5 x 5 x 6 pile.
  State s;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  const double R = 5e-5;
  for (int k = 0; k < 150; ++k) {
    const int ix = k % 5, iy = (k / 5) % 5, iz = k / 25;
    // A pressed lattice: overlaps with the walls and the neighbours below, small overlaps or
    // vdW gaps (radii 0.995-1.005 R) sideways.
    s.add(k, Vec3(R * (1 + 2 * ix), R * (1 + 2 * iy), R * (0.999 + 1.998 * iz)),
          R * (0.995 + 0.01 * u(rng)), 7870);
  }
  SolverParams p;
  p.dt = 2e-8;
  p.box = Box{10 * R, 10 * R, 20 * R};
  p.wall_sjkr = true;
  p.material = Material{7870, 2e9, 0.29, 0.75, 0.42, 2e-4};
  p.sjkr = true;
  p.k_coh = 0.28;
  p.vdw = true;
  p.vdw_params = {21.1e-20, 1e-10, 1e-6};
  p.rolling = true;
  p.skin = 0.5 * R;
  System sys(p, s);
  for (int k = 0; k < 3000; ++k) sys.step();
  sys.set_record_contacts(true);
  sys.step();
  const State& now = sys.state();
  const std::vector<ContactRecord>& c = sys.contacts();
  std::size_t walls = 0, gaps = 0;
  for (const ContactRecord& r : c) {
    walls += r.j < 0;
    gaps += r.d <= 0;
  }
  REQUIRE(walls > 10);
  REQUIRE(gaps > 0);
  const ParticleStress st = particle_stress(now, c);
  Eigen::Matrix3d lhs = Eigen::Matrix3d::Zero(), rhs = Eigen::Matrix3d::Zero();
  std::vector<Vec3> F(now.size(), Vec3::Zero());
  double scale = 0;
  Vec3 wall_force = Vec3::Zero(), net = Vec3::Zero();
  for (const ContactRecord& r : c) {
    const Vec3 f = contact_force_on_i(r), x_c = contact_point(now, r);
    F[r.i] += f;
    if (r.j >= 0)
      F[std::size_t(r.j)] -= f;
    else {
      rhs += x_c * f.transpose();
      wall_force += f;
    }
    scale += x_c.norm() * f.norm();
  }
  for (std::size_t i = 0; i < now.size(); ++i) {
    lhs += (4.0 / 3.0 * std::numbers::pi * now.R[i] * now.R[i] * now.R[i]) * st.sigma[i];
    rhs -= now.x[i] * F[i].transpose();
    net += F[i];
  }
  INFO(c.size() << " records, " << walls << " walls, " << gaps << " vdW gaps");
  CHECK((lhs - rhs).cwiseAbs().maxCoeff() < 1e-12 * scale);
  // The pair terms cancel from the sum of the forces: what is left is the walls' push.
  CHECK((net - wall_force).cwiseAbs().maxCoeff() < 1e-12 * c.size() * wall_force.norm());
  // The records' forces are the solver's net contact forces.
  for (std::size_t i = 0; i < now.size(); ++i)
    CHECK((F[i] - now.f[i]).norm() <= 1e-9 * (now.f[i].norm() + 1e-12));
}
