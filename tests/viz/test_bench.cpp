// Benchmark (hidden: run with `cohpack_viz_tests [bench]`): writing one frame of a 4500-particle
// bed (the paper's size), particles + contacts, must take far less than the 1e5 steps between
// frames at one frame per 1e-3 s.
#include <catch2/catch.hpp>
#include <chrono>
#include <iostream>

#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/analysis.hpp"
#include "viz/plots.hpp"
#include "viz/render.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;

TEST_CASE("benchmark: one 4500-particle frame", "[.][bench]") {
  vizt::no_display();
  vizt::TempDir tmp;
  // 30 x 30 x 5 touching spheres of radius 100 um in a 6 mm x 6 mm box, random velocities and
  // forces; ~6 contacts per particle.
  State s = vizt::lattice(30, 30, 5, 1e-4);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::vector<ContactRecord> contacts;
  for (std::size_t i = 0; i < s.size(); ++i) {
    s.v[i] = Vec3(g(rng), g(rng), g(rng)) * 1e-3;
    s.w[i] = Vec3(g(rng), g(rng), g(rng));
    s.f[i] = Vec3(g(rng), g(rng), g(rng)) * 1e-6;
  }
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j : {i + 1, i + 30, i + 900})
      if (j < s.size() && (s.x[i] - s.x[j]).norm() < 2.0001e-4) {
        contacts.push_back({std::uint32_t(i), std::int32_t(j), 0.5 * (s.x[i] + s.x[j]),
                            (s.x[i] - s.x[j]).normalized(), 1e-6 * std::abs(g(rng)),
                            Vec3(g(rng), g(rng), 0) * 1e-8, 1e-7, 1e-8});
        contacts.push_back(contacts.back());  // about 6 per particle, as in a packed bed
      }
  const Box box{6e-3, 6e-3, 1.2e-3};
  using clock = std::chrono::steady_clock;
  const auto secs = [](clock::time_point a) {
    return std::chrono::duration<double>(clock::now() - a).count();
  };
  const int reps = 5;
  auto t0 = clock::now();
  std::vector<int> coord;
  for (int k = 0; k < reps; ++k) coord = analysis::coordination_numbers(s, 1.01);
  const double t_coord = secs(t0) / reps;
  t0 = clock::now();
  for (int k = 0; k < reps; ++k)
    viz::write_vtp(viz::particles_polydata(s, coord, 1e-3, box), tmp / "particles.vtp");
  const double t_particles = secs(t0) / reps;
  t0 = clock::now();
  for (int k = 0; k < reps; ++k)
    viz::write_vtp(viz::contacts_polydata(s, contacts, 1e-3), tmp / "contacts.vtp");
  const double t_contacts = secs(t0) / reps;
  t0 = clock::now();
  viz::RenderOptions o;
  viz::render_particles(viz::particles_polydata(s, coord, 1e-3, box), box, o, tmp / "r.png");
  const double t_render = secs(t0);
  t0 = clock::now();
  const analysis::Analysis a = analysis::analyze(s, &contacts, box);
  const double t_analysis = secs(t0);
  t0 = clock::now();
  viz::write_analysis_plots(a, tmp / "plots");
  const double t_plots = secs(t0);
  std::cout << s.size() << " particles, " << contacts.size() << " contacts\n"
            << "  coordination numbers (sim/analysis): " << t_coord * 1e3 << " ms\n"
            << "  particles frame .vtp: " << t_particles * 1e3 << " ms ("
            << std::filesystem::file_size(tmp / "particles.vtp") / 1024 << " KiB)\n"
            << "  contacts frame .vtp:  " << t_contacts * 1e3 << " ms ("
            << std::filesystem::file_size(tmp / "contacts.vtp") / 1024 << " KiB)\n"
            << "  render 1200x900 PNG:  " << t_render * 1e3 << " ms\n"
            << "  analysis (final frame, sim/analysis): " << t_analysis * 1e3 << " ms\n"
            << "  three plots + CSVs:   " << t_plots * 1e3 << " ms\n";
  CHECK(t_coord + t_particles + t_contacts < 2.0);
}
