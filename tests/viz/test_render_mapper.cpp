// The two sphere mappers (ray-cast imposters, the default, and polygon glyphs) draw the same
// picture; the render agreement measure; the camera zoom; `cohpack render --mapper/--zoom`.
// (Render times are in bench/bench_render, not here.)
#include <catch2/catch.hpp>

#include <vtkImageData.h>
#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/fileio.hpp"
#include "tests/cli_helpers.hpp"
#include "viz/render.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
using Catch::Matchers::Contains;
using vizt::TempDir;

namespace {

// A 12 x 10 x 4 lattice of spacing 2R with the radii alternating R and 0.7 R, so that a mapper
// reading the radii wrongly (VTK 9.1's sphere mapper given doubles) draws other sizes; |F|
// rising with the index, so the colours span the map.
struct MixedBed {
  static constexpr double R = 5e-5;
  State state;
  Box box{12 * 2 * R, 10 * 2 * R, 4 * 2 * R * 1.5};
  MixedBed() {
    int k = 0;
    for (int z = 0; z < 4; ++z)
      for (int y = 0; y < 10; ++y)
        for (int x = 0; x < 12; ++x, ++k) {
          const double r = (x + y + z) % 2 == 0 ? R : 0.7 * R;
          state.add(k, Vec3((2 * x + 1) * R, (2 * y + 1) * R, z * 2 * R + r), r, 2500.0);
          state.f.back() = Vec3(0, 0, 1e-9 * k);
        }
  }
  vtkSmartPointer<vtkPolyData> frame() const {
    return viz::particles_polydata(state, std::vector<int>(state.size(), 4), 0.01, box);
  }
};

vtkSmartPointer<vtkImageData> render(vtkPolyData* frame, const Box& box, viz::RenderOptions o,
                                     viz::SphereMapper mapper) {
  o.mapper = mapper;
  return viz::render_particles_image(frame, box, o);
}

// An RGB image w x h, white, with the rectangle [x0, x1) x [y0, y1) in `rgb`.
vtkSmartPointer<vtkImageData> rect_image(int w, int h, int x0, int x1, int y0, int y1,
                                         std::array<unsigned char, 3> rgb) {
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->SetDimensions(w, h, 1);
  img->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      auto* p = static_cast<unsigned char*>(img->GetScalarPointer(x, y, 0));
      const bool in = x >= x0 && x < x1 && y >= y0 && y < y1;
      for (int c = 0; c < 3; ++c) p[c] = in ? rgb[c] : 255;
    }
  return img;
}

}  // namespace

TEST_CASE("render agreement: silhouette IoU and mean channel difference over the scene",
          "[render][mapper]") {
  // 100 x 100: the scene is x < 82, y < 88. Two 40 x 40 squares overlapping in 30 x 40.
  const auto a = rect_image(100, 100, 10, 50, 10, 50, {0, 0, 0});
  const auto b = rect_image(100, 100, 20, 60, 10, 50, {0, 0, 0});
  const viz::RenderAgreement ab = viz::compare_renders(a, b);
  CHECK(ab.silhouette_iou == Approx(1200.0 / 2000.0));
  // 2 x 10 x 40 pixels differ by 255 in 3 channels, over the 82 x 88 pixels of the scene.
  CHECK(ab.mean_difference == Approx(800.0 / (82.0 * 88.0)));
  const viz::RenderAgreement aa = viz::compare_renders(a, a);
  CHECK(aa.silhouette_iou == 1.0);
  CHECK(aa.mean_difference == 0.0);
  // Outside the scene (the colour-bar strip, the caption band) does not count.
  const viz::RenderAgreement strip = viz::compare_renders(
      rect_image(100, 100, 85, 95, 10, 20, {0, 0, 0}), rect_image(100, 100, 0, 0, 0, 0, {0, 0, 0}));
  CHECK(strip.silhouette_iou == 1.0);
  CHECK(strip.mean_difference == 0.0);
  CHECK_THROWS_AS(viz::compare_renders(a, rect_image(90, 100, 0, 0, 0, 0, {0, 0, 0})),
                  std::invalid_argument);
}

TEST_CASE("render: imposter and glyph spheres give the same picture", "[render][mapper]") {
  vizt::no_display();
  const MixedBed bed;
  const auto frame = bed.frame();
  viz::RenderOptions o;
  o.color_by = "force_magnitude";
  o.width = 600;
  o.height = 450;
  struct View {
    const char* what;
    std::string camera;
    std::optional<viz::CutPlane> cut;
    bool ssao;
  };
  for (const View& v :
       {View{"iso", "iso", {}, true}, View{"iso, no SSAO", "iso", {}, false},
        View{"top", "top", {}, true}, View{"cut x=0.5", "iso", viz::CutPlane{}, true}}) {
    INFO(v.what);
    o.camera = v.camera;
    o.cut = v.cut;
    o.ssao = v.ssao;
    const auto glyph = render(frame, bed.box, o, viz::SphereMapper::Glyph);
    const auto imposter = render(frame, bed.box, o, viz::SphereMapper::Imposter);
    const viz::RenderAgreement a = viz::compare_renders(glyph, imposter);
    INFO("IoU " << a.silhouette_iou << ", mean difference " << 255 * a.mean_difference << "/255");
    // Looking straight down this open lattice every sphere's outline is its own, and the glyph's
    // 20-sided outline, inscribed in the circle, covers 1.6% less: IoU 0.986 at best there.
    CHECK(a.silhouette_iou >= (v.camera == "top" && !v.cut ? 0.98 : 0.99));
    CHECK(a.mean_difference <= 8.0 / 255);
    CHECK(a.mean_difference > 0);  // two renderers: not the same pixels
  }
  // A radius read wrongly would show: all spheres of one radius instead of two differ by more.
  State mono = bed.state;
  for (double& r : mono.R) r = MixedBed::R;
  o.camera = "iso";
  o.cut.reset();
  o.ssao = true;
  const viz::RenderAgreement wrong = viz::compare_renders(
      render(bed.frame(), bed.box, o, viz::SphereMapper::Glyph),
      render(viz::particles_polydata(mono, std::vector<int>(mono.size(), 4), 0.01, bed.box),
             bed.box, o, viz::SphereMapper::Imposter));
  CHECK((wrong.silhouette_iou < 0.99 || wrong.mean_difference > 8.0 / 255));
}

TEST_CASE("render: zoom magnifies the middle of the bed", "[render][mapper]") {
  vizt::no_display();
  // One sphere at the bed's centre (an 11 x 9 top layer) with |F| far above the others: the
  // only one drawn in the top end of the colour map.
  State s = vizt::lattice(11, 9, 2, 5e-5, 0);
  const std::size_t centre = 9 * 11 + 4 * 11 + 5;  // second layer, the middle of its 11 x 9
  s.f[centre] = Vec3(0, 0, 1e-6);
  const Box box{11e-4, 9e-4, 4e-4};
  const auto frame = viz::particles_polydata(s, std::vector<int>(s.size(), 4), 0, box);
  viz::RenderOptions o;
  o.color_by = "force_magnitude";
  o.camera = "top";
  o.width = 480;
  o.height = 360;
  double top[3];
  viz::colormap_rgb(1.0, top);
  // The pixels of the marked sphere, and how far their mean lies from the scene's middle.
  struct Mark {
    long n = 0;
    double off_centre = 0;  // [px]
  };
  const auto mark = [&](double zoom) {
    o.zoom = zoom;
    const auto img = viz::render_particles_image(frame, box, o);
    Mark m;
    double sx = 0, sy = 0;
    for (int y = 0; y < 360; ++y)
      for (int x = 0; x < int(0.82 * 480); ++x)
        if (vizt::distance(vizt::pixel(img, x, y), top) < 0.25) {
          ++m.n;
          sx += x;
          sy += y;
        }
    if (m.n > 0) m.off_centre = std::hypot(sx / m.n - 0.41 * 480, sy / m.n - 180);
    return m;
  };
  const Mark one = mark(1), three = mark(3);
  INFO(one.n << " px at zoom 1, " << three.n << " px at zoom 3");
  REQUIRE(one.n > 20);
  CHECK(double(three.n) / double(one.n) == Approx(9).epsilon(0.2));
  CHECK(three.off_centre < 0.05 * 360);  // the middle stays in the middle
  o.zoom = 0;
  CHECK_THROWS_WITH(viz::render_particles_image(frame, box, o), Contains("zoom 0"));
}

TEST_CASE("render command: --mapper and --zoom, bad values exit 2 naming the flag",
          "[render][mapper]") {
  vizt::no_display();
  TempDir tmp;
  const MixedBed bed;
  const auto frame = tmp / "particles_000001.vtp";
  viz::write_vtp(bed.frame(), frame);
  const auto back = viz::read_vtp(frame);
  const std::string args = "render " + test::shell_quote(frame.string()) + " --size 480x360 -o ";
  const auto png = [&](const std::string& n) { return test::shell_quote((tmp / n).string()); };
  REQUIRE(test::run_cohpack(args + png("default.png")).code == 0);
  REQUIRE(test::run_cohpack(args + png("glyph.png") + " --mapper glyph").code == 0);
  REQUIRE(test::run_cohpack(args + png("zoom.png") + " --mapper imposter --zoom 2.5").code == 0);
  viz::RenderOptions o;
  o.width = 480;
  o.height = 360;
  const auto same = [&](const std::string& file, const viz::RenderOptions& ro) {
    return viz::compare_renders(vizt::read_png(tmp / file),
                                viz::render_particles_image(back, bed.box, ro))
               .mean_difference < 1e-3;
  };
  CHECK(same("default.png", o));  // imposters by default
  o.mapper = viz::SphereMapper::Glyph;
  CHECK(same("glyph.png", o));
  o.mapper = viz::SphereMapper::Imposter;
  o.zoom = 2.5;
  CHECK(same("zoom.png", o));

  for (const auto& [flag, value] : std::vector<std::pair<std::string, std::string>>{
           {"--mapper", "points"}, {"--zoom", "0"}, {"--zoom", "1000"}, {"--zoom", "2x"}}) {
    INFO(flag << " " << value);
    const test::Result r = test::run_cohpack(args + png("bad.png") + " " + flag + " " + value);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Contains(flag) && Contains("'" + value + "'"));
    CHECK_FALSE(std::filesystem::exists(tmp / "bad.png"));
  }
  CHECK(viz::parse_sphere_mapper("glyph") == viz::SphereMapper::Glyph);
  CHECK(viz::parse_zoom("0.5") == 0.5);
}

TEST_CASE("render: leaving out the hidden imposters does not change the picture",
          "[render][mapper]") {
  vizt::no_display();
  // A 14 x 12 x 8 block of touching spheres (most of them hidden from any side), two radii on
  // the top layer so that its gaps show some of the layer below.
  State s = vizt::lattice(14, 12, 8, 5e-5, 1e-9);
  for (std::size_t i = s.size() - 14 * 12; i < s.size(); i += 2) s.R[i] = 3.5e-5;
  const Box box{14e-4, 12e-4, 12e-4};
  const auto frame = viz::particles_polydata(s, std::vector<int>(s.size(), 4), 0, box);
  viz::RenderOptions o;
  o.color_by = "force_magnitude";
  o.width = 480;
  o.height = 360;
  struct View {
    const char* what;
    std::string camera;
    std::optional<viz::CutPlane> cut;
    double zoom;
  };
  for (const View& v : {View{"iso", "iso", {}, 1}, View{"top", "top", {}, 1},
                        View{"front", "front", {}, 1}, View{"iso zoom 3", "iso", {}, 3},
                        View{"cut y=0.4", "iso", viz::CutPlane{viz::CutAxis::Y, 0.4}, 1.5}}) {
    INFO(v.what);
    o.camera = v.camera;
    o.cut = v.cut;
    o.zoom = v.zoom;
    o.cull_hidden = true;
    const auto culled = viz::render_particles_image(frame, box, o);
    o.cull_hidden = false;
    const auto all = viz::render_particles_image(frame, box, o);
    const viz::RenderAgreement a = viz::compare_renders(culled, all);
    INFO("IoU " << a.silhouette_iou << ", mean difference " << 255 * a.mean_difference << "/255");
    CHECK(a.silhouette_iou == 1.0);
    CHECK(a.mean_difference < 1e-5);
  }
}
