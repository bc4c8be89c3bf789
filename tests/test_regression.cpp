// Physics regression pin for the speed work (issue 5): a fixed 2,000-step run from the dense
// benchmark bed (bench/dense-R075.toml) must end with the positions recorded by the code before
// any optimisation, to 1e-9 of the box size per coordinate, matched by particle id (so an internal
// re-ordering of particles does not matter). References in tests/data/regression-*.csv were
// written by the hidden test "[.regression-write]" at commit b87f0cd's solver:
//   build/tests/cohpack_tests "[.regression-write]"
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "sim/run.hpp"
#include "sim/scene.hpp"

using namespace cohpack;

namespace {

constexpr long kSteps = 2000;
constexpr double kRelTol = 1e-9;

struct Case {
  const char* name;
  std::vector<std::string> sets;
  int stride;  // keep every stride-th id in the reference file
};

const Case kHertz{
    "hertz-sjkr-cdt",
    {"contact.model=\"hertz\"", "contact.cohesion=\"sjkr\"", "contact.van_der_waals=false"},
    1};
const Case kHooke{
    "hooke-sjkr-cdt",
    {"contact.model=\"hooke\"", "contact.cohesion=\"sjkr\"", "contact.van_der_waals=false",
     "particles.initial_state=\"" COHPACK_SOURCE_DIR "/bench/data/dense-R075-hooke.csv\""},
    3};

std::string reference_path(const Case& c) {
  return std::string(COHPACK_SOURCE_DIR) + "/tests/data/regression-" + c.name + ".csv";
}

struct Run {
  State state;
  Box box;
};

Run run_case(const Case& c, int threads) {
  Scene scene = load_scene(std::string(COHPACK_SOURCE_DIR) + "/bench/dense-R075.toml", c.sets);
  scene.run.threads = threads;
  const InitialBed bed = make_initial_bed(scene);
  System sys(solver_params(scene, bed.box), bed.state);
  for (long k = 0; k < kSteps; ++k) sys.step();
  return {sys.state(), bed.box};
}

void write_reference(const Case& c) {
  const Run r = run_case(c, 1);
  const State& s = r.state;
  std::vector<std::size_t> order(s.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s.id[a] < s.id[b]; });
  std::FILE* f = std::fopen(reference_path(c).c_str(), "w");
  REQUIRE(f != nullptr);
  std::fprintf(f, "id,x,y,z\n");
  for (std::size_t i : order)
    if (s.id[i] % c.stride == 0)
      std::fprintf(f, "%lld,%.17g,%.17g,%.17g\n", static_cast<long long>(s.id[i]), s.x[i].x(),
                   s.x[i].y(), s.x[i].z());
  std::fclose(f);
}

std::map<std::int64_t, Vec3> read_reference(const Case& c) {
  std::ifstream in(reference_path(c));
  REQUIRE(in.good());
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "id,x,y,z");
  std::map<std::int64_t, Vec3> ref;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream row(line);
    std::int64_t id;
    Vec3 x;
    row >> id >> x[0] >> x[1] >> x[2];
    REQUIRE(!row.fail());
    ref[id] = x;
  }
  return ref;
}

void check_case(const Case& c, int threads) {
  const std::map<std::int64_t, Vec3> ref = read_reference(c);
  const Run r = run_case(c, threads);
  const State& s = r.state;
  const double L = std::max({r.box.lx, r.box.ly, r.box.lz});
  std::size_t matched = 0;
  double worst = 0;
  std::int64_t worst_id = -1;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto it = ref.find(s.id[i]);
    if (it == ref.end()) continue;
    ++matched;
    const double dev = (s.x[i] - it->second).cwiseAbs().maxCoeff() / L;
    if (dev > worst) {
      worst = dev;
      worst_id = s.id[i];
    }
  }
  INFO(c.name << " threads=" << threads << ": worst |dx|/L = " << worst << " (id " << worst_id
              << "), " << matched << " of " << ref.size() << " reference particles");
  CHECK(matched == ref.size());
  CHECK(worst <= kRelTol);
}

}  // namespace

TEST_CASE("Regression: 2000 dense-bed steps match the pre-optimisation positions (Hertz+SJKR+CDT)",
          "[regression]") {
  check_case(kHertz, 1);
}

TEST_CASE("Regression: 2000 dense-bed steps match the pre-optimisation positions (Hooke+SJKR+CDT)",
          "[regression]") {
  check_case(kHooke, 1);
}

TEST_CASE("Regression: the same run on 2 threads matches too (Hertz+SJKR+CDT)", "[regression]") {
  check_case(kHertz, 2);
}

TEST_CASE("Regression: write the reference files (hidden; run only on purpose)",
          "[.regression-write]") {
  write_reference(kHertz);
  write_reference(kHooke);
}
