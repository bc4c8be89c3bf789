// The cost of well-formed XML frames: each .vtp given is read and written again in both
// encodings (inline base64 and raw appended, both zlib), alternating, --repeat times; prints the
// size and the median write time of each, and their ratios (inline / raw).
//
//   build/bench/bench_vtk_encoding [--repeat N] FRAME.vtp...
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <vtkPolyData.h>

#include "sim/fileio.hpp"
#include "viz/vtk_output.hpp"

using namespace cohpack;
namespace fs = std::filesystem;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  int repeat = 7;
  std::vector<fs::path> files;
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--repeat") == 0 && a + 1 < argc)
      repeat = std::max(1, std::atoi(argv[++a]));
    else
      files.emplace_back(argv[a]);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_vtk_encoding [--repeat N] FRAME.vtp...\n");
    return 2;
  }
  const fs::path tmp =
      fs::temp_directory_path() / ("bench_vtk_encoding_" + std::to_string(getpid()));
  fs::create_directories(tmp);
  const VtkEncoding kinds[2] = {VtkEncoding::Inline, VtkEncoding::RawAppended};
  double total_size[2] = {0, 0}, total_time[2] = {0, 0};
  std::printf("%-28s %8s %12s %12s %7s %10s %10s %7s\n", "file", "points", "inline B", "raw B",
              "size", "inline ms", "raw ms", "time");
  for (const fs::path& f : files) {
    vtkSmartPointer<vtkPolyData> pd;
    try {
      pd = viz::read_vtp(f);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 2;
    }
    std::vector<double> times[2];
    double size[2] = {0, 0};
    for (int r = 0; r < repeat; ++r)
      for (int k0 = 0; k0 < 2; ++k0) {
        const int k = (r % 2 == 0) ? k0 : 1 - k0;  // alternate which goes first
        const fs::path out = tmp / (k == 0 ? "inline.vtp" : "raw.vtp");
        const auto t0 = std::chrono::steady_clock::now();
        viz::write_vtp(pd, out, kinds[k]);
        times[k].push_back(
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        size[k] = double(fs::file_size(out));
      }
    const double t[2] = {median(times[0]), median(times[1])};
    for (int k = 0; k < 2; ++k) {
      total_size[k] += size[k];
      total_time[k] += t[k];
    }
    std::printf("%-28s %8lld %12.0f %12.0f %7.3f %10.3f %10.3f %7.3f\n",
                f.filename().string().c_str(), (long long)pd->GetNumberOfPoints(), size[0], size[1],
                size[0] / size[1], t[0] * 1e3, t[1] * 1e3, t[0] / t[1]);
  }
  std::printf("%-28s %8s %12.0f %12.0f %7.3f %10.3f %10.3f %7.3f\n", "total", "", total_size[0],
              total_size[1], total_size[0] / total_size[1], total_time[0] * 1e3,
              total_time[1] * 1e3, total_time[0] / total_time[1]);
  fs::remove_all(tmp);
  return 0;
}
