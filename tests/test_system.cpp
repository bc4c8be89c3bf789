// Many-body checks of the solver: energy in an elastic gas, the neighbour list against brute
// force, history carry-over, determinism, and insertion.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "sim/insertion.hpp"
#include "sim/material.hpp"
#include "sim/neighbour_list.hpp"
#include "sim/rng.hpp"
#include "sim/scene.hpp"
#include "sim/state_io.hpp"
#include "sim/system.hpp"

using namespace cohpack;

namespace {

constexpr double pi = std::numbers::pi;

Material iron(double e = 0.75, double mu = 0.42, double mu_r = 2e-4) {
  Material m;
  m.density = 7870;
  m.youngs_modulus = 2e11;
  m.poisson_ratio = 0.29;
  m.restitution = e;
  m.friction = mu;
  m.rolling_friction = mu_r;
  return m;
}

ParticlesConfig particles(int count, Distribution dist, double R, double width = 0,
                          double sigma = 0, double truncate = 3) {
  ParticlesConfig c;
  c.count = count;
  c.distribution = dist;
  c.radius = R;
  c.width = width;
  c.sigma = sigma;
  c.truncate = truncate;
  return c;
}

// Random non-overlapping particles in `box`, with velocity components uniform in [-v, v].
State random_gas(const ParticlesConfig& cfg, const Box& box, double v, std::uint64_t seed) {
  Rng rng(seed);
  State s = insert_random(draw_radii(cfg, rng), box, 7870, rng);
  for (Vec3& u : s.v) u = Vec3(rng.uniform(-v, v), rng.uniform(-v, v), rng.uniform(-v, v));
  return s;
}

std::uint64_t key(std::uint32_t i, std::uint32_t j) {
  return (std::uint64_t(i) << 32) | j;
}
constexpr std::uint32_t kWallKey = 0xFFFFFFF0u;  // key(i, kWallKey + w): particle i, wall w

bool listed(const NeighbourList& nl, std::uint32_t i, std::uint32_t j) {
  if (i > j) std::swap(i, j);
  const auto first = nl.j.begin() + nl.start[i], last = nl.j.begin() + nl.start[i + 1];
  const auto it = std::lower_bound(first, last, j);
  return it != last && *it == j;
}

// Every pair with centre distance below R_i + R_j + extra is in the list. Returns the number
// of such pairs.
std::size_t check_complete(const NeighbourList& nl, const State& s, double extra) {
  REQUIRE(nl.start.size() == s.size() + 1);
  std::size_t count = 0, missing = 0;
  for (std::uint32_t i = 0; i < s.size(); ++i)
    for (std::uint32_t j = i + 1; j < s.size(); ++j) {
      const double cut = s.R[i] + s.R[j] + extra;
      if ((s.x[i] - s.x[j]).squaredNorm() < cut * cut) {
        ++count;
        if (!listed(nl, i, j)) ++missing;
      }
    }
  CHECK(missing == 0);
  return count;
}

// The list's own structure: CSR, partners > i, sorted, unique; all within reach + skin at build.
void check_structure(const NeighbourList& nl, const State& s, bool at_build) {
  REQUIRE(nl.start.size() == s.size() + 1);
  REQUIRE(nl.j.size() == nl.history.size());
  REQUIRE(nl.start.back() == nl.j.size());
  std::size_t bad = 0;
  for (std::uint32_t i = 0; i < s.size(); ++i)
    for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::uint32_t j = nl.j[k];
      if (j <= i || j >= s.size()) ++bad;
      if (k > nl.start[i] && nl.j[k - 1] >= j) ++bad;
      if (at_build) {
        const double cut = s.R[i] + s.R[j] + nl.reach() + nl.skin();
        if ((s.x[i] - s.x[j]).squaredNorm() >= cut * cut) ++bad;
      }
    }
  CHECK(bad == 0);
}

}  // namespace

TEST_CASE("elastic frictionless gas conserves kinetic energy", "[system]") {
  for (NormalModel model : {NormalModel::Hooke, NormalModel::Hertz}) {
    SolverParams p;
    p.dt = 5e-9;
    p.gravity = Vec3::Zero();
    p.box = Box{1.5e-3, 1.5e-3, 1.5e-3};
    p.material = iron(1.0, 0.0, 0.0);
    p.normal = model;
    p.rolling = true;  // mu_r = 0: must do nothing
    System sys(p, random_gas(particles(250, Distribution::Uniform, 75e-6, 30e-6), p.box, 1.0, 11));
    REQUIRE(sys.touching_count() == 0);
    const double E0 = sys.kinetic_energy();
    sys.set_record_contacts(true);
    std::vector<std::uint64_t> now, before;
    long pair_collisions = 0, wall_collisions = 0, checks = 0;
    double worst = 0, E_last = E0;
    int k = 0;
    for (; k < 2000000 && (pair_collisions < 1200 || sys.touching_count() != 0); ++k) {
      sys.step();
      now.clear();
      for (const ContactRecord& c : sys.contacts())
        now.push_back(key(c.i, c.j >= 0 ? std::uint32_t(c.j) : kWallKey + std::uint32_t(-1 - c.j)));
      std::sort(now.begin(), now.end());
      for (std::uint64_t c : now)
        if (!std::binary_search(before.begin(), before.end(), c))
          ++(std::uint32_t(c) >= kWallKey ? wall_collisions : pair_collisions);
      std::swap(now, before);
      if (sys.touching_count() == 0) {  // no elastic energy stored: kinetic energy is all
        E_last = sys.kinetic_energy();
        worst = std::max(worst, std::abs(E_last / E0 - 1));
        ++checks;
      }
    }
    double spin = 0;
    for (const Vec3& w : sys.state().w) spin = std::max(spin, w.norm());
    INFO(to_string(model) << ": " << k << " steps, " << pair_collisions << " pair and "
                          << wall_collisions << " wall collisions, worst |dE/E| " << worst
                          << ", final " << E_last / E0 - 1 << ", checks " << checks);
    CHECK(pair_collisions >= 1000);
    CHECK(checks > 1000);
    CHECK(worst < 1e-4);
    CHECK(spin == 0.0);  // frictionless: no torques at all
  }
}

TEST_CASE("neighbour list against brute force on random configurations", "[system]") {
  Rng rng(99);
  const Box boxes[] = {{1e-3, 1e-3, 1e-3}, {2e-3, 0.3e-3, 1e-3}, {0.25e-3, 0.25e-3, 2e-3}};
  for (const Box& box : boxes) {
    for (int trial = 0; trial < 4; ++trial) {
      // Polydisperse, overlapping freely, some centres a little outside the box.
      State s;
      for (int i = 0; i < 400; ++i) {
        const double R = rng.uniform(10e-6, 100e-6);
        s.add(i,
              Vec3(rng.uniform(-30e-6, box.lx + 30e-6), rng.uniform(-30e-6, box.ly + 30e-6),
                   rng.uniform(-30e-6, box.lz + 30e-6)),
              R, 7870);
      }
      NeighbourList nl;
      const double reach = trial % 2 ? 1e-6 : 0.0, skin = rng.uniform(2e-6, 40e-6);
      nl.configure(reach, skin);
      nl.build(s, box);
      check_structure(nl, s, true);
      // Exactly the pairs within R_i + R_j + reach + skin.
      const std::size_t n_in = check_complete(nl, s, reach + skin);
      CHECK(nl.pair_count() == n_in);
      CHECK(n_in > 100);
      CHECK(!nl.needs_rebuild(s));
      // Moving one particle by more than half the skin asks for a rebuild.
      s.x[7].x() += 0.51 * skin;
      CHECK(nl.needs_rebuild(s));
    }
  }
}

TEST_CASE("System: the skins are the scene's or their one default", "[system]") {
  SolverParams p;
  p.box = Box{1.2e-3, 1.2e-3, 1.2e-3};
  p.material = iron();
  const ParticlesConfig cfg = particles(50, Distribution::Gaussian, 60e-6, 0, 10e-6, 2.5);
  const State bed = random_gas(cfg, p.box, 0.0, 3);
  const double R = bed.mean_radius();
  {
    const System sys(p, bed);
    CHECK(sys.skin() == default_skin(R));
    CHECK(sys.skin() == 0.5 * R);
    CHECK(sys.near_skin() == default_near_skin(R, sys.skin()));
    CHECK(sys.near_skin() == 0.02 * R);
    CHECK(sys.neighbours().skin() == sys.skin());
  }
  p.skin = 1e-6;  // narrower than the default near skin: the near skin follows it
  {
    const System sys(p, bed);
    CHECK(sys.skin() == 1e-6);
    CHECK(sys.near_skin() == 1e-6);
    CHECK(sys.neighbours().skin() == 1e-6);
  }
  p.skin = 30e-6;
  p.near_skin = 2e-6;
  {
    const System sys(p, bed);
    CHECK(sys.skin() == 30e-6);
    CHECK(sys.near_skin() == 2e-6);
  }
}

TEST_CASE("neighbour list stays complete while System moves the particles", "[system]") {
  SolverParams p;
  p.dt = 1e-8;
  p.gravity = Vec3(0, 0, -9.81);
  p.box = Box{1.2e-3, 1.2e-3, 1.2e-3};
  p.material = iron();
  p.normal = NormalModel::Hooke;
  p.vdw = true;
  p.vdw_params = VdwParams{21.1e-20, 1e-10, 8e-6};  // a wide reach, to test it
  p.rolling = true;
  p.skin = 6e-6;  // small: rebuilds every ~150 steps at 2 m/s
  const ParticlesConfig cfg = particles(300, Distribution::Gaussian, 60e-6, 0, 15e-6, 2.5);
  System sys(p, random_gas(cfg, p.box, 2.0, 5));
  const NeighbourList& nl = sys.neighbours();
  REQUIRE(nl.reach() == 8e-6);
  check_structure(nl, sys.state(), true);
  check_complete(nl, sys.state(), nl.reach() + nl.skin());
  std::int64_t builds = nl.builds();
  long rebuilds_seen = 0, touching_steps = 0;
  for (int k = 0; k < 4000; ++k) {
    sys.step();
    const State& s = sys.state();
    if (nl.builds() != builds) {  // rebuilt this step, at the current positions
      builds = nl.builds();
      ++rebuilds_seen;
      check_structure(nl, s, true);
      check_complete(nl, s, nl.reach() + nl.skin());
    } else {
      check_structure(nl, s, false);
    }
    check_complete(nl, s, nl.reach());
    if (sys.touching_count() > 0) ++touching_steps;
  }
  INFO("rebuilds " << rebuilds_seen << ", steps with contacts " << touching_steps);
  CHECK(rebuilds_seen >= 10);
  CHECK(touching_steps > 100);
}

TEST_CASE("tangential history is carried across a rebuild", "[system]") {
  SECTION("hand-set histories, particles moved within the skin") {
    Rng rng(3);
    State s;
    const Box box{0.6e-3, 0.6e-3, 0.6e-3};
    for (int i = 0; i < 300; ++i)
      s.add(i, Vec3(rng.uniform(0, box.lx), rng.uniform(0, box.ly), rng.uniform(0, box.lz)),
            rng.uniform(20e-6, 50e-6), 7870);
    NeighbourList nl;
    nl.configure(0.0, 20e-6);
    nl.build(s, box);
    REQUIRE(nl.pair_count() > 200);
    const auto tag = [](std::uint32_t i, std::uint32_t j) {
      return Vec3(1e-9 * i + 1e-12 * j, -1e-9 * j, 1e-15 * (i + j) + 1.0 / 3.0e9);
    };
    for (std::uint32_t i = 0; i < s.size(); ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k)
        nl.history[k].xi = tag(i, nl.j[k]);
    const NeighbourList old = nl;
    for (Vec3& x : s.x) x += Vec3(rng.uniform(-15e-6, 15e-6), rng.uniform(-15e-6, 15e-6), 0);
    nl.build(s, box);
    long kept = 0, fresh = 0, wrong = 0;
    for (std::uint32_t i = 0; i < s.size(); ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        const std::uint32_t j = nl.j[k];
        if (listed(old, i, j)) {
          ++kept;
          if (nl.history[k].xi != tag(i, j)) ++wrong;  // bit for bit
        } else {
          ++fresh;
          if (nl.history[k].xi != Vec3::Zero()) ++wrong;
        }
      }
    INFO("kept " << kept << " fresh " << fresh);
    CHECK(wrong == 0);
    CHECK(kept > 100);
    CHECK(fresh > 0);
  }

  SECTION("re-numbered particles: reorder() then build() keeps every history, sign-flipped") {
    Rng rng(4);
    State s;
    const Box box{0.6e-3, 0.6e-3, 0.6e-3};
    for (int i = 0; i < 300; ++i)
      s.add(i, Vec3(rng.uniform(0, box.lx), rng.uniform(0, box.ly), rng.uniform(0, box.lz)),
            rng.uniform(20e-6, 50e-6), 7870);
    NeighbourList nl;
    nl.configure(0.0, 20e-6);
    nl.build(s, box);
    const auto tag = [](std::uint32_t i, std::uint32_t j) {  // the spring of (i, j), i < j
      return Vec3(1e-9 * i + 1e-12 * j, -1e-9 * j, 1e-15 * (i + j) + 1.0 / 3.0e9);
    };
    for (std::uint32_t i = 0; i < s.size(); ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        nl.history[k].xi = tag(i, nl.j[k]);
        nl.history[k].E_t = 1e-15 * (i + 1);
      }
    // A random permutation: old index i becomes new_of[i].
    std::vector<std::uint32_t> old_of(s.size());
    for (std::uint32_t i = 0; i < s.size(); ++i) old_of[i] = i;
    for (std::size_t i = old_of.size() - 1; i > 0; --i)
      std::swap(old_of[i], old_of[std::size_t(rng.uniform() * double(i + 1)) % (i + 1)]);
    std::vector<std::uint32_t> new_of(s.size());
    for (std::uint32_t k = 0; k < s.size(); ++k) new_of[old_of[k]] = k;
    State t = s;
    for (std::uint32_t k = 0; k < s.size(); ++k) {
      t.id[k] = s.id[old_of[k]];
      t.x[k] = s.x[old_of[k]];
      t.R[k] = s.R[old_of[k]];
    }
    const std::size_t pairs = nl.pair_count();
    nl.reorder(new_of);
    nl.build(t, box);
    REQUIRE(nl.pair_count() == pairs);
    long flipped = 0, wrong = 0;
    for (std::uint32_t a = 0; a < t.size(); ++a)
      for (std::uint32_t k = nl.start[a]; k < nl.start[a + 1]; ++k) {
        const std::uint32_t i = old_of[a], j = old_of[nl.j[k]];
        const Vec3 expect = i < j ? tag(i, j) : Vec3(-tag(j, i));
        if (i > j) ++flipped;
        if (nl.history[k].xi != expect) ++wrong;  // bit for bit
        if (nl.history[k].E_t != 1e-15 * (std::min(i, j) + 1)) ++wrong;
      }
    INFO("pairs " << pairs << ", flipped " << flipped);
    CHECK(flipped > 50);
    CHECK(wrong == 0);
  }

  SECTION("real contacts in a System keep xi exactly through a forced rebuild") {
    SolverParams p;
    p.dt = 1e-8;
    p.gravity = Vec3(0, 0, -9.81);
    p.box = Box{1.0e-3, 1.0e-3, 1.0e-3};
    p.material = iron();
    p.normal = NormalModel::Hertz;
    p.vdw = true;  // sticky, so contacts last and build up tangential springs
    p.vdw_params = VdwParams{21.1e-20, 1e-10, 1e-6};
    p.rolling = true;
    // A simple cubic lattice of touching spheres (overlap 1 nm), held together by vdW, with
    // random velocities and spins: the contacts last and build up tangential springs.
    const double R = 60e-6, a = 2 * R - 1e-9;
    State s0;
    Rng rng(21);
    for (int x = 0; x < 5; ++x)
      for (int y = 0; y < 5; ++y)
        for (int z = 0; z < 5; ++z) {
          s0.add(long(s0.size()), Vec3(2e-4 + a * x, 2e-4 + a * y, 2e-4 + a * z), R, 7870);
          s0.v.back() = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * 1e-3;
          s0.w.back() = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * 20.0;
        }
    System sys(p, s0);
    for (int k = 0; k < 500; ++k) sys.step();
    NeighbourList copy = sys.neighbours();
    copy.build(sys.state(), p.box);
    const NeighbourList& nl = sys.neighbours();
    const State& s = sys.state();
    long with_history = 0, wrong = 0;
    for (std::uint32_t i = 0; i < s.size(); ++i)
      for (std::uint32_t k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        if (nl.history[k].xi == Vec3::Zero()) continue;
        ++with_history;
        const std::uint32_t j = nl.j[k];
        const auto first = copy.j.begin() + copy.start[i],
                   last = copy.j.begin() + copy.start[i + 1];
        const auto it = std::lower_bound(first, last, j);
        if (it == last || *it != j ||
            copy.history[std::size_t(it - copy.j.begin())].xi != nl.history[k].xi)
          ++wrong;
      }
    INFO("pairs with history " << with_history);
    CHECK(with_history > 200);
    CHECK(wrong == 0);
  }
}

TEST_CASE("the same initial state gives bit-identical runs", "[system]") {
  SolverParams p;
  p.dt = 1e-8;
  p.gravity = Vec3(0, 0, -9.81);
  p.box = Box{1.0e-3, 1.0e-3, 1.0e-3};
  p.material = iron();
  p.normal = NormalModel::Hertz;
  p.sjkr = true;
  p.k_coh = 0.28;
  p.vdw = true;
  p.vdw_params = VdwParams{21.1e-20, 1e-10, 1e-6};
  p.rolling = true;
  p.wall_sjkr = true;
  const State init =
      random_gas(particles(250, Distribution::Gaussian, 60e-6, 0, 8e-6), p.box, 1.0, 8);
  const auto run = [&](int threads) {
    p.threads = threads;
    System sys(p, init);
    long touching = 0;
    // Threaded steps cost a few barriers each, slow on a loaded host: fewer of them.
    const int steps = threads == 1 ? 3000 : 300;
    for (int k = 0; k < steps; ++k) {
      sys.step();
      touching += long(sys.touching_count());
    }
    if (threads == 1) CHECK(touching > 1000);
    return sys.state();
  };
  for (int threads : {1, 2}) {
    INFO("threads " << threads);
    const State a = run(threads), b = run(threads);
    CHECK(a.x == b.x);
    CHECK(a.v == b.v);
    CHECK(a.w == b.w);
    CHECK(a.x != init.x);
  }
}

namespace {
// A sticky gas (Hertz + SJKR + vdW + CDT, walls with SJKR) in a 0.8 mm box: colliding pairs stick,
// clusters drift across the sorting cells while their contacts hold.
SolverParams sticky_gas_params() {
  SolverParams p;
  p.dt = 1e-8;
  p.gravity = Vec3(0, 0, -9.81);
  p.box = Box{0.8e-3, 0.8e-3, 0.8e-3};
  p.material = iron();
  p.normal = NormalModel::Hertz;
  p.sjkr = true;
  p.k_coh = 0.28;
  p.vdw = true;
  p.vdw_params = VdwParams{21.1e-20, 1e-10, 1e-6};
  p.rolling = true;
  p.wall_sjkr = true;
  return p;
}

}  // namespace

// With several threads the solver re-orders the particles spatially at every list build,
// carrying each pair's tangential spring into the new indices (-xi when the pair's order flips).
// A sticky gas forms clusters that drift across the sorting cells while their contacts hold:
// the 2-thread run, re-sorted many times, must follow the 1-thread run particle by particle.
TEST_CASE("2 threads: spatial re-ordering at rebuilds keeps the history and the trajectories",
          "[system]") {
  SolverParams p = sticky_gas_params();
  const State init = random_gas(particles(500, Distribution::Uniform, 40e-6, 10e-6), p.box, 0.3, 5);
  constexpr int kSteps = 12000;
  struct Result {
    State state;
    long touching = 0, reorders_in_contact = 0;
    std::int64_t builds = 0;
  };
  const auto run = [&](int threads) {
    p.threads = threads;
    System sys(p, init);
    Result r;
    std::vector<std::int64_t> ids = sys.state().id;
    for (int k = 0; k < kSteps; ++k) {
      sys.step();
      r.touching += long(sys.touching_count());
      if (sys.state().id != ids) {
        if (sys.touching_count() > 0) ++r.reorders_in_contact;
        ids = sys.state().id;
      }
    }
    r.state = sys.state();
    r.builds = sys.neighbours().builds();
    return r;
  };
  const Result one = run(1), two = run(2);
  INFO("builds " << two.builds << ", re-orders with contacts " << two.reorders_in_contact
                 << ", touching " << two.touching);
  CHECK(one.reorders_in_contact == 0);  // one thread keeps the given order
  CHECK(two.reorders_in_contact >= 4);
  CHECK(two.touching > 3 * kSteps / 2);
  CHECK(one.touching == two.touching);
  std::vector<std::size_t> at(one.state.size());
  for (std::size_t i = 0; i < two.state.size(); ++i) at[std::size_t(two.state.id[i])] = i;
  double worst = 0;
  for (std::size_t i = 0; i < one.state.size(); ++i) {
    const std::size_t k = at[std::size_t(one.state.id[i])];
    worst = std::max(
        {worst, (one.state.x[i] - two.state.x[k]).cwiseAbs().maxCoeff() / p.box.lx,
         (one.state.w[i] - two.state.w[k]).norm() / std::max(one.state.w[i].norm(), 1e-300)});
  }
  INFO("worst deviation " << worst);
  CHECK(worst <= 1e-11);  // round-off from the summation order, grown by the collisions
  // The state file lists the particles by id whatever the solver's order.
  const std::filesystem::path csv = std::filesystem::temp_directory_path() / "cohpack-order.csv";
  write_state_csv(csv, two.state);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<long> ids;
  while (std::getline(in, line)) ids.push_back(std::stol(line.substr(0, line.find(','))));
  std::filesystem::remove(csv);
  CHECK(ids.size() == two.state.size());
  CHECK(std::is_sorted(ids.begin(), ids.end()));
  CHECK(two.state.id !=
        one.state.id);  // round-off from the summation order, grown by the collisions
}

// A snapshot restored into a fresh System (what a checkpoint does) must step on bit-identically,
// also on 2 threads where the fresh System first sorts the snapshot's particles by their current
// positions (an order that differs from the snapshot's once particles have moved since the list
// build). And recording the contacts (output steps: the one-contact pair loop) must not change
// the run (the other steps: the batched loop), vdW pairs across a gap included.
TEST_CASE("restored snapshots and recorded steps continue bit-identically (1 and 2 threads)",
          "[system]") {
  SolverParams p = sticky_gas_params();
  p.wall_vdw = true;
  const State init = random_gas(particles(500, Distribution::Uniform, 40e-6, 10e-6), p.box, 0.3, 6);
  const auto same = [](const State& a, const State& b) {
    return a.id == b.id && a.x == b.x && a.v == b.v && a.w == b.w && a.f == b.f;
  };
  for (const int threads : {1, 2}) {
    CAPTURE(threads);
    p.threads = threads;
    System a(p, init), recorded(p, init);
    recorded.set_record_contacts(true);
    std::unique_ptr<System> b;  // restored from a's snapshot, stepped beside a
    int b_steps = 0;
    long restores = 0, reordered = 0, mismatches = 0, tally_mismatches = 0, touching_steps = 0;
    for (int k = 1; k <= 8000; ++k) {
      a.step();
      recorded.step();
      // The batched loop's contact count and deepest overlap against the one-contact loop's.
      if (a.touching_count() != recorded.touching_count() ||
          a.max_overlap_ratio() != recorded.max_overlap_ratio())
        ++tally_mismatches;
      touching_steps += recorded.touching_count() > 0;
      if (b) {
        b->step();
        if (++b_steps == 200) {
          ++restores;
          if (!same(a.state(), b->state())) ++mismatches;
          if (a.energies().dissipated != b->energies().dissipated) ++mismatches;
          b.reset();
        }
      }
      if (k % 1000 == 0 && !b) {
        const SystemSnapshot snap = a.snapshot();
        b = std::make_unique<System>(p, snap.state);
        if (b->state().id != snap.state.id) ++reordered;  // the fresh System sorted differently
        b->restore(snap);
        b_steps = 0;
      }
    }
    // The uninterrupted run against the one that recorded every step.
    CHECK(same(a.state(), recorded.state()));
    CHECK(a.energies().dissipated == recorded.energies().dissipated);
    CHECK(recorded.contacts().size() > 30);
    CHECK(tally_mismatches == 0);
    CHECK(touching_steps > 4000);
    INFO("restores " << restores << ", re-ordered by the fresh System " << reordered);
    CHECK(mismatches == 0);
    if (threads == 2) CHECK(reordered >= 2);
  }
}

// Each step walks per-thread near lists (list entries within reach + near_skin, rebuilt after a
// particle travels 0.45 near_skin) instead of the whole list. They only decide which entries are
// looked at, so any near skin must give the same run, bit for bit: rebuilt every step (a tiny
// skin), the default, and the Verlet skin itself (rarely rebuilt). A near list that missed a pair
// coming into reach, or kept a stale history, would change the trajectories.
TEST_CASE("near lists: any near skin gives the same run, bit for bit (1 and 2 threads)",
          "[system]") {
  SolverParams p = sticky_gas_params();
  p.wall_vdw = true;
  const State init = random_gas(particles(400, Distribution::Uniform, 40e-6, 10e-6), p.box, 0.5, 9);
  for (const int threads : {1, 2}) {
    CAPTURE(threads);
    p.threads = threads;
    struct Result {
      State state;
      double E_diss = 0;
      std::int64_t near_builds = 0;
      long touching = 0;
    };
    const auto run = [&](std::optional<double> near_skin) {
      SolverParams q = p;
      q.near_skin = near_skin;
      System sys(q, init);
      Result r;
      for (int k = 0; k < 4000; ++k) {
        sys.step();
        r.touching += long(sys.touching_count());
      }
      r.state = sys.state();
      r.E_diss = sys.energies().dissipated;
      r.near_builds = sys.near_stats().builds;
      return r;
    };
    const Result tiny = run(1e-15), standard = run(std::nullopt), wide = run(1e-3);
    INFO("near builds: tiny skin " << tiny.near_builds << ", default " << standard.near_builds
                                   << ", Verlet skin " << wide.near_builds << "; touching "
                                   << standard.touching);
    CHECK(tiny.near_builds >= 4000);
    CHECK(standard.near_builds >= 10);
    CHECK(standard.near_builds < tiny.near_builds / 4);
    CHECK(wide.near_builds < standard.near_builds);
    CHECK(standard.touching > 4000);
    for (const Result* r : {&tiny, &wide}) {
      CHECK(r->state.x == standard.state.x);
      CHECK(r->state.v == standard.state.v);
      CHECK(r->state.w == standard.state.w);
      CHECK(r->E_diss == standard.E_diss);
    }
  }
}

TEST_CASE("insertion: radii distributions", "[system]") {
  Rng rng(17);
  const double R = 75e-6;

  SECTION("mono") {
    const std::vector<double> r = draw_radii(particles(500, Distribution::Mono, R), rng);
    REQUIRE(r.size() == 500);
    CHECK(std::all_of(r.begin(), r.end(), [R](double x) { return x == R; }));
    const RadiusStats st = radius_stats(r);
    CHECK(st.mean == Approx(R).epsilon(1e-14));
    CHECK(st.std == 0);  // exactly: the log and summary.json print 0, not 1.8e-19 m
    CHECK(st.min == R);
    CHECK(st.max == R);
  }

  SECTION("uniform: the evenly spaced set, shuffled") {
    const double width = 40e-6;
    for (int N : {2, 11, 1000}) {
      std::vector<double> r = draw_radii(particles(N, Distribution::Uniform, R, width), rng);
      REQUIRE(int(r.size()) == N);
      const RadiusStats st = radius_stats(r);
      std::vector<double> sorted = r;
      std::sort(sorted.begin(), sorted.end());
      double worst = 0;
      for (int k = 0; k < N; ++k)
        worst = std::max(worst, std::abs(sorted[k] - (R - width / 2 + width * k / (N - 1))));
      CHECK(worst <= 1e-12 * R);
      CHECK(st.min == Approx(R - width / 2).epsilon(1e-12));
      CHECK(st.max == Approx(R + width / 2).epsilon(1e-12));
      CHECK(std::abs(st.mean - R) <= 1e-12 * R);
      // Sample std of N evenly spaced values: width/sqrt(12) sqrt(N (N + 1)) / (N - 1).
      CHECK(
          st.std ==
          Approx(width / std::sqrt(12.0) * std::sqrt(double(N) * (N + 1)) / (N - 1)).epsilon(1e-9));
      if (N == 1000) {
        CHECK(std::abs(st.std / (width / std::sqrt(12.0) * std::sqrt(N / (N - 1.0))) - 1) < 0.01);
        CHECK(r != sorted);  // random order
      }
    }
  }

  SECTION("gaussian, redrawn outside the truncation") {
    const int N = 20000;
    const double sigma = 6.665e-6;
    for (double truncate : {3.0, 1.0}) {
      const std::vector<double> r =
          draw_radii(particles(N, Distribution::Gaussian, R, 0, sigma, truncate), rng);
      const RadiusStats st = radius_stats(r);
      // Standard deviation of a normal truncated at +-c: sqrt(1 - 2c phi(c) / (2 Phi(c) - 1)).
      const double c = truncate;
      const double phi = std::exp(-0.5 * c * c) / std::sqrt(2 * pi);
      const double factor = std::sqrt(1 - 2 * c * phi / std::erf(c / std::sqrt(2.0)));
      INFO("truncate " << truncate << " mean " << st.mean << " std " << st.std << " expected "
                       << factor * sigma);
      CHECK(std::abs(st.mean - R) < 4 * sigma / std::sqrt(double(N)));
      CHECK(std::abs(st.std / (factor * sigma) - 1) < 0.05);
      CHECK(st.min >= R - truncate * sigma);
      CHECK(st.max <= R + truncate * sigma);
      if (truncate == 3.0) {
        CHECK(std::abs(st.std / sigma - 1) < 0.05);
      }
    }
  }
}

TEST_CASE("insertion: placement, porosity, seeds, a too-full box", "[system]") {
  const ParticlesConfig cfg = particles(800, Distribution::Gaussian, 75e-6, 0, 6.665e-6, 3);
  const double lx = 1.5e-3, ly = 1.5e-3, porosity = 0.75;
  const auto make = [&](std::uint64_t seed, Box& box) {
    Rng rng(seed);
    const std::vector<double> radii = draw_radii(cfg, rng);
    box = Box{lx, ly, box_height_for_porosity(radii, lx, ly, porosity)};
    return insert_random(radii, box, 7870, rng);
  };
  Box box;
  const State s = make(42, box);
  REQUIRE(s.size() == 800);
  CHECK(std::abs(1 - s.particle_volume() / (box.lx * box.ly * box.lz) - porosity) <= 1e-12);

  long overlaps = 0, outside = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    for (int a = 0; a < 3; ++a) {
      const double L = a == 0 ? box.lx : a == 1 ? box.ly : box.lz;
      if (s.x[i][a] - s.R[i] < 0 || s.x[i][a] + s.R[i] > L) ++outside;
    }
    for (std::size_t j = i + 1; j < s.size(); ++j)
      if ((s.x[i] - s.x[j]).norm() < s.R[i] + s.R[j]) ++overlaps;
    CHECK(s.v[i] == Vec3::Zero());
    CHECK(s.w[i] == Vec3::Zero());
    CHECK(s.m[i] == Approx(7870 * 4.0 / 3.0 * pi * std::pow(s.R[i], 3)).epsilon(1e-14));
  }
  CHECK(overlaps == 0);
  CHECK(outside == 0);

  Box box2, box3;
  const State same = make(42, box2), other = make(43, box3);
  CHECK(box2.lz == box.lz);
  CHECK(same.x == s.x);
  CHECK(same.R == s.R);
  CHECK(other.x != s.x);

  // A box that cannot hold the particles (random sequential packing stops near 0.38).
  Rng rng(1);
  const std::vector<double> radii = draw_radii(particles(400, Distribution::Mono, 75e-6), rng);
  const Box full{1e-3, 1e-3, box_height_for_porosity(radii, 1e-3, 1e-3, 0.45)};
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_THROWS_AS(insert_random(radii, full, 7870, rng, 2000), InsertionError);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(seconds < 2.0);
  // Thinner than a particle.
  CHECK_THROWS_AS(insert_random(radii, Box{1e-4, 1e-3, 1e-3}, 7870, rng), InsertionError);
}

// The threads' chunk boundaries are multiples of 8 rows, so no cache line holds two threads'
// rows only if each array starts on a line (LineAligned), also after a System sorted and copied
// the state and after appends grew it.
TEST_CASE("the state's Vec3 arrays start on cache lines", "[system]") {
  SolverParams p = sticky_gas_params();
  p.threads = 2;
  State init = random_gas(particles(301, Distribution::Uniform, 40e-6, 10e-6), p.box, 0.3, 6);
  init.add(999, Vec3(1e-4, 1e-4, 1e-4), 40e-6, 7800);
  const auto on_line = [](const auto& a) {
    return reinterpret_cast<std::uintptr_t>(a.data()) % 64 == 0;
  };
  const System sys(p, init);
  for (const State* s : {static_cast<const State*>(&init), &sys.state()}) {
    CHECK(on_line(s->x));
    CHECK(on_line(s->v));
    CHECK(on_line(s->w));
    CHECK(on_line(s->f));
    CHECK(on_line(s->t));
  }
}
