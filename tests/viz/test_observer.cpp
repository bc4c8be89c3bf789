// The run observer: the files of a run, the output keys, a killed run's valid series, the
// coordination and local solid fraction arrays and the plots' CSVs against sim/analysis and
// voronoi/.
#include <catch2/catch.hpp>
#include <fstream>
#include <numbers>
#include <sstream>

#include <vtkDataArray.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkXMLDataElement.h>
#include <vtkXMLDataParser.h>
#include <vtkXMLPolyDataReader.h>

#include "helpers.hpp"
#include "sim/analysis.hpp"
#include "sim/fileio.hpp"
#include "viz/viz.hpp"

using namespace cohpack;
namespace fs = std::filesystem;
using vizt::TempDir;

namespace {

// A 6 x 6 x 3 lattice of touching spheres (spacing 2R: coordination by the 1.01 criterion)
// with one particle moved away; contact records for the nearest pairs and the floor.
struct Run {
  State state;
  Box box{6e-4, 6e-4, 9e-4};
  SolverParams params;
  std::vector<ContactRecord> contacts;
  Scene scene;

  Run() {
    state = vizt::lattice(6, 6, 3, 5e-5);
    state.x[5] += Vec3(0, 0, 4e-4);  // lifted: no neighbours
    for (std::size_t i = 0; i < state.size(); ++i) {
      state.f[i] = Vec3(0, 0, 1e-7 * double(i % 7));
      for (std::size_t j = i + 1; j < state.size(); ++j)
        if ((state.x[i] - state.x[j]).norm() < 2.0001 * 5e-5) {
          const Vec3 n = (state.x[i] - state.x[j]).normalized();
          contacts.push_back({std::uint32_t(i), std::int32_t(j), 0.5 * (state.x[i] + state.x[j]), n,
                              1e-6 * double(i % 3 + 1), Vec3(1e-8, 0, 0), 1e-7, 1e-9});
        }
      if (state.x[i].z() < 1.0001 * 5e-5)
        contacts.push_back({std::uint32_t(i), -5, Vec3(state.x[i].x(), state.x[i].y(), 0),
                            Vec3(0, 0, 1), 2e-6, Vec3::Zero(), 0.0, 1e-9});
    }
    params.box = box;
    scene.run.name = "viztest";
    scene.file = "viztest.toml";
    scene.output.image_width = 320;
    scene.output.image_height = 240;
  }

  ObservedFrame snap(int frame, double time, bool final) const {
    ObservedFrame s;
    s.frame = frame;
    s.time = time;
    s.step = frame * 100;
    s.final = final;
    s.state = &state;
    s.contacts = &contacts;
    s.box = box;
    s.params = &params;
    return s;
  }
};

// (time, file) of each DataSet of a .pvd, which must parse.
std::vector<std::pair<double, std::string>> read_pvd(const fs::path& file) {
  vtkNew<vtkXMLDataParser> parser;
  const std::string path = file.string();
  parser->SetFileName(path.c_str());
  REQUIRE(parser->Parse() == 1);
  vtkXMLDataElement* coll = parser->GetRootElement()->FindNestedElementWithName("Collection");
  REQUIRE(coll);
  std::vector<std::pair<double, std::string>> out;
  for (int k = 0; k < coll->GetNumberOfNestedElements(); ++k)
    out.emplace_back(std::stod(coll->GetNestedElement(k)->GetAttribute("timestep")),
                     coll->GetNestedElement(k)->GetAttribute("file"));
  return out;
}

// The rows of a CSV (header dropped), as numbers.
std::vector<std::vector<double>> read_csv(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

bool not_blank(const fs::path& png, int w, int h) {
  const auto img = vizt::read_png(png);
  if (vizt::size_of(img) != std::array<int, 2>{w, h}) return false;
  long dark = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (!vizt::is_white(vizt::pixel(img, x, y), 0.1)) ++dark;
  return dark > 0.03 * w * h;
}

}  // namespace

TEST_CASE("observer: a whole run's files, series and plots", "[observer]") {
  vizt::no_display();
  TempDir tmp;
  Run run;
  run.scene.output.views = {View::Iso, View::Top};
  run.scene.output.render_every = 2;
  const fs::path out = tmp / "out";
  {
    auto obs = viz::make_output_observer(run.scene, out);
    for (int f = 0; f < 4; ++f) {
      CHECK(viz::final_analysis(*obs) == nullptr);
      obs->on_frame(run.snap(f, 1e-3 * f, f == 3));
    }
    const analysis::Analysis* a = viz::final_analysis(*obs);
    REQUIRE(a);
    CHECK(a->particles == run.state.size());
    const voronoi::Voronoi* v = viz::final_voronoi(*obs);
    REQUIRE(v);
    CHECK(v->cells.with_cell == run.state.size());
  }
  for (const char* f : {"particles.pvd",
                        "contacts.pvd",
                        "box.vtp",
                        "open_in_paraview.py",
                        "frames/particles_000000.vtp",
                        "frames/particles_000003.vtp",
                        "frames/contacts_000003.vtp",
                        "renders/initial.png",
                        "renders/initial_top.png",
                        "renders/final.png",
                        "renders/final_top.png",
                        "renders/frame_000002.png",
                        "renders/frame_000002_top.png",
                        "renders/force_network.png",
                        "plots/rdf.png",
                        "plots/rdf.csv",
                        "plots/force_distribution.png",
                        "plots/force_distribution.csv",
                        "plots/coordination.png",
                        "plots/coordination.csv",
                        "plots/porosity_profile.png",
                        "plots/porosity_profile.csv",
                        "plots/contact_force_pdf.png",
                        "plots/contact_force_pdf.csv",
                        "plots/local_solid_fraction.png",
                        "plots/local_solid_fraction.csv"}) {
    INFO(f);
    CHECK(fs::exists(out / f));
  }
  CHECK_FALSE(fs::exists(out / "renders/frame_000001.png"));
  CHECK_FALSE(fs::exists(out / "renders/cut.png"));  // not in views
  CHECK(not_blank(out / "renders/final.png", 320, 240));
  for (const char* p : {"rdf", "force_distribution", "coordination", "porosity_profile",
                        "contact_force_pdf", "local_solid_fraction"}) {
    INFO(p);
    CHECK(not_blank(out / "plots" / (std::string(p) + ".png"), 1000, 700));
  }

  const auto series = read_pvd(out / "particles.pvd");
  REQUIRE(series.size() == 4);
  for (int f = 0; f < 4; ++f) {
    CHECK(series[std::size_t(f)].first == Approx(1e-3 * f).margin(1e-15));
    CHECK(fs::exists(out / series[std::size_t(f)].second));
  }
  CHECK(read_pvd(out / "contacts.pvd").size() == 4);

  // The script loads the series with spheres at true radius.
  std::ifstream py(out / "open_in_paraview.py");
  std::stringstream script;
  script << py.rdbuf();
  CHECK_THAT(script.str(), Catch::Matchers::Contains("'Point Gaussian'") &&
                               Catch::Matchers::Contains("particles.pvd") &&
                               Catch::Matchers::Contains("'radius'") &&
                               Catch::Matchers::Contains("pressure") &&
                               Catch::Matchers::Contains("Tube("));

  // The frame's coordination array is sim/analysis's (critical distance 1.01 (R_i + R_j)).
  vtkNew<vtkXMLPolyDataReader> r;
  const std::string f3 = (out / "frames/particles_000003.vtp").string();
  r->SetFileName(f3.c_str());
  r->Update();
  vtkDataArray* coord = r->GetOutput()->GetPointData()->GetArray("coordination");
  REQUIRE(coord);
  const std::vector<int> expected = analysis::coordination_numbers(run.state, 1.01);
  REQUIRE(coord->GetNumberOfTuples() == vtkIdType(expected.size()));
  for (std::size_t i = 0; i < expected.size(); ++i)
    CHECK(coord->GetTuple1(vtkIdType(i)) == expected[i]);
  CHECK(expected[5] == 0);
  CHECK(expected[0] == 3);  // a corner on the floor: 3 neighbours (walls not counted)

  // The frame's local solid fraction is voronoi/'s. The container reaches up to the lifted
  // particle's top; a floor particle of the lattice away from the gap it left keeps the cube
  // 2R x 2R x 2R between the floor and the layer above: pi/6.
  vtkDataArray* phi = r->GetOutput()->GetPointData()->GetArray("local_solid_fraction");
  REQUIRE(phi);
  const voronoi::Voronoi cells = voronoi::analyze(run.state, run.box);
  REQUIRE(phi->GetNumberOfTuples() == vtkIdType(run.state.size()));
  for (std::size_t i = 0; i < run.state.size(); ++i)
    CHECK(phi->GetTuple1(vtkIdType(i)) == cells.local_solid_fraction[i]);
  const std::size_t floor_particle = 3 + 6 * 3;  // (3, 3, 0)
  REQUIRE(run.state.x[floor_particle].z() == Approx(5e-5));
  CHECK(phi->GetTuple1(vtkIdType(floor_particle)) == Approx(std::numbers::pi / 6).epsilon(1e-12));
  const auto phi_rows = read_csv(out / "plots/local_solid_fraction.csv");
  REQUIRE(phi_rows.size() == cells.histogram.bins());
  for (std::size_t k = 0; k < phi_rows.size(); ++k)
    CHECK(phi_rows[k][3] == double(cells.histogram.counts[k]));

  // The CSVs beside the plots hold the analysis numbers.
  const analysis::Analysis a = analysis::analyze(run.state, &run.contacts, run.box);
  const auto coord_rows = read_csv(out / "plots/coordination.csv");
  REQUIRE(coord_rows.size() == a.coordination_histogram.bins());
  for (std::size_t k = 0; k < coord_rows.size(); ++k) {
    CHECK(coord_rows[k][2] == Approx(a.coordination_histogram.centres()[k]));
    CHECK(coord_rows[k][3] == double(a.coordination_histogram.counts[k]));
  }
  const auto force_rows = read_csv(out / "plots/force_distribution.csv");
  REQUIRE(force_rows.size() == a.net_force_histogram.bins());
  for (std::size_t k = 0; k < force_rows.size(); ++k) {
    CHECK(force_rows[k][0] == Approx(a.net_force_histogram.edges[k]));
    CHECK(force_rows[k][3] == double(a.net_force_histogram.counts[k]));
  }
  const auto rdf_rows = read_csv(out / "plots/rdf.csv");
  REQUIRE(rdf_rows.size() == a.rdf.g.size());
  for (std::size_t k = 0; k < rdf_rows.size(); ++k) CHECK(rdf_rows[k][4] == Approx(a.rdf.g[k]));
}

TEST_CASE("observer: a killed run leaves valid series", "[observer]") {
  vizt::no_display();
  TempDir tmp;
  Run run;
  run.scene.output.snapshots = false;
  const fs::path out = tmp / "out";
  {
    auto obs = viz::make_output_observer(run.scene, out);
    obs->on_frame(run.snap(0, 0.0, false));
    obs->on_frame(run.snap(1, 2e-3, false));
  }  // destroyed without a final frame
  for (const char* pvd : {"particles.pvd", "contacts.pvd"}) {
    INFO(pvd);
    const auto series = read_pvd(out / pvd);
    REQUIRE(series.size() == 2);
    CHECK(series[1].first == 2e-3);
    for (const auto& [t, f] : series) CHECK(fs::exists(out / f));
  }
  // No temporary files left behind, no plots (no final frame).
  for (const auto& e : fs::recursive_directory_iterator(out))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  CHECK_FALSE(fs::exists(out / "plots/rdf.png"));
}

TEST_CASE("observer: output keys turn the outputs off", "[observer]") {
  vizt::no_display();
  TempDir tmp;
  Run run;
  run.scene.output.frames = false;
  run.scene.output.contacts = false;
  run.scene.output.snapshots = false;
  run.scene.output.plots = false;
  const fs::path out = tmp / "out";
  {
    auto obs = viz::make_output_observer(run.scene, out);
    obs->on_frame(run.snap(0, 0.0, false));
    obs->on_frame(run.snap(1, 1e-3, true));
  }
  CHECK_FALSE(fs::exists(out / "particles.pvd"));
  CHECK_FALSE(fs::exists(out / "contacts.pvd"));
  CHECK_FALSE(fs::exists(out / "frames"));
  CHECK_FALSE(fs::exists(out / "renders"));
  CHECK_FALSE(fs::exists(out / "plots"));

  // Only the contacts; renders coloured by another array.
  run.scene.output.contacts = true;
  run.scene.output.snapshots = true;
  run.scene.output.color_by = "coordination";
  const fs::path out2 = tmp / "out2";
  {
    auto obs = viz::make_output_observer(run.scene, out2);
    obs->on_frame(run.snap(0, 0.0, false));
    obs->on_frame(run.snap(1, 1e-3, true));
  }
  CHECK(fs::exists(out2 / "contacts.pvd"));
  CHECK_FALSE(fs::exists(out2 / "particles.pvd"));
  CHECK(fs::exists(out2 / "renders/final.png"));
}
