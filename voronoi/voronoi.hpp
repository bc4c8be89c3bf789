#pragma once
// Radical (Laguerre) Voronoi tessellation of a packing with voro++ (Debian voro++-dev), and the
// local solid fraction of each particle. A library of its own above sim/ (docs/architecture.md):
// sim/ depends on Eigen, toml++ and nlohmann-json only.
// Definitions:
// - radical cell of particle i: the points x of the container with
//   |x - x_i|^2 - R_i^2 <= |x - x_j|^2 - R_j^2 for every other particle j (the power diagram;
//   between touching spheres the face is their common tangent plane, so a big sphere's cell is
//   not cut through its body as a plain Voronoi cell would be);
// - local solid fraction of i: V_sphere / V_cell, V_sphere = 4/3 pi R_i^3 (the whole sphere,
//   as porosity counts pair overlaps twice);
// - the container of a packing: the bed box [0,lx] x [0,ly] x [0,H_max], its faces walls, with
//   H_max the highest particle top (analysis.porosity.bulk_max_height's height), lowered to lz if
//   a particle overlaps the ceiling. No particle centre lies above H_max, so every particle of
//   a valid state has a cell, and the cells fill the container: the top particles' cells
//   reach up to H_max and take in the void above the free surface (mean_core leaves that band
//   out).
#include <array>
#include <cstddef>
#include <filesystem>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/analysis.hpp"
#include "sim/state.hpp"

namespace cohpack::voronoi {

// The cells' weights: Radical (the power diagram of the radii) or Plain (every radius taken
// equal: the ordinary Voronoi tessellation of the centres).
enum class Weighting { Radical, Plain };

// The region the cells fill: walls at the faces of `bounds`, except along a periodic axis.
struct Container {
  analysis::Aabb bounds;                              // [m]
  std::array<bool, 3> periodic{false, false, false};  // x, y, z
};

struct Cells {
  // Per particle: the volume of its cell [m^3]; NaN for a particle without a cell (its centre
  // not finite or outside a non-periodic side of the container, or its cell cut away entirely
  // by its neighbours' weights).
  std::vector<double> volume;
  std::size_t with_cell = 0;  // particles with a cell
};

// The cells of every particle of `s` in the container (voro++ container_poly; a centre on the
// upper face of a wall-bounded axis counts as inside). Throws InputError when the container is
// empty.
Cells tessellate(const State& s, const Container& container,
                 Weighting weighting = Weighting::Radical);

// V_sphere / V_cell per particle; NaN where the cell volume is NaN or not positive.
std::vector<double> solid_fractions(const State& s, const Cells& cells);

// The container of a packing (above): [0,lx] x [0,ly] x [0, min(H_max, lz)], walls everywhere.
Container packing_container(const State& s, const Box& box);

// ---------------------------------------------------------------------------------------------
// The analysis of a packing (summary.json analysis.voronoi, analysis/voronoi.csv)
// ---------------------------------------------------------------------------------------------

struct Voronoi {
  Container container;
  Cells cells;
  std::vector<double> local_solid_fraction;  // per particle, NaN without a cell
  analysis::Aabb core;        // the porosity core box (sim/analysis core_box; may be empty)
  std::vector<bool> in_core;  // centre in the core box
  std::optional<double> mean, std_dev, mean_core;  // over the particles with a cell; std_dev:
                                                   // the population one
  std::size_t core_particles = 0;                  // particles with a cell centred in the core
  analysis::Histogram histogram;                   // of local_solid_fraction, 50 bins over [0, 1]
};

// The tessellation of packing_container(s, box) and its statistics; the core box as
// analysis::analyze makes it from the same options (band widths in mean radii below the mean bed
// height H).
Voronoi analyze(const State& s, const Box& box, const analysis::AnalysisOptions& options = {});

// summary.json analysis.voronoi: mean, std, mean_core (null: empty core), histogram {edges,
// counts, underflow, overflow}, cells, particles, container {lo, hi}, core_particles, definition.
nlohmann::json to_json(const Voronoi& v);

// id,x_m,y_m,z_m,radius_m,cell_volume_m3,local_solid_fraction,core (1: centred in the core box);
// "nan" for a particle without a cell. write_file_atomic; OutputError on failure.
void write_csv(const std::filesystem::path& path, const State& s, const Voronoi& v);

}  // namespace cohpack::voronoi
