#pragma once
// Shared fixtures of the viz tests: temporary folders, known small states, PNG pixels.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkSmartPointer.h>

#include "sim/state.hpp"
#include "sim/system.hpp"

namespace vizt {

namespace fs = std::filesystem;

// A fresh folder under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("cohpack_viz_test_" + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& s) const { return path_ / s; }

 private:
  fs::path path_;
};

// Rendering must not need an X server.
inline void no_display() {
  unsetenv("DISPLAY");
}

// nx x ny x nz spheres of radius R on a simple cubic lattice of spacing 2R (touching
// neighbours), the first layer on the floor; net force of particle k = (k, 0, 0) * f_scale.
inline cohpack::State lattice(int nx, int ny, int nz, double R, double f_scale = 1e-7) {
  cohpack::State s;
  int k = 0;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x, ++k) {
        s.add(1000 + k, cohpack::Vec3((2 * x + 1) * R, (2 * y + 1) * R, (2 * z + 1) * R), R,
              2500.0);
        s.f.back() = cohpack::Vec3(k * f_scale, 0, 0);
      }
  return s;
}

inline vtkSmartPointer<vtkImageData> read_png(const fs::path& file) {
  vtkNew<vtkPNGReader> r;
  r->SetFileName(file.c_str());
  r->Update();
  auto img = vtkSmartPointer<vtkImageData>::New();
  img->DeepCopy(r->GetOutput());
  return img;
}

inline std::array<int, 2> size_of(vtkImageData* img) {
  int d[3];
  img->GetDimensions(d);
  return {d[0], d[1]};
}

// RGB of pixel (x, y), y = 0 at the bottom, in [0, 1].
inline std::array<double, 3> pixel(vtkImageData* img, int x, int y) {
  const auto* p = static_cast<const unsigned char*>(img->GetScalarPointer(x, y, 0));
  return {p[0] / 255.0, p[1] / 255.0, p[2] / 255.0};
}

inline bool is_white(const std::array<double, 3>& c, double tol = 0.02) {
  return c[0] > 1 - tol && c[1] > 1 - tol && c[2] > 1 - tol;
}

inline double distance(const std::array<double, 3>& a, const double b[3]) {
  double s = 0;
  for (int k = 0; k < 3; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}

}  // namespace vizt
