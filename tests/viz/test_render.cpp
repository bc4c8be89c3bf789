// Headless renders with DISPLAY unset: size, not blank, colours spanning the colour map, ambient
// occlusion; the `cohpack render` command and its errors.
#include <catch2/catch.hpp>
#include <fstream>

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

// An 11 x 8 x 3 lattice filling the box footprint; |F| rising along x from 0 to 1 uN, so a top
// view shows 0, 0.1, ..., 1 of the colour map.
struct Bed {
  State state = make_state();
  Box box{1.1e-3, 8e-4, 3e-4};  // the bed fills the box
  static State make_state() {
    State s = vizt::lattice(11, 8, 3, 5e-5);
    for (std::size_t i = 0; i < s.size(); ++i) s.f[i] = Vec3(0, 0, double(i % 11) / 10 * 1e-6);
    return s;
  }
  vtkSmartPointer<vtkPolyData> frame() const {
    return viz::particles_polydata(state, std::vector<int>(state.size(), 4), 0.01, box);
  }
};

// Fraction of non-white pixels inside the bounding rectangle of the non-white pixels in the
// scene part of the image (left of the scalar bar strip, below the caption); the rectangle's
// share of that part's width.
struct Coverage {
  double filled = 0, width_share = 0;
};
Coverage coverage(vtkImageData* img) {
  const auto [w, h] = vizt::size_of(img);
  const int xs = int(0.80 * w), ys = int(0.90 * h);
  int x0 = w, x1 = -1, y0 = h, y1 = -1;
  for (int y = 0; y < ys; ++y)
    for (int x = 0; x < xs; ++x)
      if (!vizt::is_white(vizt::pixel(img, x, y))) {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
      }
  if (x1 < 0) return {};
  long n = 0, in = 0;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x, ++n)
      if (!vizt::is_white(vizt::pixel(img, x, y))) ++in;
  return {double(in) / double(n), double(x1 - x0 + 1) / xs};
}

}  // namespace

TEST_CASE("render: PNG of the requested size, not blank, with DISPLAY unset", "[render]") {
  vizt::no_display();
  TempDir tmp;
  const Bed bed;
  const auto frame = bed.frame();
  for (const std::string camera : {"top", "iso", "front"}) {
    INFO(camera);
    viz::RenderOptions o;
    o.camera = camera;
    o.width = 480;
    o.height = 360;
    const auto png = tmp / ("bed_" + camera + ".png");
    viz::render_particles(frame, bed.box, o, png);
    REQUIRE(std::filesystem::exists(png));
    const auto img = vizt::read_png(png);
    CHECK(vizt::size_of(img) == std::array<int, 2>{480, 360});
    const Coverage c = coverage(img);
    CHECK(c.width_share > 0.6);  // the bed fills the picture
    // Inside the bed's projection: spheres, not background. The top and front views project the
    // bed on a rectangle (a square lattice covers pi/4 of it, plus the layers behind), the iso
    // view on a hexagon filling ~3/4 of its bounding rectangle.
    CHECK(c.filled > (camera == "iso" ? 0.55 : 0.75));
  }
}

TEST_CASE("render: colours span the colour map when the forces differ", "[render]") {
  vizt::no_display();
  const Bed bed;
  viz::RenderOptions o;
  o.color_by = "force_magnitude";
  o.camera = "top";
  o.width = 400;
  o.height = 300;
  const auto img = viz::render_particles_image(bed.frame(), bed.box, o);
  const auto [w, h] = vizt::size_of(img);
  double lo_rgb[3], mid_rgb[3], hi_rgb[3];
  viz::colormap_rgb(0.0, lo_rgb);
  viz::colormap_rgb(0.5, mid_rgb);
  viz::colormap_rgb(1.0, hi_rgb);
  double best_lo = 9, best_mid = 9, best_hi = 9;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < int(0.8 * w); ++x) {
      const auto c = vizt::pixel(img, x, y);
      best_lo = std::min(best_lo, vizt::distance(c, lo_rgb));
      best_mid = std::min(best_mid, vizt::distance(c, mid_rgb));
      best_hi = std::min(best_hi, vizt::distance(c, hi_rgb));
    }
  CHECK(best_lo < 0.08);
  CHECK(best_mid < 0.08);
  CHECK(best_hi < 0.08);

  // Equal forces: every sphere the same colour (the middle of the map), no crash.
  State s = bed.state;
  for (auto& f : s.f) f = Vec3(0, 0, 1e-6);
  const auto flat = viz::render_particles_image(
      viz::particles_polydata(s, std::vector<int>(s.size(), 0), 0, bed.box), bed.box, o);
  CHECK(vizt::size_of(flat) == std::array<int, 2>{400, 300});
}

TEST_CASE("render command: a saved frame to PNG, errors name the file and array", "[render]") {
  vizt::no_display();
  TempDir tmp;
  const Bed bed;
  const auto frame = tmp / "particles_000001.vtp";
  viz::write_vtp(bed.frame(), frame);
  const auto out = tmp / "out.png";
  CHECK(viz::render_frame_command(frame, "speed", "front", 320, 240, out) == 0);
  CHECK(vizt::size_of(vizt::read_png(out)) == std::array<int, 2>{320, 240});
  CHECK(viz::render_frame_command(frame, "velocity", "iso", 200, 200, out) == 0);

  const auto missing = tmp / "missing.vtp";
  CHECK_THROWS_MATCHES(
      viz::render_frame_command(missing, "force_magnitude", "iso", 320, 240, out), InputError,
      Catch::Matchers::Message("cannot read " + missing.string() + ": no such file"));
  std::ofstream(tmp / "bad.vtp") << "<VTKFile type=\"PolyData\"";
  CHECK_THROWS_AS(
      viz::render_frame_command(tmp / "bad.vtp", "force_magnitude", "iso", 320, 240, out),
      InputError);
  try {
    viz::render_frame_command(frame, "temperature", "iso", 320, 240, out);
    FAIL("no error for an unknown array");
  } catch (const InputError& e) {
    CHECK_THAT(e.what(), Contains(frame.string()) && Contains("'temperature'") &&
                             Contains("force_magnitude"));
  }
  CHECK_THROWS_WITH(viz::render_frame_command(frame, "speed", "side", 320, 240, out),
                    Contains("side"));
  CHECK_THROWS_AS(viz::render_frame_command(frame, "speed", "iso", 4, 4, out), InputError);
  std::ofstream(tmp / "afile") << "x";
  CHECK_THROWS_AS(
      viz::render_frame_command(frame, "speed", "iso", 320, 240, tmp / "afile" / "out.png"),
      OutputError);
}

TEST_CASE("image sizes: WxH", "[render]") {
  CHECK(viz::parse_image_size("1200x900") == std::pair<int, int>{1200, 900});
  CHECK(viz::parse_image_size("64X48") == std::pair<int, int>{64, 48});
  for (const char* bad : {"1200", "1200x", "x900", "1200x900x3", "10x10", "1200*900", "a x b"})
    CHECK_THROWS_WITH(viz::parse_image_size(bad), Contains(std::string("'") + bad + "'"));
}

TEST_CASE("render: an empty bed is just the box", "[render]") {
  vizt::no_display();
  const Box box{1e-3, 1e-3, 1e-3};
  viz::RenderOptions o;
  o.width = 200;
  o.height = 150;
  const auto img =
      viz::render_particles_image(viz::particles_polydata(State{}, {}, 0, box), box, o);
  REQUIRE(vizt::size_of(img) == std::array<int, 2>{200, 150});
  // The scene (left of the colour-bar strip): the dark grey outline of the box, and not one
  // coloured pixel (a sphere, drawn from the colour map, would be).
  int outline = 0, coloured = 0;
  for (int y = 0; y < 150; ++y)
    for (int x = 0; x < int(0.8 * 200); ++x) {
      const auto c = vizt::pixel(img, x, y);
      const double hi = std::max({c[0], c[1], c[2]}), lo = std::min({c[0], c[1], c[2]});
      if (hi - lo > 0.1)
        ++coloured;
      else if (hi < 0.5)
        ++outline;
    }
  INFO("outline pixels " << outline << ", coloured " << coloured);
  CHECK(outline > 100);
  CHECK(coloured == 0);
}

TEST_CASE("colour-bar labels: distinct and round for any range, one value for a constant",
          "[render]") {
  const auto distinct = [](const viz::ColourBarLabels& l) {
    for (std::size_t k = 1; k < l.labels.size(); ++k)
      if (l.labels[k] == l.labels[k - 1] || !(l.values[k] > l.values[k - 1])) return false;
    return true;
  };
  SECTION("0..1: 0, 0.2, ..., 1") {
    const auto l = viz::colour_bar_labels(0, 1, false);
    CHECK(l.labels == std::vector<std::string>{"0", "0.2", "0.4", "0.6", "0.8", "1"});
    CHECK(l.title_note.empty());
  }
  SECTION("hundreds and thousands as numbers, not 1e+02..4e+02; a symmetric range with 0") {
    CHECK(viz::colour_bar_labels(0, 460, false).labels ==
          std::vector<std::string>{"0", "100", "200", "300", "400"});
    CHECK(viz::colour_bar_labels(-600, 600, false).labels ==
          std::vector<std::string>{"-500", "-250", "0", "250", "500"});
    CHECK(viz::colour_bar_labels(0, 2.4e4, false).labels ==
          std::vector<std::string>{"0", "5000", "10000", "15000", "20000"});
  }
  SECTION("a 0.5% range (a bed at rest coloured by its weight) reads as offsets") {
    // The old bar printed 1.37e-07, 1.37e-07, 1.36e-07, 1.36e-07, 1.36e-07 here.
    const double lo = 1.3600e-7, hi = 1.3668e-7;
    const auto l = viz::colour_bar_labels(lo, hi, false);
    INFO(l.title_note);
    REQUIRE(l.labels.size() >= 3);
    CHECK(distinct(l));
    CHECK(l.values.front() >= lo);
    CHECK(l.values.back() <= hi);
    CHECK_FALSE(l.title_note.empty());
    CHECK(l.title_note.rfind("value - ", 0) == 0);
    // label = value - reference, both as printed.
    const double ref = std::stod(l.title_note.substr(8));
    for (std::size_t k = 0; k < l.values.size(); ++k)
      CHECK(std::stod(l.labels[k]) == Approx(l.values[k] - ref).margin(1e-3 * (hi - lo)));
  }
  SECTION("a constant array: its one value") {
    const auto l = viz::colour_bar_labels(2.5e-7, 2.5e-7, false);
    CHECK(l.labels == std::vector<std::string>{"2.5e-07"});
    CHECK(l.title_note == "constant");
    const auto z = viz::colour_bar_labels(0, 0, false);
    CHECK(z.labels == std::vector<std::string>{"0"});
  }
  SECTION("integers: whole ticks only") {
    const auto l = viz::colour_bar_labels(0, 12, true);
    CHECK(distinct(l));
    for (const std::string& s : l.labels) CHECK(s.find('.') == std::string::npos);
    const auto small = viz::colour_bar_labels(1, 3, true);
    CHECK(small.labels == std::vector<std::string>{"1", "2", "3"});
  }
  SECTION("many ranges: always 2-6 distinct labels inside the range") {
    for (double lo : {-3e-5, -1.0, 0.0, 1e-9, 7.0, 123456.0})
      for (double w : {1e-12, 1e-6, 3e-3, 0.37, 1.0, 5e4}) {
        const double hi = lo + w * (lo == 0 ? 1 : std::abs(lo));
        const auto l = viz::colour_bar_labels(lo, hi, false);
        INFO(lo << " .. " << hi);
        CHECK(l.labels.size() >= 2);
        CHECK(l.labels.size() <= 6);
        CHECK(distinct(l));
        CHECK(l.values.front() >= lo - 1e-9 * (hi - lo));
        CHECK(l.values.back() <= hi + 1e-9 * (hi - lo));
      }
  }
}

TEST_CASE("render: values of both signs get the diverging map, centred on zero", "[render]") {
  vizt::no_display();
  const Bed bed;
  // Pressure -1..+2 kPa along x: the map spans -2..+2, so the most negative particles are a
  // light blue (0.25 of the map), the most positive the map's red end, zero its white middle.
  analysis::ParticleStress st;
  for (std::size_t i = 0; i < bed.state.size(); ++i) {
    const double p = -1e3 + 3e3 * double(i % 11) / 10;
    Eigen::Matrix3d sigma = Eigen::Matrix3d::Identity() * (-p);
    st.sigma.push_back(sigma);
    st.pressure.push_back(p);
    st.contact_force_sum.push_back(0);
  }
  viz::RenderOptions o;  // the default: pressure
  o.camera = "top";
  o.width = 400;
  o.height = 300;
  const auto img = viz::render_particles_image(
      viz::particles_polydata(bed.state, std::vector<int>(bed.state.size(), 4), 0.01, bed.box, &st),
      bed.box, o);
  const auto [w, h] = vizt::size_of(img);
  double red[3], light_blue[3], viridis_yellow[3];
  viz::diverging_rgb(1.0, red);
  viz::diverging_rgb(0.25, light_blue);
  viz::colormap_rgb(1.0, viridis_yellow);
  double best_red = 9, best_blue = 9, best_yellow = 9;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < int(0.8 * w); ++x) {
      const auto c = vizt::pixel(img, x, y);
      best_red = std::min(best_red, vizt::distance(c, red));
      best_blue = std::min(best_blue, vizt::distance(c, light_blue));
      best_yellow = std::min(best_yellow, vizt::distance(c, viridis_yellow));
    }
  CHECK(best_red < 0.08);
  CHECK(best_blue < 0.08);
  CHECK(best_yellow > 0.3);  // not the sequential map
}

namespace {
// Mean luma (0..1) of the non-white pixels of an image part, and their count.
struct Shade {
  double luma = 0;
  long n = 0;
};
Shade shade(vtkImageData* img, int x0, int x1) {
  const auto [w, h] = vizt::size_of(img);
  Shade s;
  for (int y = 0; y < int(0.88 * h); ++y)  // below the caption
    for (int x = x0; x < std::min(x1, w); ++x) {
      const auto c = vizt::pixel(img, x, y);
      if (vizt::is_white(c)) continue;
      s.luma += 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
      ++s.n;
    }
  if (s.n > 0) s.luma /= double(s.n);
  return s;
}

// Mean absolute channel difference of two images of the same size.
double difference(vtkImageData* a, vtkImageData* b) {
  const auto [w, h] = vizt::size_of(a);
  REQUIRE(vizt::size_of(b) == std::array<int, 2>{w, h});
  double sum = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const auto p = vizt::pixel(a, x, y), q = vizt::pixel(b, x, y);
      for (int c = 0; c < 3; ++c) sum += std::abs(p[c] - q[c]);
    }
  return sum / (3.0 * w * h);
}
}  // namespace

TEST_CASE("render: ambient occlusion darkens the packing, not the colour bar; --no-ssao is off",
          "[render]") {
  vizt::no_display();
  TempDir tmp;
  const Bed bed;
  viz::RenderOptions o;
  o.width = 480;
  o.height = 360;
  o.color_by = "force_magnitude";
  const auto on = viz::render_particles_image(bed.frame(), bed.box, o);
  o.ssao = false;
  const auto off = viz::render_particles_image(bed.frame(), bed.box, o);
  // The spheres: the same ones, darker where they touch and in the layers behind the first.
  const Shade s_on = shade(on, 0, int(0.8 * 480)), s_off = shade(off, 0, int(0.8 * 480));
  CHECK(std::abs(double(s_on.n - s_off.n)) < 0.02 * double(s_off.n));
  CHECK(s_off.luma - s_on.luma > 0.03);
  // The colour-bar strip is drawn without it.
  const Shade b_on = shade(on, int(0.83 * 480), 480), b_off = shade(off, int(0.83 * 480), 480);
  CHECK(b_on.n == b_off.n);
  CHECK(b_on.luma == Approx(b_off.luma).margin(1e-9));

  // `cohpack render` turns it off with --no-ssao only.
  const auto frame = tmp / "particles_000001.vtp";
  viz::write_vtp(bed.frame(), frame);
  const auto back = viz::read_vtp(frame);
  const std::string args = "render " + test::shell_quote(frame.string()) +
                           " --color-by force_magnitude --size 480x360 -o ";
  REQUIRE(test::run_cohpack(args + test::shell_quote((tmp / "on.png").string())).code == 0);
  REQUIRE(
      test::run_cohpack(args + test::shell_quote((tmp / "off.png").string()) + " --no-ssao").code ==
      0);
  o.ssao = false;
  CHECK(difference(vizt::read_png(tmp / "off.png"), viz::render_particles_image(back, bed.box, o)) <
        1e-3);
  o.ssao = true;
  CHECK(difference(vizt::read_png(tmp / "on.png"), viz::render_particles_image(back, bed.box, o)) <
        1e-3);
  CHECK(difference(vizt::read_png(tmp / "on.png"), vizt::read_png(tmp / "off.png")) > 0.005);
}
