#pragma once
// Contact laws (shared/physics/contact-models.md; paper Eqs. 5-12). Each law is a small pure
// function of the contact geometry, the relative kinematics, the pair parameters, the history
// and dt. They are composed in exactly one place: ContactModel::evaluate (contact_model.hpp).
//
// Sign conventions: n points from partner j to particle i (from a wall to the centre); the
// overlap d > 0 while touching; v_n = (v_i - v_j) . n is negative while approaching.
#include <cmath>

#include "sim/types.hpp"

namespace cohpack {

struct VdwParams {
  double H_a = 0;        // Hamaker constant [J]
  double h_min = 1e-10;  // minimum surface separation [m]
  double cutoff = 1e-6;  // surface gap beyond which the force is cut to zero [m]
};

// Everything a law needs about one pair; built by make_pair_params from named mixing functions.
struct PairParams {
  double R_star = 0;  // effective radius [m]
  double m_star = 0;  // effective mass [kg]
  double Y_star = 0;  // effective Young's modulus [Pa]
  double G_star = 0;  // effective shear modulus [Pa]
  double beta = 0;    // damping ratio from restitution [-] (<= 0)
  double mu = 0;      // sliding friction [-]
  double mu_r = 0;    // rolling friction [-]
  double v_ch = 1;    // Hooke characteristic velocity [m/s]
  double k_coh = 0;   // SJKR cohesion energy density k [J/m^3]
  VdwParams vdw;
  // Derived once per pair by set_pair_constants (they depend on R*, m* only):
  double k_hooke = 0;  // Hooke k_n [N/m]
  double g_hooke = 0;  // Hooke g_n [kg/s]
  double c_gn = 0;     // Hertz g_n / (R* d)^(1/4) = -2 sqrt(5/6) beta sqrt(2 Y* m*)
  double c_gt = 0;     // Hertz g_t / (R* d)^(1/4) = -2 sqrt(5/6) beta sqrt(8 G* m*)
};

// Result of a normal law: the force and the tangential coefficients it implies.
struct NormalForce {
  double F_n = 0;   // normal force of the law, elastic + damping [N] (not clipped at zero)
  double F_el = 0;  // elastic part k_n d [N] (used by CDT rolling)
  double k_t = 0;   // tangential stiffness [N/m]
  double g_t = 0;   // tangential damping [kg/s]
};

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
  static NormalForce evaluate(double d, double v_n, const PairParams& p) {
    const double sqrt_Rd = std::sqrt(p.R_star * d);  // sqrt(R* d) [m]
    const double root4_Rd = std::sqrt(sqrt_Rd);      // (R* d)^(1/4) [m^(1/2)]
    const double k_n = 4.0 / 3.0 * p.Y_star * sqrt_Rd;
    const double g_n = p.c_gn * root4_Rd;
    NormalForce out;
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
  static NormalForce evaluate(double d, double v_n, const PairParams& p) {
    NormalForce out;
    out.F_el = p.k_hooke * d;
    out.F_n = out.F_el - p.g_hooke * v_n;
    out.k_t = p.k_hooke;
    out.g_t = p.g_hooke;
    return out;
  }
  // Elastic energy stored at overlap d: 1/2 k_n d^2 [J].
  static double elastic_energy(double d, const PairParams& p) { return 0.5 * p.k_hooke * d * d; }
};

struct TangentialForce {
  Vec3 F_t = Vec3::Zero();  // tangential force on i [N]
  Vec3 xi = Vec3::Zero();   // updated tangential spring [m]
  bool sliding = false;
};

// Tangential spring with history and Coulomb limit (Eq. 6): xi += v_t dt, projected on the
// tangent plane; trial F_t = -k_t xi; if k_t|xi| > mu|F_n| it slides (scaled to mu|F_n|, xi
// rewound to -F_t/k_t, no damping), else damping -g_t v_t is added after the test.
inline TangentialForce tangential_history(const Vec3& xi_in, const Vec3& v_t, const Vec3& n,
                                          double k_t, double g_t, double F_n, double mu,
                                          double dt) {
  TangentialForce out;
  Vec3 xi = xi_in + v_t * dt;
  xi -= xi.dot(n) * n;
  Vec3 F_t = -k_t * xi;
  const double F_max = mu * std::abs(F_n);
  const double F_trial2 = F_t.squaredNorm();
  if (F_trial2 > F_max * F_max) {
    // Scaled to the cap; xi = -F_t / k_t is the same scaling of xi (no division by k_t).
    const double scale = F_max / std::sqrt(F_trial2);
    F_t *= scale;
    xi *= scale;
    out.sliding = true;
  } else {
    F_t -= g_t * v_t;
  }
  out.F_t = F_t;
  out.xi = xi;
  return out;
}

// SJKR contact area of two intersecting spheres with centre distance r (Eq. 8) [m^2].
inline double sjkr_area_sphere_sphere(double r, double R_i, double R_j) {
  return -0.25 * 3.14159265358979323846 * (r - R_i - R_j) * (r + R_i - R_j) * (r - R_i + R_j) *
         (r + R_i + R_j) / (r * r);
}
// The same with 1/r known: the division by r^2 becomes a product (same law, other rounding).
inline double sjkr_area_sphere_sphere_inv(double r, double inv_r, double R_i, double R_j) {
  return -0.25 * 3.14159265358979323846 * (r - R_i - R_j) * (r + R_i - R_j) * (r - R_i + R_j) *
         (r + R_i + R_j) * (inv_r * inv_r);
}
// SJKR contact area of a sphere whose centre is h from a plane: pi (R^2 - h^2) [m^2].
inline double sjkr_area_sphere_plane(double R, double h) {
  return 3.14159265358979323846 * (R * R - h * h);
}
// SJKR cohesive force magnitude k A (Eq. 7), attractive [N].
inline double sjkr_force(double k, double A) {
  return k * A;
}

// van der Waals attraction between two spheres at surface gap h (Eq. 9), h clamped below at
// h_min, zero beyond the cut-off gap. Magnitude [N] (attractive).
inline double vdw_sphere_sphere(double h, double R_i, double R_j, const VdwParams& p) {
  if (h > p.cutoff) return 0.0;
  h = h > p.h_min ? h : p.h_min;
  const double s = h * h + 2.0 * R_i * h + 2.0 * R_j * h;
  const double t = s + 4.0 * R_i * R_j;
  const double R3 = R_i * R_i * R_i * R_j * R_j * R_j;
  return p.H_a / 6.0 * 64.0 * R3 * (h + R_i + R_j) / (s * s * t * t);
}
// Sphere-plane van der Waals: 2 H_a R^3 / (3 h^2 (h + 2R)^2), same clamp and cut-off [N].
inline double vdw_sphere_plane(double h, double R, const VdwParams& p) {
  if (h > p.cutoff) return 0.0;
  h = h > p.h_min ? h : p.h_min;
  const double q = h + 2.0 * R;
  return 2.0 * p.H_a * R * R * R / (3.0 * h * h * q * q);
}

// CDT rolling resistance (Eq. 12): T = mu_r F_el R* w_rel/|w_rel| with its component along n
// removed. Returned T is subtracted from i's torque and added to j's [N m].
inline Vec3 cdt_torque(const Vec3& w_rel, const Vec3& n, double F_el, double R_star, double mu_r) {
  const double w = w_rel.norm();
  if (w == 0.0) return Vec3::Zero();
  Vec3 T = (mu_r * F_el * R_star / w) * w_rel;
  T -= T.dot(n) * n;
  return T;
}

}  // namespace cohpack
