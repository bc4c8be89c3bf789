// The force network and cut-away views, judged on their pixels: tubes that widen and redden with
// the load, tension in blue, the interior shown by the cut; the views a run writes, and the
// options of `cohpack render` (--network, --cut) with their errors.
#include <catch2/catch.hpp>

#include <vtkCellData.h>
#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/fileio.hpp"
#include "tests/cli_helpers.hpp"
#include "viz/paraview_script.hpp"
#include "viz/render.hpp"
#include "viz/viz.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
using Catch::Matchers::Contains;
using vizt::TempDir;
namespace fs = std::filesystem;

namespace {

// A column of nx x ny x nz touching spheres on a simple cubic lattice, the box fitting it. Every
// vertical contact carries the weight of the spheres above it, so its net normal force grows
// linearly with depth, from 1 to nz - 1 weights; the horizontal ones carry a twentieth of a
// weight, except in the top layer, where cohesion pulls them into tension: half a weight along
// x, a tenth along y (so those along x are the strong tension).
struct DepthBed {
  static constexpr int nx = 6, ny = 6, nz = 12;
  static constexpr double R = 5e-5, weight = 1e-7;  // [m], [N]
  State state = vizt::lattice(nx, ny, nz, R);
  Box box{2 * nx * R, 2 * ny* R, 2 * nz* R};
  std::vector<ContactRecord> contacts;

  DepthBed() {
    const auto at = [](int x, int y, int z) { return std::uint32_t(x + nx * (y + ny * z)); };
    const auto touch = [&](std::uint32_t i, std::uint32_t j, double f) {
      ContactRecord c{};
      c.i = i;
      c.j = std::int32_t(j);
      c.point = 0.5 * (state.x[i] + state.x[j]);
      c.n = (state.x[i] - state.x[j]).normalized();
      c.F_coh = 0.3 * weight;  // net = F_n - F_coh
      c.F_n = f + c.F_coh;
      c.F_t = Vec3::Zero();
      c.d = 1e-9;
      contacts.push_back(c);
    };
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          const bool top = z == nz - 1;
          if (z + 1 < nz) touch(at(x, y, z + 1), at(x, y, z), weight * (nz - 1 - z));
          if (x + 1 < nx) touch(at(x + 1, y, z), at(x, y, z), (top ? -0.5 : 0.05) * weight);
          if (y + 1 < ny) touch(at(x, y + 1, z), at(x, y, z), (top ? -0.1 : 0.05) * weight);
        }
  }
  vtkSmartPointer<vtkPolyData> particles() const {
    return viz::particles_polydata(state, std::vector<int>(state.size(), 6), 0.01, box);
  }
  vtkSmartPointer<vtkPolyData> contact_frame() const {
    return viz::contacts_polydata(state, contacts, 0.01);
  }
};

// The pixels of a band of image rows [y0, y1) left of the colour-bar strip: how many show a
// tube's red (compression) or blue (tension), the summed redness (red minus blue) of the red
// ones, and the runs of red pixels along the rows (their mean length: a tube's width in a view
// across it).
struct Band {
  long red = 0, blue = 0, red_runs = 0;
  double redness = 0;
  double run_width() const { return red_runs > 0 ? double(red) / double(red_runs) : 0; }
  double mean_redness() const { return red > 0 ? redness / double(red) : 0; }
};
Band band(vtkImageData* img, int y0, int y1) {
  const auto [w, h] = vizt::size_of(img);
  Band b;
  for (int y = std::max(y0, 0); y < std::min(y1, h); ++y) {
    bool in_run = false;
    for (int x = 0; x < int(0.8 * w); ++x) {
      const auto c = vizt::pixel(img, x, y);
      const bool red = c[0] - c[2] > 0.2;
      if (red) {
        ++b.red;
        b.redness += c[0] - c[2];
        if (!in_run) ++b.red_runs;
      } else if (c[2] - c[0] > 0.2) {
        ++b.blue;
      }
      in_run = red;
    }
  }
  return b;
}

// The rows the picture's content spans (not white, left of the strip): [lo, hi].
std::pair<int, int> content_rows(vtkImageData* img) {
  const auto [w, h] = vizt::size_of(img);
  int lo = h, hi = -1;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < int(0.8 * w); ++x)
      if (!vizt::is_white(vizt::pixel(img, x, y))) {
        lo = std::min(lo, y);
        hi = std::max(hi, y);
      }
  return {lo, hi};
}

// A 9 x 9 x 5 lattice with one particle, at the centre, coloured apart from all the others: the
// only non-zero net force, so colouring by force_magnitude paints it the top of the map (yellow)
// and every other sphere its bottom (dark purple).
struct MarkedBed {
  static constexpr double R = 5e-5;
  State state = vizt::lattice(9, 9, 5, R);
  Box box{18 * R, 18 * R, 10 * R};
  std::size_t centre = 4 + 9 * (4 + 9 * 2);
  std::vector<ContactRecord> contacts;  // the particle above the centre pressing on it

  MarkedBed() {
    for (auto& f : state.f) f = Vec3::Zero();
    state.f[centre] = Vec3(0, 0, 1e-6);
    const std::size_t above = centre + 81;
    contacts.push_back({std::uint32_t(above), std::int32_t(centre),
                        0.5 * (state.x[above] + state.x[centre]), Vec3(0, 0, 1), 2e-7, Vec3::Zero(),
                        1e-8, 1e-9});
  }
  vtkSmartPointer<vtkPolyData> particles() const {
    return viz::particles_polydata(state, std::vector<int>(state.size(), 6), 0.01, box);
  }
};

// Pixels close to the top of the colour map (the marked particle), left of the strip.
long marked_pixels(vtkImageData* img) {
  const auto [w, h] = vizt::size_of(img);
  double yellow[3];
  viz::colormap_rgb(1.0, yellow);
  long n = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < int(0.8 * w); ++x)
      if (vizt::distance(vizt::pixel(img, x, y), yellow) < 0.25) ++n;
  return n;
}

}  // namespace

TEST_CASE("force network: tubes widen and redden with depth in a bed loaded by its weight",
          "[render][network]") {
  vizt::no_display();
  const DepthBed bed;
  viz::RenderOptions o;
  o.camera = "front";  // orthographic along y: image rows are heights
  o.width = 480;
  o.height = 640;
  o.caption = " ";  // no text over the bed
  const auto img =
      viz::render_force_network_image(bed.particles(), bed.contact_frame(), bed.box, o);
  REQUIRE(vizt::size_of(img) == std::array<int, 2>{480, 640});
  const auto [lo, hi] = content_rows(img);
  REQUIRE(hi - lo > 320);  // the bed fills the picture's height
  const int third = (hi - lo + 1) / 3;
  const Band lower = band(img, lo, lo + third);  // y = 0 is the bottom row
  const Band upper = band(img, hi + 1 - third, hi + 1);
  INFO("lower third: " << lower.red << " red pixels in runs " << lower.run_width()
                       << " px wide, redness " << lower.mean_redness() << " each, " << lower.blue
                       << " blue; upper third: " << upper.red << " red in runs "
                       << upper.run_width() << " px wide, redness " << upper.mean_redness()
                       << " each, " << upper.blue << " blue");
  CHECK(lower.red > 2000);
  CHECK(lower.red > 3 * upper.red);
  CHECK(lower.redness > 4 * upper.redness);
  CHECK(lower.run_width() > 1.8 * upper.run_width());        // wider tubes
  CHECK(lower.mean_redness() > 1.3 * upper.mean_redness());  // and a deeper red
  // The tensile contacts of the top layer in the other colour, and only there.
  CHECK(upper.blue > 200);
  CHECK(lower.blue == 0);

  // Without a load (every net force zero) nothing is red or blue: the colours come from f.
  DepthBed flat;
  for (ContactRecord& c : flat.contacts) c.F_n = c.F_coh;
  const auto none =
      viz::render_force_network_image(flat.particles(), flat.contact_frame(), flat.box, o);
  const Band all = band(none, 0, 640);
  CHECK(all.red == 0);
  CHECK(all.blue == 0);
}

TEST_CASE("force network: the contacts need their net_normal_force array", "[render][network]") {
  vizt::no_display();
  const DepthBed bed;
  vtkNew<vtkPolyData> bare;
  bare->DeepCopy(bed.contact_frame());
  bare->GetCellData()->RemoveArray("net_normal_force");
  viz::RenderOptions o;
  o.width = 200;
  o.height = 150;
  CHECK_THROWS_WITH(viz::render_force_network_image(bed.particles(), bare, bed.box, o),
                    Contains("'net_normal_force'"));
  o.camera = "side";
  CHECK_THROWS_WITH(
      viz::render_force_network_image(bed.particles(), bed.contact_frame(), bed.box, o),
      Contains("'side'"));
}

TEST_CASE("cut-away: the particle at the bed's centre shows in the cut, not in the iso view",
          "[render][cut]") {
  vizt::no_display();
  const MarkedBed bed;
  viz::RenderOptions o;
  o.color_by = "force_magnitude";
  o.width = 480;
  o.height = 360;
  const auto iso = viz::render_particles_image(bed.particles(), bed.box, o);
  CHECK(marked_pixels(iso) == 0);
  o.cut = viz::CutPlane{viz::CutAxis::X, 0.5};
  const auto cut = viz::render_particles_image(bed.particles(), bed.box, o);
  CHECK(marked_pixels(cut) > 150);
  o.cut = viz::CutPlane{viz::CutAxis::Y, 0.5};
  CHECK(marked_pixels(viz::render_particles_image(bed.particles(), bed.box, o)) > 150);
  // A cut short of the centre leaves it inside (x) or removes it (y: the front half goes).
  o.cut = viz::CutPlane{viz::CutAxis::X, 0.3};
  CHECK(marked_pixels(viz::render_particles_image(bed.particles(), bed.box, o)) == 0);
  o.cut = viz::CutPlane{viz::CutAxis::Y, 0.7};
  CHECK(marked_pixels(viz::render_particles_image(bed.particles(), bed.box, o)) == 0);
}

TEST_CASE("cut-away: AXIS=FRACTION, bad values named", "[render][cut]") {
  const viz::CutPlane c = viz::parse_cut("x=0.5");
  CHECK(c.axis == viz::CutAxis::X);
  CHECK(c.fraction == 0.5);
  CHECK(viz::parse_cut("y=1").axis == viz::CutAxis::Y);
  CHECK(viz::parse_cut("Y=0").fraction == 0);
  CHECK_THROWS_WITH(viz::parse_cut("z=0.5"), Contains("--cut 'z=0.5'") && Contains("'z'"));
  CHECK_THROWS_WITH(viz::parse_cut("x=1.5"), Contains("--cut 'x=1.5'") && Contains("[0, 1]"));
  CHECK_THROWS_WITH(viz::parse_cut("x=-0.1"), Contains("outside [0, 1]"));
  CHECK_THROWS_WITH(viz::parse_cut("x=half"), Contains("'half' is not a number"));
  CHECK_THROWS_WITH(viz::parse_cut("x=0.5mm"), Contains("'0.5mm' is not a number"));
  CHECK_THROWS_WITH(viz::parse_cut("x=nan"), Contains("not a number"));
  CHECK_THROWS_WITH(viz::parse_cut("x="), Contains("not a number"));
  CHECK_THROWS_WITH(viz::parse_cut("x0.5"), Contains("no '='"));
  CHECK_THROWS_WITH(viz::parse_cut("x0.5", "output.cut"), Contains("output.cut 'x0.5'"));
}

TEST_CASE("a run's views: force_network.png always, cut.png with \"cut\" in views",
          "[render][observer]") {
  vizt::no_display();
  TempDir tmp;
  const MarkedBed bed;
  SolverParams params;
  params.box = bed.box;
  Scene scene;
  scene.run.name = "views";
  scene.file = "views.toml";
  scene.output.color_by = "force_magnitude";
  scene.output.image_width = 480;
  scene.output.image_height = 360;
  scene.output.frames = scene.output.contacts = scene.output.plots = false;  // renders only
  const auto run = [&](const std::vector<View>& views, const fs::path& out) {
    scene.output.views = views;
    auto obs = viz::make_output_observer(scene, out);
    for (int f = 0; f < 2; ++f) {
      ObservedFrame s;
      s.frame = f;
      s.time = 0.01 * f;
      s.step = f;
      s.final = f == 1;
      s.state = &bed.state;
      s.contacts = &bed.contacts;
      s.box = bed.box;
      s.params = &params;
      obs->on_frame(s);
    }
  };
  run({View::Iso, View::Cut}, tmp / "a");
  for (const char* f : {"renders/initial.png", "renders/final.png", "renders/force_network.png",
                        "renders/cut.png"}) {
    INFO(f);
    CHECK(fs::exists(tmp / "a" / f));
  }
  CHECK_FALSE(fs::exists(tmp / "a/renders/final_cut.png"));
  CHECK_FALSE(fs::exists(tmp / "a/renders/initial_cut.png"));
  CHECK(marked_pixels(vizt::read_png(tmp / "a/renders/final.png")) == 0);
  CHECK(marked_pixels(vizt::read_png(tmp / "a/renders/cut.png")) > 150);
  // The one compressive contact is drawn.
  CHECK(band(vizt::read_png(tmp / "a/renders/force_network.png"), 0, 360).red > 20);

  // "cut" alone: the snapshots keep the iso camera; without "cut", no cut.png.
  run({View::Cut}, tmp / "b");
  CHECK(fs::exists(tmp / "b/renders/final.png"));
  CHECK(fs::exists(tmp / "b/renders/cut.png"));
  run({View::Top}, tmp / "c");
  CHECK(fs::exists(tmp / "c/renders/force_network.png"));
  CHECK_FALSE(fs::exists(tmp / "c/renders/cut.png"));

  // Snapshots off: none of them.
  scene.output.snapshots = false;
  run({View::Iso, View::Cut}, tmp / "d");
  CHECK_FALSE(fs::exists(tmp / "d/renders"));
}

TEST_CASE("render command: --network and --cut, bad values exit 2 naming the flag",
          "[render][cli]") {
  vizt::no_display();
  const fs::path dir = test::temp_dir("render_views");
  const DepthBed bed;
  fs::create_directories(dir / "frames");
  viz::write_vtp(bed.particles(), dir / "frames/particles_000003.vtp");
  viz::write_vtp(bed.contact_frame(), dir / "frames/contacts_000003.vtp");
  const std::string frame = test::shell_quote((dir / "frames/particles_000003.vtp").string());
  const auto out = dir / "out.png";
  const std::string o = " --size 320x240 -o " + test::shell_quote(out.string());

  test::Result r = test::run_cohpack("render " + frame + " --network" + o);
  INFO(r.output);
  CHECK(r.code == 0);
  CHECK(band(vizt::read_png(out), 0, 240).red > 100);
  fs::remove(out);
  r = test::run_cohpack("render " + frame + " --cut y=0.5" + o);
  CHECK(r.code == 0);
  CHECK(vizt::size_of(vizt::read_png(out)) == std::array<int, 2>{320, 240});
  fs::remove(out);
  r = test::run_cohpack("render " + frame + " --network --cut x=0.25" + o);
  CHECK(r.code == 0);
  CHECK(fs::exists(out));

  for (const std::string bad : {"z=0.5", "x=2", "x=abc", "x", "=0.5"}) {
    INFO(bad);
    r = test::run_cohpack("render " + frame + " --cut " + test::shell_quote(bad) + o);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Contains("--cut '" + bad + "'"));
  }
  // Options that do not go together, and a frame without its contacts.
  CHECK(test::run_cohpack("render " + frame + " --network --color-by speed" + o).code == 2);
  CHECK(test::run_cohpack("render " + frame + " --cut x=0.5 --camera top" + o).code == 2);
  fs::remove(dir / "frames/contacts_000003.vtp");
  r = test::run_cohpack("render " + frame + " --network" + o);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("contacts_000003.vtp"));
  fs::remove_all(dir);
}

TEST_CASE("open_in_paraview.py: the network as tubes scaled by net_normal_force, valid Python",
          "[render][paraview]") {
  const fs::path dir = test::temp_dir("paraview_script");
  const std::string py = viz::paraview_script("run \"x\"", "pressure", 3e-5, true);
  CHECK_THAT(py, Contains("'net_normal_force'") && Contains("VaryRadius = 'By Scalar'") &&
                     Contains("abs(net_normal_force)") && Contains("TUBE_RADIUS_MIN = 3e-06") &&
                     Contains("TUBE_RADIUS_MAX = 3e-05") && Contains("UseLogScale"));
  write_file_atomic(dir / "open_in_paraview.py", py);
  const std::string cmd = "python3 -m py_compile " +
                          test::shell_quote((dir / "open_in_paraview.py").string()) + " 2>&1";
  CHECK(std::system(cmd.c_str()) == 0);
  fs::remove_all(dir);
}
