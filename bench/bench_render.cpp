// The cost of a particle render by bed size and sphere mapper: for each N, a jittered lattice of
// N spheres written as a cohpack frame, then read back and rendered (like `cohpack render`) once
// each way, each in a process of its own so that its peak memory is its own: glyphs, imposters
// all drawn, imposters with the hidden ones left out (the default). Prints one markdown table row
// per render, then each against the default: time and memory ratios, how the pictures agree.
//
//   build/bench/bench_render [--n N]... [--mapper glyph|imposter-all|imposter]... [--size WxH]
//                            [--no-ssao] [--keep DIR]
//   build/bench/bench_render --compare A.png B.png
//
// Default: N = 1e3, 1e4, 1e5, 1e6, all three ways, 1200x900, ambient occlusion on (the default
// of the renders). LP_NUM_THREADS (llvmpipe's rasteriser threads) is set to 1 unless it is set.
// --keep DIR keeps the PNGs there (bed_N_mapper.png). --compare prints how two renders of one
// frame (e.g. `cohpack render --mapper glyph` and the default of a run's frame) agree.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPolyData.h>

#include "sim/analysis.hpp"
#include "sim/fileio.hpp"
#include "sim/state.hpp"
#include "viz/offscreen.hpp"
#include "viz/render.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
namespace fs = std::filesystem;

namespace {

constexpr double kRadius = 75e-6;            // [m], the paper's main beds
constexpr double kSpacing = 2.04 * kRadius;  // lattice spacing: neighbours nearly touch
constexpr double kDensity = 7874;            // iron [kg/m^3]

// N spheres on a simple cubic lattice twice as wide as deep (nx = ny = 2 nz), filled layer by
// layer from the floor; each centre moved by up to 0.2 R and each radius by up to 2% (no two
// overlap). Pressure grows with depth (the weight of the spheres above) with 20% scatter, so the
// colours vary over the bed as in a settled one.
struct Bed {
  State state;
  analysis::ParticleStress stress;
  Box box;
};
Bed jittered_lattice(long n) {
  const int nz = int(std::ceil(std::cbrt(double(n) / 4.0)));
  const int nx = 2 * nz;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1, 1);
  Bed bed;
  bed.box = {nx * kSpacing, nx * kSpacing, 1.5 * nz * kSpacing};
  const double top = nz * kSpacing;
  for (long k = 0; k < n; ++k) {
    const long x = k % nx, y = (k / nx) % nx, z = k / (long(nx) * nx);
    const Vec3 c = Vec3((double(x) + 0.5) * kSpacing, (double(y) + 0.5) * kSpacing,
                        (double(z) + 0.5) * kSpacing) +
                   0.2 * kRadius * Vec3(u(rng), u(rng), u(rng)) / std::sqrt(3.0);
    bed.state.add(std::int64_t(k), c, kRadius * (1 + 0.02 * u(rng)), kDensity);
    const double p = kDensity * 9.81 * 0.52 * (top - c.z()) * (1 + 0.2 * u(rng));
    bed.stress.pressure.push_back(p);
    bed.stress.sigma.push_back(-p * Eigen::Matrix3d::Identity());
    bed.stress.contact_force_sum.push_back(0);
  }
  return bed;
}

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}
double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Timing {
  double read = 0, render_wall = 0, render_cpu = 0, png = 0;
};

// In a child process: fn(), then exit 0, or 1 after printing what it threw. The parent gets the
// child's peak resident memory [bytes] and its result through `out` (a pipe of T's bytes).
template <class T, class Fn>
bool in_child(Fn fn, T& out, long& max_rss_bytes) {
  int fds[2];
  if (pipe(fds) != 0) return false;
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    close(fds[0]);
    int code = 0;
    try {
      const T r = fn();
      if (write(fds[1], &r, sizeof r) != ssize_t(sizeof r)) code = 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench_render: %s\n", e.what());
      code = 1;
    }
    close(fds[1]);
    std::fflush(stdout);
    _exit(code);
  }
  close(fds[1]);
  const bool got = read(fds[0], &out, sizeof out) == ssize_t(sizeof out);
  close(fds[0]);
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  max_rss_bytes = ru.ru_maxrss * 1024L;
  return got && WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

vtkSmartPointer<vtkImageData> read_png(const fs::path& file) {
  vtkNew<vtkPNGReader> r;
  r->SetFileName(file.c_str());
  r->Update();
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->DeepCopy(r->GetOutput());
  return img;
}

// How a render draws its spheres: a mapper, and for imposters whether the hidden ones are left
// out (the default) or all drawn.
struct Variant {
  viz::SphereMapper mapper;
  bool cull = true;
  const char* name() const {
    return mapper == viz::SphereMapper::Glyph ? "glyph" : cull ? "imposter" : "imposter-all";
  }
};
Variant parse_variant(const std::string& text) {
  if (text == "imposter-all") return {viz::SphereMapper::Imposter, false};
  return {viz::parse_sphere_mapper(text), true};
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<long> sizes;
  std::vector<Variant> variants;
  int width = 1200, height = 900;
  bool ssao = true;
  fs::path keep;
  if (argc == 4 && std::strcmp(argv[1], "--compare") == 0) {
    const viz::RenderAgreement a = viz::compare_renders(read_png(argv[2]), read_png(argv[3]));
    std::printf("silhouette IoU %.4f, mean channel difference %.2f/255\n", a.silhouette_iou,
                255 * a.mean_difference);
    return 0;
  }
  try {
    for (int a = 1; a < argc; ++a) {
      const std::string arg = argv[a];
      const bool has_value = a + 1 < argc;
      if (arg == "--n" && has_value)
        sizes.push_back(std::atol(argv[++a]));
      else if (arg == "--mapper" && has_value)
        variants.push_back(parse_variant(argv[++a]));
      else if (arg == "--size" && has_value)
        std::tie(width, height) = viz::parse_image_size(argv[++a]);
      else if (arg == "--no-ssao")
        ssao = false;
      else if (arg == "--keep" && has_value)
        keep = argv[++a];
      else {
        std::fprintf(stderr,
                     "usage: bench_render [--n N]... [--mapper glyph|imposter-all|imposter]... "
                     "[--size WxH] "
                     "[--no-ssao] [--keep DIR]\n");
        return 2;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_render: %s\n", e.what());
    return 2;
  }
  if (sizes.empty()) sizes = {1000, 10000, 100000, 1000000};
  if (variants.empty())
    variants = {{viz::SphereMapper::Glyph},
                {viz::SphereMapper::Imposter, false},
                {viz::SphereMapper::Imposter}};
  setenv("LP_NUM_THREADS", "1", 0);
  unsetenv("DISPLAY");
  const fs::path dir = keep.empty() ? fs::temp_directory_path() /
                                          ("cohpack_bench_render_" + std::to_string(getpid()))
                                    : keep;
  fs::create_directories(dir);

  std::printf("%dx%d, ambient occlusion %s, LP_NUM_THREADS=%s\n\n", width, height,
              ssao ? "on" : "off", std::getenv("LP_NUM_THREADS"));
  std::printf("| N | mapper | read [s] | render [s] | render CPU [s] | PNG [s] | max RSS [MB] |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- |\n");
  struct Row {
    long n;
    std::string variant;
    Timing t;
    long rss;
  };
  std::vector<Row> rows;
  int failures = 0;
  for (long n : sizes) {
    const fs::path frame = dir / ("bed_" + std::to_string(n) + ".vtp");
    int written = 0;
    long rss = 0;
    // The frame is made in a child too, so that no render inherits its memory.
    if (!in_child(
            [&] {
              const Bed bed = jittered_lattice(n);
              viz::write_vtp(
                  viz::particles_polydata(bed.state, std::vector<int>(bed.state.size(), 6), 0.0,
                                          bed.box, &bed.stress),
                  frame);
              return 1;
            },
            written, rss)) {
      std::fprintf(stderr, "bench_render: cannot write the %ld-sphere frame\n", n);
      return 1;
    }
    for (const Variant& v : variants) {
      const fs::path png = dir / ("bed_" + std::to_string(n) + "_" + v.name() + ".png");
      Timing t;
      const bool ok = in_child(
          [&] {
            Timing r;
            double w0 = wall_seconds();
            const vtkSmartPointer<vtkPolyData> pd = viz::read_vtp(frame);
            r.read = wall_seconds() - w0;
            viz::RenderOptions o;
            o.width = width;
            o.height = height;
            o.ssao = ssao;
            o.mapper = v.mapper;
            o.cull_hidden = v.cull;
            const Box box = viz::frame_box(pd);
            w0 = wall_seconds();
            const double c0 = cpu_seconds();
            const vtkSmartPointer<vtkImageData> image = viz::render_particles_image(pd, box, o);
            r.render_cpu = cpu_seconds() - c0;
            r.render_wall = wall_seconds() - w0;
            w0 = wall_seconds();
            viz::write_png(image, png);
            r.png = wall_seconds() - w0;
            return r;
          },
          t, rss);
      if (!ok) {
        std::printf("| %ld | %s | failed | | | | |\n", n, v.name());
        ++failures;
        continue;
      }
      std::printf("| %ld | %s | %.2f | %.2f | %.2f | %.2f | %.0f |\n", n, v.name(), t.read,
                  t.render_wall, t.render_cpu, t.png, double(rss) / 1e6);
      rows.push_back({n, v.name(), t, rss});
    }
  }

  // Each variant against the imposters (the default), frame by frame: the ratios and how the
  // pictures agree.
  std::printf(
      "\n| N | variant | render CPU / imposter's | max RSS / imposter's | silhouette IoU | "
      "mean channel difference [/255] |\n| --- | --- | --- | --- | --- | --- |\n");
  for (long n : sizes) {
    const Row* ref = nullptr;
    for (const Row& r : rows)
      if (r.n == n && r.variant == "imposter") ref = &r;
    if (!ref) continue;
    const auto png = [&](const std::string& v) {
      return read_png(dir / ("bed_" + std::to_string(n) + "_" + v + ".png"));
    };
    const vtkSmartPointer<vtkImageData> ref_image = png("imposter");
    for (const Row& r : rows) {
      if (r.n != n || &r == ref) continue;
      const viz::RenderAgreement a = viz::compare_renders(png(r.variant), ref_image);
      std::printf("| %ld | %s | %.2f | %.2f | %.4f | %.2f |\n", n, r.variant.c_str(),
                  r.t.render_cpu / ref->t.render_cpu, double(r.rss) / double(ref->rss),
                  a.silhouette_iou, 255 * a.mean_difference);
    }
  }
  if (keep.empty()) {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  return failures == 0 ? 0 : 1;
}
