#pragma once
// Packing analysis: pure functions of a particle state (and, for pair forces, the contact list).
// Definitions (issue 4; the paper's ones marked [paper]):
// - coordination number of i [paper]: the number of particles j != i with
//   |x_i - x_j| < f (R_i + R_j), f = 1.01 (a parameter); walls are not counted. "touching":
//   the same with f = 1 (overlap d > 0).
// - bed height H: the bed is cut into a grid of columns (cell ~ 2 mean diameters); the height of a
//   column is the highest particle top z + R among the particles centred in it (0 if none); H is
//   the mean over the columns, H_max the highest top of all.
// - porosity [paper: void volume / bed volume]: 1 - (particle volume inside the bed box
//   [0,lx] x [0,ly] x [0,H]) / (lx ly H), the volume inside computed exactly (sphere-box
//   intersection); pair overlaps (d/R ~ 1e-3) are counted twice. "core": the same in the box
//   that leaves out bands near the side walls, the floor and the free surface (z = H).
// - RDF g(r): ordered pairs (i, j != i) of particles centred in the bed box, binned by distance,
//   divided by the ideal-gas expectation sum_i (N - 1)/V_bed |shell(x_i; r1, r2) ∩ bed box|, so
//   g -> 1 at large r for uniform random points even in a thin bed.
// - net contact force of i: |State::f_i| (every force but gravity); at rest |F| = m g.
// - pair normal force of a contact: |F_n - F_coh|, the normal component of the contact force
//   (normal law + SJKR/vdW attraction), touching contacts (d > 0) only, walls excluded by
//   default (AnalysisOptions::contact_force_include_walls).
// - net normal force (the load a contact carries): F_n - F_coh signed, compression > 0; the
//   strong network: compressive contacts above the mean compressive force; P(f/<f>) is the
//   density of f/<f> over the compressive contacts (tensile ones counted apart).
// - rattler: a particle with no force-bearing contact (|F_n - F_coh| > 1e-3 <|f|>, walls
//   included); wall loads: the force of the bed on each wall; fabric: <n (outer) n> over the
//   touching pairs; force balance: sum_i |F_i + m_i g|; stress profile: sigma_zz of horizontal
//   slices beside the hydrostatic and Janssen lines (definitions at the functions below).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/neighbour_list.hpp"
#include "sim/state.hpp"
#include "sim/system.hpp"

namespace cohpack::analysis {

// ---------------------------------------------------------------------------------------------
// Exact geometry
// ---------------------------------------------------------------------------------------------

// An axis-aligned box [lo, hi] [m].
struct Aabb {
  Vec3 lo = Vec3::Zero(), hi = Vec3::Zero();
  double volume() const;  // 0 when empty [m^3]
  bool empty() const;     // hi <= lo on some axis
};
// The bed box [0,lx] x [0,ly] x [0,height].
Aabb bed_box(const Box& box, double height);

// Area of the disk of radius r centred at the origin ∩ the rectangle [x0,x1] x [y0,y1], closed
// form (inclusion-exclusion of quadrant pieces) [m^2].
double circle_rect_area(double r, double x0, double x1, double y0, double y1);

// Volume of the sphere (centre c, radius R) ∩ the box. The disk-rectangle area A(z) is exact; it is
// integrated over z by adaptive Gauss-Kronrod (7-15) on the pieces between the heights where A is
// not smooth (circle tangent to an edge line or through a corner), each piece mapped by
// z = a + (b - a)(3u^2 - 2u^3), which makes the half-integer power endpoint behaviour smooth.
// rel_tol is relative to the sphere volume; the default gives machine precision (~1e-15). Spheres
// whose disk stays inside the rectangle use the closed-form slab formula. [m^3]
double sphere_box_volume(const Vec3& c, double R, const Aabb& box, double rel_tol = 1e-14);

// Volume of the sphere (centre height cz, radius R) between the planes z0 < z1, closed form. [m^3]
double sphere_slab_volume(double cz, double R, double z0, double z1);

// Sum over the particles of sphere_box_volume (the particle volume inside the box). [m^3]
double particle_volume_in_box(const State& s, const Aabb& box, double rel_tol = 1e-14);
// 1 - particle_volume_in_box / box volume; nullopt when the box is empty.
std::optional<double> porosity_in_box(const State& s, const Aabb& box);

// ---------------------------------------------------------------------------------------------
// Histograms
// ---------------------------------------------------------------------------------------------

struct Histogram {
  std::vector<double> edges;        // bin edges, counts.size() + 1 of them [unit of the data]
  std::vector<std::size_t> counts;  // values in [edges[k], edges[k+1]); the last bin is closed
  std::size_t underflow = 0;        // values below edges.front()
  std::size_t overflow = 0;         // values above edges.back()

  std::size_t bins() const { return counts.size(); }
  std::size_t total() const;  // in-range values
  std::vector<double> centres() const;
  // counts / (total() * bin width): a probability density [1/unit]; zeros if total() == 0.
  std::vector<double> density() const;
};

// `bins` equal bins over [lo, hi] (lo < hi, bins >= 1).
Histogram histogram(const std::vector<double>& values, double lo, double hi, std::size_t bins);
// `bins` equal bins over [0, max value] (over [0, 1] when every value is 0 or there are none).
Histogram histogram_from_zero(const std::vector<double>& values, std::size_t bins);
// One bin per integer k = 0 .. max value, edges k - 0.5 and k + 0.5 (at least the bin k = 0).
Histogram histogram_integers(const std::vector<int>& values);

// ---------------------------------------------------------------------------------------------
// Coordination
// ---------------------------------------------------------------------------------------------

// Unordered pairs (i < j) with |x_i - x_j| < factor (R_i + R_j).
std::vector<std::pair<std::size_t, std::size_t>> close_pairs(const State& s, double factor);
// Per particle: the number of j with |x_i - x_j| < factor (R_i + R_j) (1.01: the paper's).
std::vector<int> coordination_numbers(const State& s, double factor = 1.01);
// Mean of the entries of `values` selected by `mask` (all if mask is empty); nullopt if none.
std::optional<double> mean_of(const std::vector<int>& values, const std::vector<bool>& mask = {});
std::optional<double> mean_of(const std::vector<double>& values,
                              const std::vector<bool>& mask = {});
// True for the particles whose centre lies in the box (closed).
std::vector<bool> centres_in(const State& s, const Aabb& box);

// ---------------------------------------------------------------------------------------------
// Bed height and porosity
// ---------------------------------------------------------------------------------------------

struct BedHeight {
  double mean = 0;                 // mean over the columns of the highest top z + R [m]
  double max = 0;                  // highest top of all particles [m]
  std::size_t nx = 0, ny = 0;      // columns: nx = max(1, round(lx / cell)), same for y
  std::vector<double> column_top;  // [iy * nx + ix], 0 for a column with no particle [m]
};
// cell: the wanted column width [m] (the columns are lx/nx x ly/ny).
BedHeight bed_height(const State& s, const Box& box, double cell);

// Core box: [w, lx - w] x [w, ly - w] x [f, H - t] for band widths w (side walls), f (floor),
// t (free surface) [m]; may be empty (thin beds: check Aabb::empty()).
Aabb core_box(const Box& box, double bed_height, double band_wall, double band_floor,
              double band_surface);

struct PorosityProfile {
  std::vector<double> z_edges;   // slice boundaries, 0 .. top [m]
  std::vector<double> porosity;  // per slice: 1 - particle volume in slice / (lx ly dz)
};
// Slices of thickness ~dz (top / dz rounded up, equal widths) from z = 0 to `top` in the box
// [0,lx] x [0,ly]; exact sphere-slab volumes.
PorosityProfile porosity_profile(const State& s, const Box& box, double dz, double top);

// ---------------------------------------------------------------------------------------------
// Radial distribution function
// ---------------------------------------------------------------------------------------------

struct Rdf {
  std::vector<double> r_edges;           // [m], bins of equal width from 0 to r_max
  std::vector<double> g;                 // per bin; 0 where the ideal count is 0
  std::vector<std::size_t> pair_counts;  // ordered pairs (i, j != i) in the bin
  std::vector<double> ideal_counts;      // ideal-gas expectation of pair_counts
  double mean_diameter = 0;              // 2 x mean radius of the particles used [m]
  std::size_t particles = 0;             // particles centred in the bed box (the references)
  double number_density = 0;             // particles / bed volume [1/m^3]

  std::vector<double> r_centres() const;  // bin centres [m]
  std::vector<double> r_over_d() const;   // bin centres / mean_diameter [-]
};
// g(r) of the particles centred in `bed`, out to r_max [m] in `bins` bins; shell volumes inside
// the bed computed with sphere_box_volume (rel_tol, default 1e-10 of the shell's sphere volume).
Rdf radial_distribution(const State& s, const Aabb& bed, double r_max, std::size_t bins,
                        double rel_tol = 1e-10);

// ---------------------------------------------------------------------------------------------
// Forces
// ---------------------------------------------------------------------------------------------

// |State::f_i| per particle (net contact force: every force but gravity) [N].
std::vector<double> net_contact_force_magnitudes(const State& s);
// |F_n - F_coh| of the touching (d > 0) contacts; wall contacts (j < 0) only if include_walls [N].
std::vector<double> normal_force_magnitudes(const std::vector<ContactRecord>& contacts,
                                            bool include_walls);
// The load a contact carries, F_n - F_coh (normal law minus SJKR/vdW attraction; compression
// > 0, tension < 0), of the touching (d > 0) contacts; wall contacts (j < 0) only if
// include_walls [N]. At a touching vdW pair F_n is mostly elastic repulsion balancing the
// attraction at h_min, which is why F_n alone is not the load.
std::vector<double> net_normal_forces(const std::vector<ContactRecord>& contacts,
                                      bool include_walls);

// The strong/weak split of the compressive contacts (f > 0): strong ones carry more than the
// mean compressive force <f>.
struct ForceNetworkSplit {
  std::size_t compressive = 0, tensile = 0, strong = 0;  // contacts
  double mean_compressive = 0;                           // <f> over f > 0 [N]
  double strong_fraction_contacts = 0;                   // strong / compressive
  double strong_fraction_load = 0;                       // sum of strong f / sum of all f > 0
};
ForceNetworkSplit force_network_split(const std::vector<double>& net_normal);

// Love-Weber stress of each particle [Pa]: sigma_i = (1/V_i) sum over the contacts c of i of
// (x_c - x_i) (outer) f_c, f_c the whole contact force on i at c (normal law, damping,
// tangential, SJKR, vdW; vdW pairs across a gap included), x_c the point both partners share
// (a pair: x_j + (R_j - d/2) n, the middle of the overlap or gap; a wall: the foot of the
// perpendicular on the wall), V_i the sphere's volume. Not symmetrised. Sign: tension positive,
// so a compressed particle has a negative trace; pressure = -trace / 3 (compression > 0).
struct ParticleStress {
  std::vector<Eigen::Matrix3d> sigma;     // per particle [Pa]
  std::vector<double> pressure;           // -tr(sigma_i) / 3 [Pa]
  std::vector<double> contact_force_sum;  // sum over i's contacts of |F_n - F_coh| [N]
};
ParticleStress particle_stress(const State& s, const std::vector<ContactRecord>& contacts);
// The contact force on i of a record, (F_n - F_coh) n + F_t [N], and the point x_c [m].
Vec3 contact_force_on_i(const ContactRecord& c);
Vec3 contact_point(const State& s, const ContactRecord& c);

// Histogram of f / <f> over [0, x_max] (x_max <= 0: the largest f/<f>); density() is P(f/<f>).
// Empty (no bins) when there are no forces or <f> = 0.
Histogram normalised_histogram(const std::vector<double>& f, std::size_t bins, double x_max = 0);

// ---------------------------------------------------------------------------------------------
// Rattlers, wall loads, fabric, force balance, stress profile
// ---------------------------------------------------------------------------------------------

// A force-bearing contact is a touching one (d > 0; pair or wall) whose |F_n - F_coh| exceeds
// force_fraction x <|f|>, the mean of |F_n - F_coh| over all touching contacts (pairs and walls).
// A rattler has fewer than min_contacts of them. recursive: the rattlers are taken out, their
// contacts no longer count for their partners, and so on until no new one appears (with
// min_contacts 1 nothing changes: a rattler has no force-bearing contact to take away; the
// frictionless d + 1 rule is min_contacts 4, recursive). Walls never leave.
struct RattlerRule {
  double force_fraction = 1e-3;
  int min_contacts = 1;
  bool recursive = false;
};
struct Rattlers {
  std::vector<int> force_bearing;     // per particle; after a removal, with the others and walls
  std::vector<std::uint8_t> rattler;  // per particle: 1 for a rattler
  double threshold = 0;               // force_fraction x <|f|> [N]
  std::size_t count = 0;
  double fraction = 0;  // count / particles (0 without particles)
};
Rattlers find_rattlers(const State& s, const std::vector<ContactRecord>& contacts,
                       const RattlerRule& rule = {});

// The walls as box_walls orders them: x = 0, x = lx, y = 0, y = ly, z = 0 (the floor), z = lz.
inline constexpr std::array<const char*, 6> kWallNames = {"x0", "x1", "y0", "y1", "z0", "z1"};
using WallForces = std::array<Vec3, 6>;
WallForces zero_wall_forces();
// The force of the bed on each wall [N]: minus the sum of its records' forces on their particles
// (contact_force_on_i: touching and vdW across a gap), the very forces the solver applied.
WallForces wall_forces(const std::vector<ContactRecord>& contacts);

// The normal fabric F = <n (outer) n> over a set of contact normals, and its anisotropy
// a = sqrt(3/2 a':a') with a' = (15/2) dev(F): 0 for an isotropic set, 7.5 for all normals
// along one axis, 3.75 for normals spread evenly in a plane.
struct Fabric {
  Eigen::Matrix3d tensor = Eigen::Matrix3d::Zero();  // zero without contacts
  double anisotropy = 0;
  std::size_t contacts = 0;
};
Fabric fabric_of(const std::vector<Vec3>& normals);
// Of the touching (d > 0) pair records (walls excluded).
Fabric pair_fabric(const std::vector<ContactRecord>& contacts);
// Of the geometrically touching pairs (|x_i - x_j| < R_i + R_j), for states without contacts.
Fabric pair_fabric(const State& s);

// At rest every particle's net contact force holds its weight: residual = sum_i |F_i + m_i g|
// [N], weight = sum_i m_i |g| [N], relative = residual / weight (0 when weight is 0).
struct ForceBalance {
  double residual = 0, weight = 0, relative = 0;
};
ForceBalance force_balance(const State& s, const Vec3& gravity);

// The weight of horizontal layers per floor area, as a sigma_zz (g_z x mass / (lx ly), so
// negative under gravity along -z) [Pa]: layer c spans [c h, (c + 1) h], its mass from the exact
// sphere-slab volumes.
struct LayerWeights {
  double h = 0;           // layer thickness [m]
  std::vector<double> w;  // per layer [Pa]
};
LayerWeights layer_weights(const State& s, const Box& box, double g_z, double top,
                           std::size_t layers);
// Janssen's sigma_zz at the layer edges z_k = k h (k = 0 .. layers): the weight of each layer
// above z_k carried down to z_k with the wall loss exp(-lambda depth) of Janssen's equation
// d sigma / d depth = w - lambda sigma, lambda = mu_w K P / A (P = 2 (lx + ly), A = lx ly):
// sigma(z_k) = sum_{c >= k} w_c exp(-lambda (z_c - z_k)) (1 - exp(-lambda h)) / (lambda h),
// exact when the weight is uniform within each layer; lambda = 0 is the hydrostatic weight
// above z_k. For a uniform bed of depth H it is Janssen's (rho g / lambda) (1 - e^-lambda(H-z)).
std::vector<double> janssen_at_edges(const LayerWeights& w, double lambda);
struct JanssenFit {
  double lambda = 0;  // [1/m]
  double rms = 0;     // root-mean-square residual [Pa]
};
// The lambda in [0, lambda_max] that fits Janssen's sigma_zz at the edges `edge` (indices into
// janssen_at_edges) to `sigma` in least squares: a scan of 200 values, then golden-section
// refinement to 1e-10 of lambda_max.
JanssenFit fit_janssen(const LayerWeights& w, const std::vector<std::size_t>& edge,
                       const std::vector<double>& sigma, double lambda_max);

// sigma_zz against height: slices of thickness ~dz from 0 to `top` (equal widths), each the
// mean Love-Weber stress sum_i V_ik sigma_i,zz / (lx ly dz), V_ik the part of particle i's
// volume in slice k (the parts below 0 and above `top` go to the first and last slice), beside
// (with gravity) the hydrostatic line, the weight above the slice centre per floor area as a
// sigma_zz, and Janssen's with lambda fitted over the slices below the bed height `fit_below` that
// hold particles; K = lambda A / (mu_w P) with a wall friction mu_w > 0.
struct StressProfile {
  std::vector<double> z_edges;           // [m]
  std::vector<std::size_t> particles;    // centred in the slice (for information)
  std::vector<double> sigma_zz;          // [Pa], tension positive
  std::vector<double> hydrostatic;       // [Pa]; empty without gravity
  std::vector<double> janssen;           // [Pa], the fitted lambda; empty without gravity
  std::optional<double> janssen_lambda;  // [1/m]
  std::optional<double> janssen_k;       // needs the wall friction
  std::optional<double> janssen_rms;     // [Pa]
  std::size_t fitted_slices = 0;
};
StressProfile stress_profile(const State& s, const ParticleStress& stress, const Box& box,
                             double dz, double top, double fit_below,
                             const std::optional<Vec3>& gravity,
                             const std::optional<double>& wall_friction);

// ---------------------------------------------------------------------------------------------
// Whole analysis of a state
// ---------------------------------------------------------------------------------------------

struct AnalysisOptions {
  double critical_factor = 1.01;  // coordination: |x_i - x_j| < f (R_i + R_j) [paper]
  double column_cell = 2.0;       // bed-height column width [mean diameters]
  double band_wall = 2.0;         // core: band left out at the side walls [mean radii]
  double band_floor = 2.0;        // core: band left out at the floor [mean radii]
  double band_surface = 2.0;      // core: band left out below the free surface H [mean radii]
  double profile_dz = 0.1;        // porosity profile slice thickness [mean diameters]
  double rdf_r_max = 5.0;         // RDF range [mean diameters]
  double rdf_bin = 0.02;          // RDF bin width [mean diameters]
  std::size_t force_bins = 50;    // bins of the force histograms
  double pdf_x_max = 0;           // P(f/<f>) range in f/<f>; <= 0: up to the largest
  bool contact_force_include_walls = false;  // pair normal forces: also the wall contacts
  RattlerRule rattlers;                      // the rattler flags and rattler_fraction
  double stress_profile_dz = 1.0;            // stress profile slice thickness [mean diameters]
  // What a state does not carry; nullopt: unknown, and the results that need it are null.
  // gravity [m/s^2] (set it only when the state's masses are real): force balance, wall loads
  // against the weight, the hydrostatic and Janssen lines. wall_friction: Janssen's K.
  std::optional<Vec3> gravity;
  std::optional<double> wall_friction;
};
// The options with the gravity and wall friction of a run (walls of the particles' material).
AnalysisOptions run_analysis_options(const SolverParams& params, AnalysisOptions base = {});

struct Analysis {
  AnalysisOptions options;
  std::size_t particles = 0;
  double mean_radius = 0;  // [m]
  Box box;
  // porosity
  BedHeight height;
  std::optional<double> porosity_bulk;      // bed box up to height.mean (compare: Tables 2-5)
  std::optional<double> porosity_bulk_max;  // bed box up to height.max (nullopt: height 0)
  Aabb core;                                // core box (may be empty)
  std::optional<double> porosity_core;      // nullopt: core box empty
  PorosityProfile profile;                  // slices up to height.max
  // coordination
  std::vector<int> coordination;  // per particle, factor critical_factor
  Histogram coordination_histogram;
  double coordination_mean = 0;                  // over all particles [paper]
  std::optional<double> coordination_mean_core;  // particles centred in the core box
  double coordination_mean_touching = 0;         // factor 1 (d > 0), over all particles
  std::size_t touching_pairs = 0;                // geometric: particle pairs with d > 0
  std::size_t touching_wall_contacts = 0;        // geometric: particle-wall overlaps d > 0
  // RDF
  Rdf rdf;
  // forces
  bool net_force_known = true;              // false: the state had no force columns
  std::vector<double> net_force;            // |F_i| per particle [N]
  double net_force_mean = 0;                // [N]
  Histogram net_force_histogram;            // [N]
  bool contact_forces_known = false;        // false: no contact data (state CSV)
  std::vector<double> normal_force;         // |F_n - F_coh| per touching contact [N]
  std::optional<double> normal_force_mean;  // [N]
  std::size_t contact_count = 0;            // contacts in normal_force (or geometric count)
  Histogram normal_force_histogram;         // [N]
  std::vector<double> net_normal;           // F_n - F_coh per touching contact, signed [N]
  ForceNetworkSplit network;                // of net_normal
  Histogram normal_force_pdf;               // compressive f/<f>; density() = P(f/<f>)
  ParticleStress stress;                    // per particle (empty without contact data)
  // The bed's mean stress, sum_i V_i sigma_i / (lx ly H) with H the bed height [Pa], and its
  // pressure -tr/3 (with contact data).
  std::optional<Eigen::Matrix3d> stress_mean;
  std::optional<double> pressure_mean;
  StressProfile stress_profile;  // empty without contact data
  // rattlers (with contact data)
  Rattlers rattlers;                                            // options.rattlers
  std::optional<double> coordination_mean_without_rattlers;     // coordination of the others
  std::array<std::optional<double>, 3> rattler_fraction_below;  // rule with 1, 2, 4 contacts
  std::optional<WallForces> wall_force;  // the bed on each wall (with contact data) [N]
  Fabric fabric;                         // of the touching pairs
  std::optional<ForceBalance> balance;   // with gravity
  std::string note;                      // e.g. why pair forces are missing
};

// Everything above. contacts == nullptr: pair forces unknown (counts from geometry instead).
Analysis analyze(const State& s, const std::vector<ContactRecord>* contacts, const Box& box,
                 const AnalysisOptions& options = {});

// The summary.json `analysis` block (SI): porosity {bulk, bulk_max_height, core (null when the
// core is empty), bed_height, bed_height_max, core_box}, coordination {mean, mean_core,
// mean_touching, critical_factor, rattler_fraction, mean_without_rattlers,
// rattler_fraction_below {1, 2, 4}}, net_contact_force {mean_magnitude}, contact_force
// {mean_normal (null without contact data), count, include_walls}, stress {mean_tensor,
// mean_pressure, profile}, walls, fabric, force_balance, rdf/definitions notes.
nlohmann::json to_json(const Analysis& a);
nlohmann::json analysis_json(const State& s, const std::vector<ContactRecord>& contacts,
                             const Box& box, const AnalysisOptions& options = {});

// CSV writers (write_file_atomic; OutputError on failure). Histogram columns:
// <name>_lo,<name>_hi,<name>_centre,count,density.
void write_histogram_csv(const std::filesystem::path& path, const Histogram& h,
                         const std::string& name);
// r_lo_m,r_hi_m,r_m,r_over_d,g,pairs,ideal
void write_rdf_csv(const std::filesystem::path& path, const Rdf& rdf);
// z_lo_m,z_hi_m,z_m,porosity
void write_porosity_profile_csv(const std::filesystem::path& path, const PorosityProfile& p);
// z_lo_m,z_hi_m,z_m,particles,sigma_zz_Pa,hydrostatic_Pa,janssen_Pa (the last two empty
// without gravity)
void write_stress_profile_csv(const std::filesystem::path& path, const StressProfile& p);
// Into `dir` (created): coordination.csv, rdf.csv, porosity_profile.csv,
// net_contact_force.csv, and with contact data contact_force.csv, contact_force_pdf.csv,
// stress_profile.csv.
void write_analysis_csvs(const Analysis& a, const std::filesystem::path& dir);

// `cohpack analyze STATE.csv`: read a state CSV (masses from density [kg/m^3]), box from the
// caller; pair forces unknown (note set); net forces unknown if the CSV has no fx,fy,fz columns.
Analysis analyze_state_csv(const std::filesystem::path& csv, double density, const Box& box,
                           const AnalysisOptions& options = {});

}  // namespace cohpack::analysis
