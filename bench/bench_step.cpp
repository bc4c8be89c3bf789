// Solver throughput on a realistic dense bed: the paper's 4500-particle R = 75 um case part-way
// through settling (bench/data/dense-R075.csv, made by cohpack itself: see bench/README.md).
// For each model family and thread count it prints particle-steps/s, neighbours and contacts per
// particle, where the time goes, and the solver's memory per particle.
//   bench_step [--scene bench/dense-R075.toml] [--steps N] [--threads T] [--model NAME]
//              [--hooke-state F.csv | --same-state]
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <optional>
#include <string>
#include <vector>

#include "sim/run.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace cohpack;

namespace {

struct Family {
  const char* name;
  std::vector<std::string> sets;
};

const std::vector<Family> kFamilies = {
    {"hertz+sjkr+vdw+cdt",
     {"contact.model=\"hertz\"", "contact.cohesion=\"sjkr\"", "contact.van_der_waals=true"}},
    {"hertz+sjkr+cdt",
     {"contact.model=\"hertz\"", "contact.cohesion=\"sjkr\"", "contact.van_der_waals=false"}},
    {"hooke+sjkr+cdt",
     {"contact.model=\"hooke\"", "contact.cohesion=\"sjkr\"", "contact.van_der_waals=false"}},
    {"hertz+cdt",
     {"contact.model=\"hertz\"", "contact.cohesion=\"none\"", "contact.van_der_waals=false"}},
    {"hooke+cdt",
     {"contact.model=\"hooke\"", "contact.cohesion=\"none\"", "contact.van_der_waals=false"}},
};

}  // namespace

int main(int argc, char** argv) {
  std::string scene_file = std::string(COHPACK_SOURCE_DIR) + "/bench/dense-R075.toml";
  long steps = 2000;
  std::vector<int> thread_counts;
  std::string only;
  std::optional<std::string> hooke_state =
      std::string(COHPACK_SOURCE_DIR) + "/bench/data/dense-R075-hooke.csv";
  for (int a = 1; a < argc; ++a) {
    const auto arg = [&](const char* name) {
      return std::strcmp(argv[a], name) == 0 && a + 1 < argc;
    };
    if (arg("--scene"))
      scene_file = argv[++a];
    else if (arg("--steps"))
      steps = std::stol(argv[++a]);
    else if (arg("--threads"))
      thread_counts.push_back(std::stoi(argv[++a]));
    else if (arg("--model"))
      only = argv[++a];
    else if (arg("--hooke-state"))
      hooke_state = argv[++a];
    else if (std::strcmp(argv[a], "--same-state") == 0)
      hooke_state.reset();
    else {
      std::fprintf(stderr,
                   "usage: bench_step [--scene F] [--steps N] [--threads T] [--model M] "
                   "[--hooke-state F.csv | --same-state]\n");
      return 2;
    }
  }
  if (thread_counts.empty()) {
    thread_counts.push_back(1);
#ifdef _OPENMP
    if (omp_get_num_procs() > 1) thread_counts.push_back(omp_get_num_procs());
#endif
  }
  for (const Family& fam : kFamilies) {
    if (!only.empty() && only != fam.name) continue;
    for (int threads : thread_counts) {
      try {
        // A bed settled under Hertz is far too deep in overlap for Hooke's stiffer spring, so the
        // Hooke families start from a bed settled under Hooke (bench/README.md).
        std::vector<std::string> sets = fam.sets;
        if (std::string(fam.name).rfind("hooke", 0) == 0 && hooke_state)
          sets.push_back("particles.initial_state=\"" + *hooke_state + "\"");
        Scene scene = load_scene(scene_file, sets);
        scene.run.threads = threads;
        const InitialBed bed = make_initial_bed(scene);
        System sys(solver_params(scene, bed.box), bed.state);
        const StepTimers before = sys.timers();
        const auto t0 = std::chrono::steady_clock::now();
        const std::clock_t c0 = std::clock();
        for (long k = 0; k < steps; ++k) sys.step();
        const double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        // CPU time of the whole process (all threads): on a loaded machine the 1-thread figure
        // per CPU second is steadier than the wall-clock one.
        const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
        const StepTimers& t = sys.timers();
        const double total = t.total() - before.total();
        const double N = double(sys.state().size());
        const auto share = [&](double now, double then) { return 100.0 * (now - then) / total; };
        std::printf(
            "bench: model=%s threads=%d steps=%ld particle_steps_per_s=%.4g "
            "particle_steps_per_cpu_s=%.4g "
            "neighbours_per_particle=%.2f contacts_per_particle=%.2f share_integrate=%.1f%% "
            "share_neighbours=%.1f%% share_pairs=%.1f%% share_reduce_walls=%.1f%% "
            "memory_per_particle=%.0fB near_pairs_per_particle=%.2f near_walls_per_particle=%.2f "
            "near_builds=%lld\n",
            fam.name, threads, steps, double(steps) * N / wall, double(steps) * N / cpu,
            2.0 * double(sys.neighbours().pair_count()) / N, 2.0 * double(sys.touching_count()) / N,
            share(t.integrate, before.integrate), share(t.neighbours, before.neighbours),
            share(t.pairs, before.pairs), share(t.reduce_walls, before.reduce_walls),
            double(sys.memory_bytes()) / N, double(sys.near_stats().pairs) / N,
            double(sys.near_stats().walls) / N, static_cast<long long>(sys.near_stats().builds));
        std::fflush(stdout);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_step: %s\n", e.what());
        return 2;
      }
    }
  }
  return 0;
}
