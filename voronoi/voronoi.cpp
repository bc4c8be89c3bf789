#include "voronoi/voronoi.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <numbers>
#include <string>

#include <voro++/voro++.hh>

#include "sim/convert.hpp"
#include "sim/fileio.hpp"

namespace cohpack::voronoi {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kHistogramBins = 50;  // of the local solid fraction over [0, 1]

// voro++'s advice: about 5.6 particles per computational block (pre_container's
// guess_optimal).
constexpr double kParticlesPerBlock = 5.6;

double sphere_volume(double R) {
  return 4.0 / 3.0 * std::numbers::pi * R * R * R;
}

nlohmann::json opt_json(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json vec_json(const Vec3& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

}  // namespace

Cells tessellate(const State& s, const Container& container, Weighting weighting) {
  const analysis::Aabb& b = container.bounds;
  if (b.empty() || !b.lo.allFinite() || !b.hi.allFinite())
    throw InputError("Voronoi tessellation: the container [" + std::to_string(b.lo.x()) + ", " +
                     std::to_string(b.hi.x()) + "] x [" + std::to_string(b.lo.y()) + ", " +
                     std::to_string(b.hi.y()) + "] x [" + std::to_string(b.lo.z()) + ", " +
                     std::to_string(b.hi.z()) + "] m is empty");
  Cells out;
  out.volume.assign(s.size(), kNaN);
  if (s.size() == 0) return out;

  // voro++ decides whether a vertex lies on a cutting plane with an absolute tolerance (1e-11):
  // lengths in units of the mean radius make that a relative one at any particle size.
  double unit = s.mean_radius();
  if (!(unit > 0) || !std::isfinite(unit)) unit = std::cbrt(b.volume());
  const Vec3 lo = b.lo / unit, hi = b.hi / unit, extent = hi - lo;
  const double per_length =
      std::cbrt(double(s.size()) / (kParticlesPerBlock * extent.x() * extent.y() * extent.z()));
  const auto blocks = [&](double length) {
    return std::max(1, clamp_index(length * per_length + 1, (1 << 10) + 1));
  };
  voro::container_poly con(lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z(), blocks(extent.x()),
                           blocks(extent.y()), blocks(extent.z()), container.periodic[0],
                           container.periodic[1], container.periodic[2], 8);

  // voro++ drops a particle outside a wall-bounded axis, and one on its upper face too (its block
  // index would be n): such a centre is moved down to the last coordinate voro++ places in the
  // top block, at most a few ulps.
  const double a[3] = {con.ax, con.ay, con.az}, sp[3] = {con.xsp, con.ysp, con.zsp};
  const int n[3] = {con.nx, con.ny, con.nz};
  for (std::size_t i = 0; i < s.size(); ++i) {
    Vec3 p = s.x[i] / unit;
    if (!p.allFinite() || !std::isfinite(s.R[i])) continue;
    bool inside = true;
    for (int k = 0; k < 3 && inside; ++k) {
      if (container.periodic[std::size_t(k)]) continue;
      if (p[k] < lo[k] || p[k] > hi[k]) {
        inside = false;
        continue;
      }
      while ((p[k] - a[k]) * sp[k] >= double(n[k])) p[k] = std::nextafter(p[k], lo[k]);
    }
    if (!inside) continue;
    const double r = weighting == Weighting::Radical ? s.R[i] / unit : 0.0;
    con.put(int(i), p.x(), p.y(), p.z(), r);
  }

  const double unit3 = unit * unit * unit;
  voro::voronoicell cell;
  voro::c_loop_all loop(con);
  if (loop.start()) do {
      if (con.compute_cell(cell, loop)) out.volume[std::size_t(loop.pid())] = cell.volume() * unit3;
    } while (loop.inc());
  out.with_cell = std::size_t(std::count_if(out.volume.begin(), out.volume.end(),
                                            [](double v) { return std::isfinite(v); }));
  return out;
}

std::vector<double> solid_fractions(const State& s, const Cells& cells) {
  std::vector<double> phi(s.size(), kNaN);
  for (std::size_t i = 0; i < s.size() && i < cells.volume.size(); ++i)
    if (cells.volume[i] > 0 && std::isfinite(cells.volume[i]))
      phi[i] = sphere_volume(s.R[i]) / cells.volume[i];
  return phi;
}

Container packing_container(const State& s, const Box& box) {
  // One column: only the highest top is used.
  const double top = analysis::bed_height(s, box, 0).max;
  return {
      analysis::Aabb{Vec3::Zero(), Vec3(box.lx, box.ly, box.lz > 0 ? std::min(top, box.lz) : top)}};
}

Voronoi analyze(const State& s, const Box& box, const analysis::AnalysisOptions& o) {
  Voronoi v;
  const double Rm = s.mean_radius();
  const analysis::BedHeight h = analysis::bed_height(s, box, o.column_cell * 2.0 * Rm);
  v.container = packing_container(s, box);
  v.core =
      analysis::core_box(box, h.mean, o.band_wall * Rm, o.band_floor * Rm, o.band_surface * Rm);
  if (v.container.bounds.empty()) {
    v.cells.volume.assign(s.size(), kNaN);
  } else {
    v.cells = tessellate(s, v.container);
  }
  v.local_solid_fraction = solid_fractions(s, v.cells);
  v.in_core = v.core.empty() ? std::vector<bool>(s.size(), false) : analysis::centres_in(s, v.core);

  std::vector<double> known, core;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double phi = v.local_solid_fraction[i];
    if (!std::isfinite(phi)) continue;
    known.push_back(phi);
    if (v.in_core[i]) core.push_back(phi);
  }
  v.mean = analysis::mean_of(known);
  if (v.mean) {
    double sum = 0;
    for (double phi : known) sum += (phi - *v.mean) * (phi - *v.mean);
    v.std_dev = std::sqrt(sum / double(known.size()));
  }
  v.core_particles = core.size();
  v.mean_core = analysis::mean_of(core);
  v.histogram = analysis::histogram(known, 0.0, 1.0, kHistogramBins);
  return v;
}

nlohmann::json to_json(const Voronoi& v) {
  using nlohmann::json;
  const analysis::Histogram& h = v.histogram;
  return {{"mean", opt_json(v.mean)},
          {"std", opt_json(v.std_dev)},
          {"mean_core", opt_json(v.mean_core)},
          {"histogram",
           {{"edges", h.edges},
            {"counts", h.counts},
            {"underflow", h.underflow},
            {"overflow", h.overflow}}},
          {"particles", v.cells.volume.size()},
          {"cells", v.cells.with_cell},
          {"core_particles", v.core_particles},
          {"container",
           {{"lo", vec_json(v.container.bounds.lo)}, {"hi", vec_json(v.container.bounds.hi)}}},
          {"definition",
           "local solid fraction V_sphere / V_cell of each particle's radical (Laguerre) Voronoi "
           "cell (voro++), the cells filling the container [0,lx]x[0,ly]x[0,H_max] (H_max the "
           "highest particle top, as porosity.bulk_max_height) bounded by walls at its faces; mean "
           "and std (population) over the particles with a cell, mean_core over those centred in "
           "porosity.core_box (null: empty core); histogram: 50 bins over [0, 1]"}};
}

void write_csv(const std::filesystem::path& path, const State& s, const Voronoi& v) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(17);
    out << "id,x_m,y_m,z_m,radius_m,cell_volume_m3,local_solid_fraction,core\n";
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double vol = i < v.cells.volume.size() ? v.cells.volume[i] : kNaN;
      const double phi = i < v.local_solid_fraction.size() ? v.local_solid_fraction[i] : kNaN;
      out << s.id[i] << ',' << s.x[i].x() << ',' << s.x[i].y() << ',' << s.x[i].z() << ',' << s.R[i]
          << ',' << vol << ',' << phi << ',' << int(i < v.in_core.size() && v.in_core[i]) << '\n';
    }
  });
}

}  // namespace cohpack::voronoi
