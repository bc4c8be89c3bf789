// The figures of `cohpack report` from two tiny finished runs made with the library: every
// figure REPORT.md shows is a PNG of the requested size, not blank, in the series' colours.
#include <catch2/catch.hpp>
#include <fstream>

#include "helpers.hpp"
#include "sim/analysis.hpp"
#include "sim/fileio.hpp"
#include "campaign/report.hpp"
#include "sim/run.hpp"
#include "viz/plots.hpp"
#include "viz/report_figures.hpp"

using namespace cohpack;
namespace fs = std::filesystem;
using vizt::TempDir;

namespace {

// 30 soft spheres settling in a 1 mm x 1 mm box (about half a second of solver time).
std::string tiny_scene(const std::string& name, const std::string& model, bool cohesion) {
  std::string s = "[run]\nname = \"" + name + "\"\n" + R"(dt = 2e-6
t_end = 0.03
settle_speed = 2e-3
seed = 5

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 30
distribution = "gaussian"
radius = 85e-6
sigma = 5e-6

[material]
density = 7870
youngs_modulus = 2e7
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42
rolling_friction = 2e-4

[contact]
)";
  s += "model = \"" + model + "\"\n";
  s += cohesion ? "cohesion = \"sjkr\"\ncohesion_energy_density = 0.28\n" : "cohesion = \"none\"\n";
  return s;
}

// What `cohpack run` leaves for the report: summary.json and analysis/*.csv.
void finished_run(const fs::path& scene_file, const fs::path& out) {
  const Scene scene = load_scene(scene_file);
  const InitialBed bed = make_initial_bed(scene);
  System sys(solver_params(scene, bed.box), bed.state);
  ObserverList none;
  const RunResult res = run_simulation(scene, sys, none);
  const analysis::Analysis an = analysis::analyze(sys.state(), &res.final_contacts, bed.box);
  analysis::write_analysis_csvs(an, out / "analysis");
  nlohmann::json summary = run_summary(scene, bed, sys, res);
  summary["analysis"] = analysis::to_json(an);
  write_file_atomic(out / "summary.json", summary.dump(2));
}

// Share of the pixels that are not white, and whether some pixel has (about) this colour.
double ink(vtkImageData* img) {
  const auto [w, h] = vizt::size_of(img);
  long n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) n += !vizt::is_white(vizt::pixel(img, x, y));
  return double(n) / double(w * h);
}
bool has_color(vtkImageData* img, const std::array<double, 3>& c, double tol = 0.08) {
  const auto [w, h] = vizt::size_of(img);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (vizt::distance(vizt::pixel(img, x, y), c.data()) < tol) return true;
  return false;
}

}  // namespace

TEST_CASE("report figures: two tiny finished runs give the paper's figures", "[report]") {
  vizt::no_display();
  TempDir tmp;
  const fs::path scenes = tmp / "scenes", runs = tmp / "runs";
  fs::create_directories(scenes);
  const std::pair<const char*, std::string> cases[] = {
      {"hertz-coh-gaussian-R085-small", tiny_scene("hertz-coh-gaussian-R085-small", "hertz", true)},
      {"hertz-nocoh-gaussian-R085-small",
       tiny_scene("hertz-nocoh-gaussian-R085-small", "hertz", false)}};
  for (const auto& [name, text] : cases) {
    std::ofstream(scenes / (std::string(name) + ".toml")) << text;
    finished_run(scenes / (std::string(name) + ".toml"), runs / name);
  }

  const report::Campaign camp = report::collect({scenes}, runs, report::builtin_paper_tables());
  REQUIRE(camp.finished_count() == 2);
  const std::vector<report::FigurePlan> plans = report::figure_plans(camp);
  // 8 against radius (paper values for all), 2 RDF (one per finished case), 1 force figure.
  REQUIRE(plans.size() == 11);
  viz::write_report_figures(plans, tmp.path(), 600, 420);

  int rdf = 0, force = 0;
  for (const report::FigurePlan& p : plans) {
    INFO(p.file);
    auto img = vizt::read_png(tmp.path() / p.file);
    CHECK(vizt::size_of(img) == std::array<int, 2>{600, 420});
    CHECK(ink(img) > 0.02);  // axes, grid, text and curves: not blank
    for (const report::FigureSeries& s : p.series)
      CHECK(has_color(img, viz::palette_color(std::size_t(s.color))));
    rdf += p.kind == report::FigureKind::Rdf;
    if (p.kind == report::FigureKind::ForceDistribution) {
      ++force;
      CHECK(p.series.size() == 2);  // Hertz with and without cohesion
      CHECK(p.file == "figures/force-R085-gaussian.png");
    }
  }
  CHECK(rdf == 2);
  CHECK(force == 1);
  // Our porosity is a point of the Hertz-with-cohesion figure, beside the paper's Gaussian column.
  const auto& por = plans.front();
  REQUIRE(por.kind == report::FigureKind::Porosity);
  CHECK(por.file == "figures/porosity-hertz-coh.png");
  const auto ours = std::find_if(por.series.begin(), por.series.end(),
                                 [](const report::FigureSeries& s) { return !s.dashed; });
  REQUIRE(ours != por.series.end());
  CHECK(ours->label == "Gaussian (cohpack)");
  CHECK(ours->x == std::vector<double>{85});

  const std::string md = report::markdown(camp, plans);
  for (const report::FigurePlan& p : plans)
    CHECK(md.find("](" + p.file + ")") != std::string::npos);
}
