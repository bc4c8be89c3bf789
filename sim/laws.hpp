#pragma once
// Contact laws (Tayeb et al., Eqs. 5-12, as LIGGGHTS 3.8 implements them; docs/physics.md states
// each with its symbols, units and where cohpack differs on purpose). Each law is a small pure
// function of the contact geometry, the relative kinematics, the pair parameters, the history
// and dt. They are composed in exactly one place: ContactModel::evaluate (contact_model.hpp).
//
// The laws a pair contact uses are templates over the number type S (double, or Pack for a batch
// of contacts in the pair loop, sim/lanes.hpp): one formula, the same operations either way.
//
// Sign conventions: n points from partner j to particle i (from a wall to the centre); the
// overlap d > 0 while touching; v_n = (v_i - v_j) . n is negative while approaching.
#include <cmath>
#include <type_traits>

#include "sim/lanes.hpp"
#include "sim/types.hpp"

namespace cohpack {

struct VdwParams {
  double H_a = 0;        // Hamaker constant [J]
  double h_min = 1e-10;  // minimum surface separation [m]
  double cutoff = 1e-6;  // surface gap beyond which the force is cut to zero [m]
};

// Everything a law needs about one pair; built by make_pair_params from named mixing functions.
// S: double, or Pack (the per-pair fields of kLanes pairs; the run-wide ones stay double).
template <class S = double>
struct PairParamsT {
  S R_star{};         // effective radius [m]
  S m_star{};         // effective mass [kg]
  double Y_star = 0;  // effective Young's modulus [Pa]
  double G_star = 0;  // effective shear modulus [Pa]
  double beta = 0;    // damping ratio from restitution [-] (<= 0)
  double mu = 0;      // sliding friction [-]
  double mu_r = 0;    // rolling friction [-]
  double v_ch = 1;    // Hooke characteristic velocity [m/s]
  double k_coh = 0;   // SJKR cohesion energy density k [J/m^3]
  VdwParams vdw;
  // Derived once per pair by set_pair_constants (they depend on R*, m* only):
  S k_hooke{};  // Hooke k_n [N/m]
  S g_hooke{};  // Hooke g_n [kg/s]
  S c_gn{};     // Hertz g_n / (R* d)^(1/4) = -2 sqrt(5/6) beta sqrt(2 Y* m*)
  S c_gt{};     // Hertz g_t / (R* d)^(1/4) = -2 sqrt(5/6) beta sqrt(8 G* m*)
};
using PairParams = PairParamsT<double>;

// The run-wide fields of base; the per-pair ones (R*, m*, the derived constants) left zero.
template <class S>
PairParamsT<S> run_wide(const PairParams& base) {
  PairParamsT<S> p;
  p.Y_star = base.Y_star;
  p.G_star = base.G_star;
  p.beta = base.beta;
  p.mu = base.mu;
  p.mu_r = base.mu_r;
  p.v_ch = base.v_ch;
  p.k_coh = base.k_coh;
  p.vdw = base.vdw;
  return p;
}

// Result of a normal law: the force and the tangential coefficients it implies.
template <class S = double>
struct NormalForceT {
  S F_n{};   // normal force of the law, elastic + damping [N] (not clipped at zero)
  S F_el{};  // elastic part k_n d [N] (used by CDT rolling)
  S k_t{};   // tangential stiffness [N/m]
  S g_t{};   // tangential damping [kg/s]
};
using NormalForce = NormalForceT<double>;

// ---------------------------------------------------------------------------------------------
// Exemplar law: Hertz normal force ("Modified Gran-Hertz-History", paper Eq. 5)
//
//   S_n = 2 Y* sqrt(R* d)                         normal contact stiffness      [N/m]
//   k_n = 4/3 Y* sqrt(R* d)                       normal spring coefficient     [N/m]
//   g_n = -2 sqrt(5/6) beta sqrt(S_n m*)          normal damping coefficient    [kg/s]
//   F_n = k_n d - g_n v_n                          normal force on i, along n    [N]
//   S_t = 8 G* sqrt(R* d),  k_t = S_t,  g_t = -2 sqrt(5/6) beta sqrt(S_t m*)   (Eq. 6)
//
// with d the overlap [m], v_n the normal relative velocity [m/s], Y*, G* the effective moduli
// [Pa], R* [m], m* [kg] and beta = ln e / sqrt(ln^2 e + pi^2). Coefficients are recomputed every
// step from the current overlap; F_n is not clipped at zero (damping may make it attractive).
// ---------------------------------------------------------------------------------------------
// (Implementation: sqrt(S m*) = sqrt(2 Y* m*) (R* d)^(1/4), the constant part from
// set_pair_constants, so a contact costs two square roots.)
struct HertzNormal {
  template <class S>
  static NormalForceT<S> evaluate(S d, std::type_identity_t<S> v_n, const PairParamsT<S>& p) {
    const S sqrt_Rd = root(p.R_star * d);  // sqrt(R* d) [m]
    const S root4_Rd = root(sqrt_Rd);      // (R* d)^(1/4) [m^(1/2)]
    const S k_n = 4.0 / 3.0 * p.Y_star * sqrt_Rd;
    const S g_n = p.c_gn * root4_Rd;
    NormalForceT<S> out;
    out.F_el = k_n * d;
    out.F_n = out.F_el - g_n * v_n;
    out.k_t = 8.0 * p.G_star * sqrt_Rd;  // S_t
    out.g_t = p.c_gt * root4_Rd;
    return out;
  }
  // Elastic energy stored at overlap d: integral of 4/3 Y* sqrt(R*) d^1.5 = 2/5 k_n d^2 [J].
  static double elastic_energy(double d, const PairParams& p) {
    return 0.4 * (4.0 / 3.0) * p.Y_star * std::sqrt(p.R_star * d) * d * d;
  }
};

// Hooke stiffness k_n = (16/15 sqrt(R*) Y*)^(4/5) (m* v_ch^2)^(1/5) [N/m] (Eq. 5, Hooke).
double hooke_stiffness(double R_star, double m_star, double Y_star, double v_ch);
// Hooke damping g_n = sqrt(4 m* k_n ln^2 e / (ln^2 e + pi^2)) = 2 |beta| sqrt(m* k_n) [kg/s].
double hooke_damping(double m_star, double k_n, double beta);
// Fill the constants derived from R*, m* (Hooke k_n, g_n; Hertz damping prefactors), computed
// once per pair rather than every step.
void set_pair_constants(PairParams& p);

// "Gran-Hooke-History": F_n = k_n d - g_n v_n, k_t = k_n, g_t = g_n (k_n, g_n from
// set_pair_constants).
struct HookeNormal {
  template <class S>
  static NormalForceT<S> evaluate(S d, std::type_identity_t<S> v_n, const PairParamsT<S>& p) {
    NormalForceT<S> out;
    out.F_el = p.k_hooke * d;
    out.F_n = out.F_el - p.g_hooke * v_n;
    out.k_t = p.k_hooke;
    out.g_t = p.g_hooke;
    return out;
  }
  // Elastic energy stored at overlap d: 1/2 k_n d^2 [J].
  static double elastic_energy(double d, const PairParams& p) { return 0.5 * p.k_hooke * d * d; }
};

template <class S = double>
struct TangentialForceT {
  using V = typename Lanes<S>::V;
  V F_t = Lanes<S>::zero3();      // tangential force on i [N]
  V xi = Lanes<S>::zero3();       // updated tangential spring [m]
  decltype(S{} > S{}) sliding{};  // true (all bits set, per lane) while sliding
};
using TangentialForce = TangentialForceT<double>;

// Tangential spring with history and Coulomb limit (Eq. 6): xi += v_t dt, projected on the
// tangent plane; trial F_t = -k_t xi; if k_t|xi| > mu|F_n| it slides (scaled to mu|F_n|, xi
// rewound to -F_t/k_t, no damping), else damping -g_t v_t is added after the test.
template <class S>
inline TangentialForceT<S> tangential_history(const typename Lanes<S>::V& xi_in,
                                              const typename Lanes<S>::V& v_t,
                                              const typename Lanes<S>::V& n, S k_t,
                                              std::type_identity_t<S> g_t,
                                              std::type_identity_t<S> F_n, double mu, double dt) {
  using V = typename Lanes<S>::V;
  TangentialForceT<S> out;
  V xi = xi_in + v_t * dt;
  xi = xi - dot(xi, n) * n;
  const V F_t = (-k_t) * xi;
  const S F_max = mu * magnitude(F_n);
  const S F_trial2 = dot(F_t, F_t);
  out.sliding = F_trial2 > F_max * F_max;
  // Sliding: scaled to the cap; xi = -F_t / k_t is the same scaling of xi (no division by k_t).
  const S scale = F_max / root(F_trial2);
  out.F_t = choose(out.sliding, V(F_t * scale), V(F_t - g_t * v_t));
  out.xi = choose(out.sliding, V(xi * scale), xi);
  return out;
}

// SJKR contact area of two intersecting spheres with centre distance r (Eq. 8) [m^2].
inline double sjkr_area_sphere_sphere(double r, double R_i, double R_j) {
  return -0.25 * 3.14159265358979323846 * (r - R_i - R_j) * (r + R_i - R_j) * (r - R_i + R_j) *
         (r + R_i + R_j) / (r * r);
}
// The same with 1/r known: the division by r^2 becomes a product (same law, other rounding).
template <class S>
inline S sjkr_area_sphere_sphere_inv(S r, std::type_identity_t<S> inv_r,
                                     std::type_identity_t<S> R_i, std::type_identity_t<S> R_j) {
  return -0.25 * 3.14159265358979323846 * (r - R_i - R_j) * (r + R_i - R_j) * (r - R_i + R_j) *
         (r + R_i + R_j) * (inv_r * inv_r);
}
// SJKR contact area of a sphere whose centre is h from a plane: pi (R^2 - h^2) [m^2].
template <class S>
inline S sjkr_area_sphere_plane(S R, std::type_identity_t<S> h) {
  return 3.14159265358979323846 * (R * R - h * h);
}
// SJKR cohesive force magnitude k A (Eq. 7), attractive [N].
template <class S>
inline S sjkr_force(double k, S A) {
  return k * A;
}

// van der Waals attraction between two spheres at surface gap h (Eq. 9), h clamped below at
// h_min, zero beyond the cut-off gap. Magnitude [N] (attractive).
template <class S>
inline S vdw_sphere_sphere(S h, std::type_identity_t<S> R_i, std::type_identity_t<S> R_j,
                           const VdwParams& p) {
  const S zero{};
  const S h_c = choose(h > p.h_min, h, zero + p.h_min);
  const S s = h_c * h_c + 2.0 * R_i * h_c + 2.0 * R_j * h_c;
  const S t = s + 4.0 * R_i * R_j;
  const S R3 = R_i * R_i * R_i * R_j * R_j * R_j;
  const S F = p.H_a / 6.0 * 64.0 * R3 * (h_c + R_i + R_j) / (s * s * t * t);
  return choose(h > p.cutoff, zero, F);
}
// Sphere-plane van der Waals: 2 H_a R^3 / (3 h^2 (h + 2R)^2), same clamp and cut-off [N].
template <class S>
inline S vdw_sphere_plane(S h, std::type_identity_t<S> R, const VdwParams& p) {
  const S zero{};
  const S h_c = choose(h > p.h_min, h, zero + p.h_min);
  const S q = h_c + 2.0 * R;
  const S F = 2.0 * p.H_a * R * R * R / (3.0 * h_c * h_c * q * q);
  return choose(h > p.cutoff, zero, F);
}

// CDT rolling resistance (Eq. 12): T = mu_r F_el R* w_rel/|w_rel| with its component along n
// removed. Returned T is subtracted from i's torque and added to j's [N m].
template <class S>
inline typename Lanes<S>::V cdt_torque(const typename Lanes<S>::V& w_rel,
                                       const typename Lanes<S>::V& n, S F_el,
                                       std::type_identity_t<S> R_star, double mu_r) {
  using V = typename Lanes<S>::V;
  const S w = root(dot(w_rel, w_rel));
  V T = (mu_r * F_el * R_star / w) * w_rel;
  T = T - dot(T, n) * n;
  return choose(w == 0.0, Lanes<S>::zero3(), T);
}

}  // namespace cohpack
