#include "sim/laws.hpp"

#include <algorithm>
#include <numbers>

namespace cohpack {

double hooke_stiffness(double R_star, double m_star, double Y_star, double v_ch) {
  return std::pow(16.0 / 15.0 * std::sqrt(R_star) * Y_star, 0.8) *
         std::pow(m_star * v_ch * v_ch, 0.2);
}

double hooke_damping(double m_star, double k_n, double beta) {
  // beta^2 = ln^2 e / (ln^2 e + pi^2), so this is the paper's sqrt(4 m* k_n / (1 + pi^2/ln^2 e)).
  return std::sqrt(4.0 * m_star * k_n * beta * beta);
}

TangentialForce tangential_history(const Vec3& xi_in, const Vec3& v_t, const Vec3& n, double k_t,
                                   double g_t, double F_n, double mu, double dt) {
  TangentialForce out;
  Vec3 xi = xi_in + v_t * dt;
  xi -= xi.dot(n) * n;
  Vec3 F_t = -k_t * xi;
  const double F_max = mu * std::abs(F_n);
  const double F_trial = F_t.norm();
  if (F_trial > F_max) {
    F_t *= F_max / F_trial;
    xi = -F_t / k_t;
    out.sliding = true;
  } else {
    F_t -= g_t * v_t;
  }
  out.F_t = F_t;
  out.xi = xi;
  return out;
}

double sjkr_area_sphere_sphere(double r, double R_i, double R_j) {
  return -std::numbers::pi / 4.0 * (r - R_i - R_j) * (r + R_i - R_j) * (r - R_i + R_j) *
         (r + R_i + R_j) / (r * r);
}

double sjkr_area_sphere_plane(double R, double h) {
  return std::numbers::pi * (R * R - h * h);
}

double vdw_sphere_sphere(double h, double R_i, double R_j, const VdwParams& p) {
  if (h > p.cutoff) return 0.0;
  h = std::max(h, p.h_min);
  const double s = h * h + 2.0 * R_i * h + 2.0 * R_j * h;
  const double t = s + 4.0 * R_i * R_j;
  const double R3 = R_i * R_i * R_i * R_j * R_j * R_j;
  return p.H_a / 6.0 * 64.0 * R3 * (h + R_i + R_j) / (s * s * t * t);
}

double vdw_sphere_plane(double h, double R, const VdwParams& p) {
  if (h > p.cutoff) return 0.0;
  h = std::max(h, p.h_min);
  const double q = h + 2.0 * R;
  return 2.0 * p.H_a * R * R * R / (3.0 * h * h * q * q);
}

Vec3 cdt_torque(const Vec3& w_rel, const Vec3& n, double F_el, double R_star, double mu_r) {
  const double w = w_rel.norm();
  if (w == 0.0) return Vec3::Zero();
  Vec3 T = (mu_r * F_el * R_star / w) * w_rel;
  T -= T.dot(n) * n;
  return T;
}

}  // namespace cohpack
