// Movies of a run (`cohpack movie`, renders/settling.ogv), decoded with libtheora, a decoder other
// than the VTK writer that encoded them: the frame count, size and rate, one camera and one colour
// range over the series, the errors of the command, and the MP4 path through ffmpeg (a stand-in
// script on the PATH that records what it is given).
#include <catch2/catch.hpp>
#include <fstream>

#include <ogg/ogg.h>
#include <theora/theoradec.h>
#include <vtkPolyData.h>

#include "helpers.hpp"
#include "sim/fileio.hpp"
#include "tests/cli_helpers.hpp"
#include "viz/movie.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

// The picture of every frame of an Ogg/Theora file: Y, Cb and Cr planes (chroma at full size,
// repeated), top row first.
struct Movie {
  int width = 0, height = 0, fps_numerator = 0, fps_denominator = 0;
  struct Frame {
    std::vector<unsigned char> y, cb, cr;
  };
  std::vector<Frame> frames;
  int luma(std::size_t k, int x, int row) const {
    return frames[k].y[std::size_t(row * width + x)];
  }
  // The colour's distance from grey (white, black and the outline's grey have none).
  int chroma(std::size_t k, int x, int row) const {
    const std::size_t i = std::size_t(row * width + x);
    return std::abs(frames[k].cb[i] - 128) + std::abs(frames[k].cr[i] - 128);
  }
};

Movie decode(const fs::path& file) {
  Movie m;
  std::ifstream in(file, std::ios::binary);
  REQUIRE(in);
  ogg_sync_state sync;
  ogg_sync_init(&sync);
  ogg_stream_state stream;
  bool have_stream = false;
  th_info info;
  th_info_init(&info);
  th_comment comment;
  th_comment_init(&comment);
  th_setup_info* setup = nullptr;
  th_dec_ctx* dec = nullptr;
  const auto take = [&](ogg_packet& packet) {
    if (!dec) {
      const int r = th_decode_headerin(&info, &comment, &setup, &packet);
      if (r > 0) return;  // a header packet
      REQUIRE(r == 0);    // the first frame
      dec = th_decode_alloc(&info, setup);
      REQUIRE(dec);
      m.width = int(info.pic_width);
      m.height = int(info.pic_height);
      m.fps_numerator = int(info.fps_numerator);
      m.fps_denominator = int(info.fps_denominator);
    }
    const int r = th_decode_packetin(dec, &packet, nullptr);
    REQUIRE((r == 0 || r == TH_DUPFRAME));
    th_ycbcr_buffer buf;
    REQUIRE(th_decode_ycbcr_out(dec, buf) == 0);
    Movie::Frame f;
    const bool sub_x = info.pixel_fmt == TH_PF_420 || info.pixel_fmt == TH_PF_422;
    const bool sub_y = info.pixel_fmt == TH_PF_420;
    for (int row = 0; row < m.height; ++row)
      for (int x = 0; x < m.width; ++x) {
        const int fx = int(info.pic_x) + x, fy = int(info.pic_y) + row;
        f.y.push_back(buf[0].data[fy * buf[0].stride + fx]);
        const int cx = sub_x ? fx / 2 : fx, cy = sub_y ? fy / 2 : fy;
        f.cb.push_back(buf[1].data[cy * buf[1].stride + cx]);
        f.cr.push_back(buf[2].data[cy * buf[2].stride + cx]);
      }
    m.frames.push_back(std::move(f));
  };
  for (;;) {
    char* buf = ogg_sync_buffer(&sync, 65536);
    in.read(buf, 65536);
    const std::streamsize got = in.gcount();
    ogg_sync_wrote(&sync, long(got));
    ogg_page page;
    while (ogg_sync_pageout(&sync, &page) == 1) {
      if (!have_stream) {
        REQUIRE(ogg_page_bos(&page));
        ogg_stream_init(&stream, ogg_page_serialno(&page));
        have_stream = true;
      }
      REQUIRE(ogg_stream_pagein(&stream, &page) == 0);
      ogg_packet packet;
      while (ogg_stream_packetout(&stream, &packet) == 1) take(packet);
    }
    if (got == 0) break;
  }
  if (dec) th_decode_free(dec);
  th_setup_free(setup);
  th_comment_clear(&comment);
  th_info_clear(&info);
  if (have_stream) ogg_stream_clear(&stream);
  ogg_sync_clear(&sync);
  return m;
}

// Five frames of a 6 x 6 x 2 lattice falling through a tall box onto its floor, every particle
// of frame k with the net force k x 0.1 uN: a series whose colour range (0..0.4 uN) only the
// whole series shows (each frame alone is one constant value) and whose bed moves down.
struct FallingSeries {
  static constexpr int frames = 5;
  Box box{6e-4, 6e-4, 1.6e-3};
  fs::path dir;
  explicit FallingSeries(fs::path d) : dir(std::move(d)) {
    ensure_directory(dir / "frames");
    viz::PvdSeries pvd(dir / "particles.pvd");
    for (int k = 0; k < frames; ++k) {
      State s = vizt::lattice(6, 6, 2, 5e-5);
      for (std::size_t i = 0; i < s.size(); ++i) {
        s.x[i].z() += double(frames - 1 - k) * 2.5e-4;
        s.f[i] = Vec3(double(k) * 1e-7, 0, 0);
      }
      const std::string rel = "frames/particles_00000" + std::to_string(k) + ".vtp";
      viz::write_vtp(viz::particles_polydata(s, std::vector<int>(s.size(), 4), 1e-3 * k, box),
                     dir / rel);
      pvd.add(1e-3 * k, rel);
    }
  }
};

// The scene part of a frame (left of the colour bar, below the caption).
struct Region {
  int x0, x1, y0, y1;
};
Region scene_part(const Movie& m) {
  return {0, int(0.80 * m.width), int(0.15 * m.height), m.height};
}

// Mean luma and mean row of the coloured (sphere) pixels of frame k; count of them.
struct Spheres {
  double luma = 0, row = 0;
  long n = 0;
};
Spheres spheres(const Movie& m, std::size_t k) {
  const Region r = scene_part(m);
  Spheres s;
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x)
      if (m.chroma(k, x, y) > 24) {
        s.luma += m.luma(k, x, y);
        s.row += y;
        ++s.n;
      }
  if (s.n > 0) {
    s.luma /= double(s.n);
    s.row /= double(s.n);
  }
  return s;
}

// The leftmost and rightmost columns of frame k that are not background (spheres, the box
// outline), in the scene part.
std::array<int, 2> extent(const Movie& m, std::size_t k) {
  const Region r = scene_part(m);
  std::array<int, 2> e{r.x1, -1};
  for (int y = r.y0; y < r.y1; ++y)
    for (int x = r.x0; x < r.x1; ++x)
      if (m.luma(k, x, y) < 200) {
        e[0] = std::min(e[0], x);
        e[1] = std::max(e[1], x);
      }
  return e;
}

std::string q(const fs::path& p) {
  return test::shell_quote(p.string());
}

// PATH set for the commands this process starts, restored at the end of the scope.
class PathSetTo {
 public:
  explicit PathSetTo(const std::string& path) {
    if (const char* p = std::getenv("PATH")) saved_ = p;
    setenv("PATH", path.c_str(), 1);
  }
  ~PathSetTo() { setenv("PATH", saved_.c_str(), 1); }
  PathSetTo(const PathSetTo&) = delete;
  PathSetTo& operator=(const PathSetTo&) = delete;

 private:
  std::string saved_;
};

}  // namespace

TEST_CASE("movie: every frame, one camera and one colour range over the series", "[movie]") {
  vizt::no_display();
  const fs::path dir = test::temp_dir("movie_series");
  const FallingSeries series(dir / "run");
  viz::MovieOptions o;
  o.color_by = "force_magnitude";
  o.fps = 7;
  o.width = 480;
  o.height = 360;
  std::vector<std::size_t> seen;
  const viz::MovieResult r = viz::write_movie(series.dir, dir / "m.ogv", o,
                                              [&](std::size_t done, std::size_t total, double) {
                                                CHECK(total == std::size_t(FallingSeries::frames));
                                                seen.push_back(done);
                                              });
  CHECK(r.frames == std::size_t(FallingSeries::frames));
  CHECK(r.bytes == fs::file_size(dir / "m.ogv"));
  CHECK(seen == std::vector<std::size_t>{1, 2, 3, 4, 5});
  for (const auto& e : fs::directory_iterator(dir))  // no temporary left
    CHECK(e.path().filename().string()[0] != '.');

  const Movie m = decode(dir / "m.ogv");
  REQUIRE(m.frames.size() == std::size_t(FallingSeries::frames));
  CHECK(m.width == 480);
  CHECK(m.height == 360);
  CHECK(m.fps_numerator == 7 * m.fps_denominator);

  const Spheres first = spheres(m, 0), last = spheres(m, FallingSeries::frames - 1);
  REQUIRE(first.n > 500);
  REQUIRE(last.n > 500);
  // One colour range: frame 0 (no force) at the dark end of viridis, the last at the bright end;
  // each frame on its own range would show all of them alike.
  CHECK(last.luma - first.luma > 80);
  for (int k = 1; k < FallingSeries::frames; ++k)
    CHECK(spheres(m, k).luma > spheres(m, k - 1).luma);
  // One camera: the bed falls down the picture while the box stays put; fitted per frame, the
  // low bed of the last frame would be framed larger.
  CHECK(last.row - first.row > 0.2 * m.height);
  const std::array<int, 2> e0 = extent(m, 0), e4 = extent(m, FallingSeries::frames - 1);
  CHECK(std::abs(e0[0] - e4[0]) <= 2);
  CHECK(std::abs(e0[1] - e4[1]) <= 2);
  fs::remove_all(dir);
}

TEST_CASE("cohpack movie: the command, its errors, and MP4 through ffmpeg", "[movie][cli]") {
  const fs::path dir = test::temp_dir("movie_cli");
  const FallingSeries series(dir / "run");
  const std::string run = q(series.dir);
  const std::string small = " --size 320x240";

  // The default file, in the run's renders/.
  test::Result r = test::run_cohpack("movie " + run + small + " --color-by speed");
  REQUIRE(r.code == 0);
  CHECK_THAT(r.output, Contains("movie: ") && Contains("renders/movie.ogv") &&
                           Contains("5 frames at 10 fps") && Contains("5/5 frames"));
  CHECK(decode(series.dir / "renders/movie.ogv").frames.size() == 5);

  // Bad input: exit 2 naming the flag or file and the value; the earlier movie untouched.
  const fs::path keep = dir / "keep.ogv";
  test::write(dir, "keep.ogv", "earlier movie");
  const std::string o = " -o " + q(keep);
  struct Bad {
    std::string args, says;
  };
  const std::vector<Bad> bad = {
      {q(dir / "nothing") + o, "nothing: no such run folder"},
      {q(dir) + o, "particles.pvd: missing"},
      {run + o + " --color-by colour", "has no point array 'colour'"},
      {run + o + " --fps 0", "--fps"},
      {run + o + " --fps -3", "--fps"},
      {run + o + " --fps abc", "abc"},
      {run + o + " --fps 2.5", "2.5"},
      {run + o + " --size 321x240", "--size 321x240"},
      {run + " -o " + q(dir / "m.avi"), "m.avi: expected a movie file ending in .ogv"},
  };
  for (const Bad& b : bad) {
    INFO(b.args);
    r = test::run_cohpack("movie " + b.args);
    CHECK(r.code == 2);
    CHECK_THAT(r.output, Contains(b.says));
    CHECK(test::slurp(keep) == "earlier movie");
  }
  // A damaged frame: exit 2 naming it.
  test::write(series.dir / "frames", "particles_000003.vtp", "<VTKFile");
  r = test::run_cohpack("movie " + run + o);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("particles_000003.vtp"));
  CHECK(test::slurp(keep) == "earlier movie");
  const FallingSeries repaired(dir / "run");

  // Unwritable output (its folder is a file): exit 4 naming it.
  r = test::run_cohpack("movie " + run + " -o " + q(keep / "m.ogv"));
  CHECK(r.code == 4);
  CHECK_THAT(r.output, Contains("cannot write " + (keep / "m.ogv").string()));

  // .mp4: refused without ffmpeg on the PATH; with one, it gets every frame as raw RGB on its
  // standard input, top row first, and writes the file named last, which is renamed into place.
  const fs::path bin = dir / "bin";
  fs::create_directories(bin);
  const std::string mp4 = " -o " + q(dir / "m.mp4");
  {
    const PathSetTo only(bin.string());
    r = test::run_cohpack("movie " + run + small + mp4);
  }
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("no ffmpeg on the PATH"));
  CHECK_FALSE(fs::exists(dir / "m.mp4"));
  const auto cohpack_with_path = [&](const std::string& args) {
    const PathSetTo first(bin.string() + ":/usr/bin:/bin");
    return test::run_cohpack(args);
  };

  test::write(bin, "ffmpeg",
              "#!/bin/sh\nprintf '%s\\n' \"$@\" > \"$(dirname \"$0\")/args.txt\"\n"
              "cat > \"$(dirname \"$0\")/stdin.bin\"\n"
              "for a; do out=\"$a\"; done\nprintf 'fake mp4' > \"$out\"\n");
  fs::permissions(bin / "ffmpeg", fs::perms::owner_all);
  r = cohpack_with_path("movie " + run + small + " --fps 12" + mp4);
  CHECK(r.code == 0);
  CHECK(test::slurp(dir / "m.mp4") == "fake mp4");
  CHECK(fs::file_size(bin / "stdin.bin") == std::uintmax_t(5) * 320 * 240 * 3);
  const std::string args = test::slurp(bin / "args.txt");
  CHECK_THAT(args, Contains("rawvideo\n") && Contains("rgb24\n") && Contains("320x240\n") &&
                       Contains("-framerate\n12\n") && Contains("yuv420p\n") && Contains("mp4\n"));
  // The raw frames start with the top row: white background, as the Theora movie's first row.
  const std::string raw = test::slurp(bin / "stdin.bin");
  CHECK(static_cast<unsigned char>(raw[0]) == 255);

  // ffmpeg failing: exit 4, the earlier file kept.
  test::write(bin, "ffmpeg", "#!/bin/sh\ncat > /dev/null\nexit 1\n");
  fs::permissions(bin / "ffmpeg", fs::perms::owner_all);
  r = cohpack_with_path("movie " + run + small + mp4);
  CHECK(r.code == 4);
  CHECK_THAT(r.output, Contains("ffmpeg failed"));
  CHECK(test::slurp(dir / "m.mp4") == "fake mp4");
  fs::remove_all(dir);
}

TEST_CASE("cohpack run: renders/settling.ogv of every frame, none with output.movie = false",
          "[movie][cli]") {
  const fs::path dir = test::temp_dir("movie_run");
  const fs::path scene = test::write(dir, "scene.toml", R"([run]
name = "movie"
dt = 2e-7
t_end = 1e-3
seed = 5

[box]
lx = 1e-3
ly = 1e-3
initial_porosity = 0.8

[particles]
count = 100
distribution = "mono"
radius = 75e-6

[material]
density = 7870
youngs_modulus = 2e9
poisson_ratio = 0.29
restitution = 0.75
friction = 0.42

[contact]
model = "hertz"

[output]
every = 5e-4
plots = false
image_width = 321
image_height = 240
)");
  test::Result r = test::run_cohpack("run " + q(scene) + " --out " + q(dir / "a"));
  REQUIRE(r.code == 0);
  CHECK_THAT(r.output, Contains("movie: " + (dir / "a/renders/settling.ogv").string() +
                                " (3 frames at 10 fps"));
  CHECK_THAT(test::slurp(dir / "a/log.txt"), Contains("renders/settling.ogv (3 frames"));
  const std::size_t listed = viz::read_pvd(dir / "a/particles.pvd").size();
  CHECK(listed == 3);  // t = 0, 5e-4, 1e-3
  const Movie m = decode(dir / "a/renders/settling.ogv");
  CHECK(m.frames.size() == listed);
  CHECK(m.width == 320);  // image_width rounded down to even
  CHECK(m.height == 240);

  r = test::run_cohpack("run " + q(scene) + " --out " + q(dir / "b") + " --set output.movie=false");
  REQUIRE(r.code == 0);
  CHECK(fs::exists(dir / "b/renders/final.png"));
  CHECK_FALSE(fs::exists(dir / "b/renders/settling.ogv"));
  CHECK_THAT(r.output, !Contains("movie:"));
  fs::remove_all(dir);
}
