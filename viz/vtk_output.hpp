#pragma once
// VTK datasets of a run: particle frames, the contact (force) network, the box, and .pvd series.
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <vtkSmartPointer.h>

#include "sim/analysis.hpp"
#include "sim/frame_arrays.hpp"
#include "sim/neighbour_list.hpp"
#include "sim/scene.hpp"
#include "sim/state.hpp"
#include "sim/system.hpp"

class vtkPolyData;

namespace cohpack::viz {

// size_class of each particle: when the radii take at most 8 distinct values (mono, or e.g. a
// bidisperse initial_state), the rank of the particle's radius among them (0 = smallest);
// otherwise (a continuous distribution) one of 5 equal-width radius bins over [R_min, R_max].
std::vector<int> size_classes(const std::vector<double>& radii);

// One VERTEX cell per particle at its centre with the point arrays of particle_frame_arrays()
// (sim/frame_arrays.hpp), from the state, the per-particle coordination numbers, the Love-Weber
// stress (sim/analysis; `stress` (9 components, row-major: component 3a + b is sigma_ab),
// `pressure` (-tr/3, compression > 0) and `contact_force_sum` are zero without it), the local
// solid fraction of the radical Voronoi cells (voronoi/; NaN for a particle without a value, so
// all NaN without them) and the rattler flags (analysis::find_rattlers; `rattler` 1 for a
// rattler, 0 without them). Field data: TimeValue (simulated time [s]) and box (lx, ly, lz [m]),
// read back by the render command.
vtkSmartPointer<vtkPolyData> particles_polydata(const State& state,
                                                std::span<const int> coordination, double time,
                                                const Box& box,
                                                const analysis::ParticleStress* stress = nullptr,
                                                std::span<const double> local_solid_fraction = {},
                                                std::span<const std::uint8_t> rattler = {});

// The force network: one line cell per touching contact (overlap d > 0), from the centre of i to
// the centre of j, or for a wall contact to its point on the wall. Cell arrays: normal_force
// (normal-law force, elastic + damping [N]), net_normal_force (F_n - F_coh, the load the contact
// carries: compression > 0, tension < 0 [N]), tangential_force (vector [N]), overlap [m],
// cohesive_force (SJKR + vdW attraction [N]), wall (1 for a wall contact), id_i and id_j
// (particle ids; id_j = -1 - wall index for a wall).
vtkSmartPointer<vtkPolyData> contacts_polydata(const State& state,
                                               const std::vector<ContactRecord>& contacts,
                                               double time);

// The six walls of the box as quads (8 points, 6 polygons), cell array wall (0..5).
vtkSmartPointer<vtkPolyData> box_polydata(const Box& box);

// Write a .vtp atomically, zlib-compressed: by default each array base64-encoded inside its
// DataArray element (well-formed XML that any XML parser, and so every ParaView, reads); with
// VtkEncoding::RawAppended as one raw binary block after the XML (see scene.hpp). Throws
// OutputError.
void write_vtp(vtkPolyData* data, const std::filesystem::path& file,
               VtkEncoding encoding = VtkEncoding::Inline);
// Read a .vtp. Throws InputError naming the file when it is missing or unreadable.
vtkSmartPointer<vtkPolyData> read_vtp(const std::filesystem::path& file);

// A ParaView collection (.pvd) that lists every frame of a series with its simulated time,
// rewritten atomically (temporary + rename) each time a frame is added, so a run stopped at any
// moment leaves a valid file.
class PvdSeries {
 public:
  explicit PvdSeries(std::filesystem::path file) : file_(std::move(file)) {}
  // Append a frame (path relative to the .pvd's folder; the last entry again when it names the
  // same file) and rewrite the file. Throws OutputError.
  void add(double time, const std::string& relative_file);
  // Replace every entry (a resumed run keeps the frames before its checkpoint) and rewrite.
  void reset(std::vector<std::pair<double, std::string>> entries);
  const std::filesystem::path& file() const { return file_; }
  const std::vector<std::pair<double, std::string>>& entries() const { return entries_; }
  // The XML text of a collection.
  static std::string xml(const std::vector<std::pair<double, std::string>>& entries);

 private:
  std::filesystem::path file_;
  std::vector<std::pair<double, std::string>> entries_;
};

}  // namespace cohpack::viz
