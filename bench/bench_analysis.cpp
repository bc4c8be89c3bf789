// Time of the whole analysis of a packing (what `cohpack run` computes for its final frame and
// `cohpack analyze` for any frame): analysis::analyze with the contacts (porosity, coordination,
// RDF, forces, stress, rattlers, walls, fabric, force balance) and the radical Voronoi
// tessellation (voronoi/, voro++), on the paper's 4500-particle R = 75 um bed
// (bench/data/dense-R075.csv, the bed bench_step uses) and a 1e5-particle bed made of it (tiled
// 5 x 5 side by side, the lowest 1e5 centres kept). The contacts come from one force evaluation
// of the solver on that bed. Prints, per bed, the median wall time of `--repeat` runs of each
// part (and the tessellation's median CPU time: steadier on a shared machine; it runs on one
// thread).
//   bench_analysis [--scene bench/dense-R075.toml] [--repeat N] [--particles N]...
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <numeric>
#include <string>
#include <vector>

#include "sim/analysis.hpp"
#include "sim/run.hpp"
#include "sim/system.hpp"
#include "voronoi/voronoi.hpp"

using namespace cohpack;

namespace {

// The bed tiled copies x copies in x and y, and of that the `count` particles with the lowest
// centres (the bed cut flat at a height), in a box copies x wider and longer.
std::pair<State, Box> tiled(const State& bed, const Box& box, double rho, int copies,
                            std::size_t count) {
  State all;
  for (int cy = 0; cy < copies; ++cy)
    for (int cx = 0; cx < copies; ++cx)
      for (std::size_t i = 0; i < bed.size(); ++i)
        all.add(std::int64_t(all.size()), bed.x[i] + Vec3(cx * box.lx, cy * box.ly, 0), bed.R[i],
                rho);
  std::vector<std::size_t> order(all.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return all.x[a].z() < all.x[b].z(); });
  State out;
  for (std::size_t k = 0; k < std::min(count, order.size()); ++k) {
    const std::size_t i = order[k];
    out.add(std::int64_t(k), all.x[i], all.R[i], rho);
  }
  return {out, Box{copies * box.lx, copies * box.ly, box.lz}};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_file = std::string(COHPACK_SOURCE_DIR) + "/bench/dense-R075.toml";
  int repeat = 5;
  std::vector<std::size_t> sizes;
  for (int a = 1; a < argc; ++a) {
    const auto arg = [&](const char* name) {
      return std::strcmp(argv[a], name) == 0 && a + 1 < argc;
    };
    if (arg("--scene"))
      scene_file = argv[++a];
    else if (arg("--repeat"))
      repeat = std::max(1, std::stoi(argv[++a]));
    else if (arg("--particles"))
      sizes.push_back(std::stoul(argv[++a]));
    else {
      std::fprintf(stderr, "usage: bench_analysis [--scene F] [--repeat N] [--particles N]...\n");
      return 2;
    }
  }
  if (sizes.empty()) sizes = {0, 100000};  // 0: the bed as it is
  try {
    const Scene scene = load_scene(scene_file);
    const InitialBed bed = make_initial_bed(scene);
    for (std::size_t n : sizes) {
      int copies = 1;
      while (n > 0 && bed.state.size() * std::size_t(copies * copies) < n) ++copies;
      const auto [s, box] = n == 0 ? std::pair<State, Box>{bed.state, bed.box}
                                   : tiled(bed.state, bed.box, scene.material.density, copies, n);
      // The contacts and net forces of the bed, as a recording step of a run has them.
      System sys(solver_params(scene, box), s);
      sys.set_record_contacts(true);
      sys.compute_forces();
      const analysis::AnalysisOptions options = analysis::run_analysis_options(sys.params());
      using clock = std::chrono::steady_clock;
      const auto secs = [](clock::time_point t0) {
        return std::chrono::duration<double>(clock::now() - t0).count();
      };
      std::vector<double> t_analysis, t_json, t_cells, cpu_cells, t_voronoi;
      voronoi::Voronoi v;
      analysis::Analysis an;
      for (int k = 0; k < repeat; ++k) {
        auto t0 = clock::now();
        an = analysis::analyze(sys.state(), &sys.contacts(), box, options);
        t_analysis.push_back(secs(t0));
        t0 = clock::now();
        const std::size_t json_size = analysis::to_json(an).dump().size();
        t_json.push_back(secs(t0));
        if (json_size == 0) return 1;
        t0 = clock::now();
        const std::clock_t c0 = std::clock();
        const voronoi::Cells cells = voronoi::tessellate(s, voronoi::packing_container(s, box));
        cpu_cells.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
        t_cells.push_back(secs(t0));
        t0 = clock::now();
        v = voronoi::analyze(s, box);
        t_voronoi.push_back(secs(t0));
      }
      const double total = median(t_analysis) + median(t_json) + median(t_voronoi);
      std::printf(
          "bench_analysis: particles=%zu copies=%dx%d contacts=%zu analyze_s=%.4g to_json_s=%.4g "
          "tessellate_s=%.4g tessellate_cpu_s=%.4g voronoi_analyze_s=%.4g total_s=%.4g "
          "porosity=%.4f coordination=%.3f voronoi_mean=%.4f voronoi_mean_core=%.4f\n",
          s.size(), copies, copies, sys.contacts().size(), median(t_analysis), median(t_json),
          median(t_cells), median(cpu_cells), median(t_voronoi), total,
          an.porosity_bulk.value_or(0), an.coordination_mean, v.mean.value_or(0),
          v.mean_core.value_or(0));
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_analysis: %s\n", e.what());
    return 2;
  }
  return 0;
}
