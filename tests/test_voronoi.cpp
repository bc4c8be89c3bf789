// The radical Voronoi tessellation (voronoi/) against packings with known cells: a touching simple
// cubic lattice (every cell a cube, pi/6), FCC (interior cells rhombic dodecahedra,
// pi/(3 sqrt 2)), a periodic layered bidisperse packing whose radical cells differ from the plain
// ones, and the cells filling the container.
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>

#include "sim/fileio.hpp"
#include "voronoi/voronoi.hpp"

using namespace cohpack;
using Catch::Matchers::WithinAbs;
using Catch::Matchers::WithinRel;

namespace {

constexpr double kRho = 7870;

double sum_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s;
}

// n x n x n touching spheres of radius R on a simple cubic lattice of spacing 2R, filling
// [0, 2nR]^3.
State simple_cubic(int n, double R) {
  State s;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        s.add(s.size(), Vec3(2 * i + 1, 2 * j + 1, 2 * k + 1) * R, R, kRho);
  return s;
}

voronoi::Container walls(const Vec3& hi) {
  return {analysis::Aabb{Vec3::Zero(), hi}};
}

}  // namespace

TEST_CASE("voronoi: a touching simple cubic lattice has cubic cells, pi/6 each", "[voronoi]") {
  // At R = 75 um (the paper's) as well as 1: lengths go to voro++ in mean radii.
  const double R = GENERATE(1.0, 7.5e-5);
  const int n = 5;
  const State s = simple_cubic(n, R);
  const voronoi::Container c = walls(Vec3::Constant(2 * n * R));
  const voronoi::Cells cells = voronoi::tessellate(s, c);
  REQUIRE(cells.with_cell == s.size());
  const std::vector<double> phi = voronoi::solid_fractions(s, cells);
  for (std::size_t i = 0; i < s.size(); ++i) {
    INFO("particle " << i);
    CHECK_THAT(cells.volume[i], WithinRel(8 * R * R * R, 1e-12));
    CHECK_THAT(phi[i], WithinRel(std::numbers::pi / 6, 1e-12));
  }
  CHECK_THAT(sum_of(cells.volume), WithinRel(c.bounds.volume(), 1e-9));
}

TEST_CASE("voronoi: FCC interior cells are rhombic dodecahedra, pi/(3 sqrt 2)", "[voronoi]") {
  // n^3 conventional cells (cube side a = 2 sqrt 2 R, touching neighbours at a / sqrt 2 = 2R),
  // shifted by a/4 so that no centre lies on a wall: coordinates a/4 + m a/2, m = 0 .. 2n-1,
  // with m_x + m_y + m_z even. A cell is the dodecahedron (reaching a/2 along the axes) when
  // its 12 neighbours exist and it stays inside the container: every coordinate within
  // [3a/4, na - 3a/4], i.e. m = 1 .. 2n-2 on each axis, half of them of even sum.
  const double R = 1.0, a = 2 * std::numbers::sqrt2 * R;
  const int n = 4;
  State s;
  for (int mz = 0; mz < 2 * n; ++mz)
    for (int my = 0; my < 2 * n; ++my)
      for (int mx = 0; mx < 2 * n; ++mx)
        if ((mx + my + mz) % 2 == 0)
          s.add(s.size(), Vec3(0.25 + 0.5 * mx, 0.25 + 0.5 * my, 0.25 + 0.5 * mz) * a, R, kRho);
  REQUIRE(s.size() == std::size_t(4 * n * n * n));
  const voronoi::Container c = walls(Vec3::Constant(n * a));
  const voronoi::Cells cells = voronoi::tessellate(s, c);
  REQUIRE(cells.with_cell == s.size());
  const std::vector<double> phi = voronoi::solid_fractions(s, cells);
  const double tol = 1e-9 * a;
  std::size_t interior = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const bool in =
        (s.x[i].array() > 0.75 * a - tol).all() && (s.x[i].array() < n * a - 0.75 * a + tol).all();
    if (!in) continue;
    ++interior;
    INFO("particle " << i << " at " << s.x[i].transpose());
    CHECK_THAT(cells.volume[i], WithinRel(a * a * a / 4, 1e-12));
    CHECK_THAT(phi[i], WithinRel(std::numbers::pi / (3 * std::numbers::sqrt2), 1e-12));
  }
  CHECK(interior == std::size_t((2 * n - 2) * (2 * n - 2) * (2 * n - 2) / 2));
  CHECK_THAT(sum_of(cells.volume), WithinRel(c.bounds.volume(), 1e-9));
}

TEST_CASE("voronoi: layered bidisperse packing, radical cells 8 and 4, plain ones 6 and 6",
          "[voronoi]") {
  // Square layers of spacing 2, radius 1 and 0.5 alternating by layer, 1.5 apart (a big and a
  // small sphere above it touch), periodic on every axis. The radical plane between the layers
  // is where z^2 - 1 = (z - 1.5)^2 - 0.25, z = 1: a big sphere's cell is 2 x 2 x 2, a small
  // one's 2 x 2 x 1; the plain Voronoi plane halves the gap, 2 x 2 x 1.5 each.
  const int side = 3, layers = 4;
  State s;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i)
        s.add(s.size(), Vec3(1 + 2 * i, 1 + 2 * j, 0.75 + 1.5 * k), k % 2 == 0 ? 1.0 : 0.5, kRho);
  voronoi::Container c{analysis::Aabb{Vec3::Zero(), Vec3(2 * side, 2 * side, 1.5 * layers)}};
  c.periodic = {true, true, true};
  const voronoi::Cells radical = voronoi::tessellate(s, c, voronoi::Weighting::Radical);
  const voronoi::Cells plain = voronoi::tessellate(s, c, voronoi::Weighting::Plain);
  REQUIRE(radical.with_cell == s.size());
  REQUIRE(plain.with_cell == s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    INFO("particle " << i << ", radius " << s.R[i]);
    CHECK_THAT(radical.volume[i], WithinRel(s.R[i] == 1.0 ? 8.0 : 4.0, 1e-12));
    CHECK_THAT(plain.volume[i], WithinRel(6.0, 1e-12));
  }
  CHECK_THAT(sum_of(radical.volume), WithinRel(c.bounds.volume(), 1e-9));
  CHECK_THAT(sum_of(plain.volume), WithinRel(c.bounds.volume(), 1e-9));
}

TEST_CASE("voronoi: the cells of a random polydisperse packing fill the container", "[voronoi]") {
  // 800 non-overlapping spheres, radii uniform in [40, 110] um, inside a 2 x 1.5 x 1 mm box.
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  const Vec3 hi(2e-3, 1.5e-3, 1e-3);
  State s;
  while (s.size() < 800) {
    const double R = 4e-5 + 7e-5 * u(rng);
    const Vec3 x =
        Vec3::Constant(R) + Vec3(u(rng), u(rng), u(rng)).cwiseProduct(hi - Vec3::Constant(2 * R));
    bool free = true;
    for (std::size_t j = 0; j < s.size() && free; ++j) free = (x - s.x[j]).norm() > R + s.R[j];
    if (free) s.add(s.size(), x, R, kRho);
  }
  const voronoi::Container c = walls(hi);
  const voronoi::Cells cells = voronoi::tessellate(s, c);
  REQUIRE(cells.with_cell == s.size());
  CHECK_THAT(sum_of(cells.volume), WithinRel(c.bounds.volume(), 1e-9));
  // Spheres apart: each lies inside its own radical cell, so V_sphere / V_cell < 1.
  for (double phi : voronoi::solid_fractions(s, cells)) {
    CHECK(phi > 0);
    CHECK(phi < 1);
  }
}

TEST_CASE("voronoi: a packing's container ends at the highest top; statistics and CSV",
          "[voronoi]") {
  // A 6 x 6 x 6 simple cubic lattice (R = 50 um) in a box twice as tall: the container stops at
  // the top of the lattice, so every cell is a cube again; the core box (2 mean radii from the
  // side walls and the floor, and from the bed height H = 12 R) holds the 4 x 4 x 4 centres
  // away from the lattice's faces.
  const double R = 5e-5;
  const int n = 6;
  State s = simple_cubic(n, R);
  const Box box{2 * n * R, 2 * n * R, 4 * n * R};
  const voronoi::Voronoi v = voronoi::analyze(s, box);
  CHECK(v.container.bounds.hi.z() == Approx(2 * n * R).epsilon(1e-15));
  REQUIRE(v.cells.with_cell == s.size());
  REQUIRE(v.mean);
  CHECK_THAT(*v.mean, WithinRel(std::numbers::pi / 6, 1e-12));
  REQUIRE(v.std_dev);
  CHECK_THAT(*v.std_dev, WithinAbs(0, 1e-12));
  REQUIRE(v.mean_core);
  CHECK_THAT(*v.mean_core, WithinRel(std::numbers::pi / 6, 1e-12));
  CHECK(v.core_particles == 4 * 4 * 4);
  CHECK(v.histogram.total() == s.size());

  const nlohmann::json j = voronoi::to_json(v);
  CHECK_THAT(j["mean"].get<double>(), WithinRel(std::numbers::pi / 6, 1e-12));
  CHECK(j["cells"] == s.size());
  CHECK(j["histogram"]["counts"].size() == 50);
  CHECK(j["histogram"]["edges"].size() == 51);

  // A particle moved outside the box has no cell: NaN, left out of the statistics.
  s.x[0] = Vec3(-R, R, R);
  const voronoi::Voronoi w = voronoi::analyze(s, box);
  CHECK(w.cells.with_cell == s.size() - 1);
  CHECK(std::isnan(w.local_solid_fraction[0]));
  CHECK(w.histogram.total() == s.size() - 1);

  const auto dir = std::filesystem::temp_directory_path() / "cohpack-test-voronoi";
  std::filesystem::create_directories(dir);
  voronoi::write_csv(dir / "voronoi.csv", s, w);
  std::ifstream in(dir / "voronoi.csv");
  std::string header, first, line, last;
  std::getline(in, header);
  std::getline(in, first);
  while (std::getline(in, line)) last = line;
  CHECK(header == "id,x_m,y_m,z_m,radius_m,cell_volume_m3,local_solid_fraction,core");
  CHECK(first.find(",nan,nan,0") != std::string::npos);
  // The opposite corner, far from the gap (its neighbours' cells take that in): a cube still.
  const std::string phi = last.substr(last.rfind(',', last.size() - 3) + 1);
  CHECK_THAT(std::stod(phi.substr(0, phi.find(','))), WithinRel(std::numbers::pi / 6, 1e-12));
  std::filesystem::remove_all(dir);
}

TEST_CASE("voronoi: an empty container is refused", "[voronoi]") {
  const State s = simple_cubic(2, 1.0);
  CHECK_THROWS_AS(voronoi::tessellate(s, walls(Vec3(4, 4, 0))), InputError);
  // An empty state has no cells and no statistics.
  const voronoi::Voronoi v = voronoi::analyze(State{}, Box{1, 1, 1});
  CHECK(v.cells.with_cell == 0);
  CHECK(!v.mean);
  CHECK(!v.mean_core);
}
