#pragma once
// The one place where the law pieces are composed into a contact model. A model is a type
// (normal law x SJKR x vdW x rolling) chosen once per run, so the force loops have no per-pair
// branches on the model. Spheres and walls are both partners: only their geometry differs.
#include <variant>

#include "sim/laws.hpp"
#include "sim/scene.hpp"

namespace cohpack {

// Partner j is a sphere.
struct SphereSphere {
  Vec3 n;    // unit normal from j to i
  double r;  // centre distance [m]
  double R_i, R_j;
  double inv_r = 0;  // 1/r when the caller already has it (saves a division), else 0
  double overlap() const { return R_i + R_j - r; }
  double gap() const { return r - R_i - R_j; }
  double lever_j(double d) const { return R_j - 0.5 * d; }
  double cohesion_area() const {
    return inv_r > 0 ? sjkr_area_sphere_sphere_inv(r, inv_r, R_i, R_j)
                     : sjkr_area_sphere_sphere(r, R_i, R_j);
  }
  double vdw(const VdwParams& p) const { return vdw_sphere_sphere(gap(), R_i, R_j, p); }
};

// Partner j is a fixed plane (a wall).
struct SpherePlane {
  Vec3 n;    // unit normal from the wall to the centre
  double h;  // centre-to-plane distance [m]
  double R_i;
  double overlap() const { return R_i - h; }
  double gap() const { return h - R_i; }
  double lever_j(double) const { return 0.0; }
  double cohesion_area() const { return sjkr_area_sphere_plane(R_i, h); }
  double vdw(const VdwParams& p) const { return vdw_sphere_plane(gap(), R_i, p); }
};

// Relative kinematics at the contact (half-step velocities of the integrator).
struct Kinematics {
  Vec3 v_rel;  // v_i - v_j [m/s]
  Vec3 w_i;    // [rad/s]
  Vec3 w_j;    // [rad/s] (zero for a wall)
};

struct ContactResult {
  Vec3 F_i = Vec3::Zero();  // total force on i; j gets -F_i [N]
  Vec3 T_i = Vec3::Zero();  // torque on i [N m]
  Vec3 T_j = Vec3::Zero();  // torque on j [N m]
  Vec3 xi = Vec3::Zero();   // new tangential history (zero when not touching) [m]
  double E_t = 0;           // energy stored in the tangential spring, 1/2 k_t |xi|^2 [J]
  Vec3 F_t = Vec3::Zero();  // tangential force on i [N]
  double F_n = 0;           // normal-law force (elastic + damping), repulsive > 0 [N]
  double F_coh = 0;         // SJKR + vdW attraction magnitude [N]
  double d = 0;             // overlap [m]
  double P_diss = 0;        // power dissipated by damping, sliding and rolling [W]
  double P_coh = 0;         // power of the cohesive forces (SJKR + vdW) on the pair [W]
  bool touching = false;    // d > 0
};

template <class Normal, bool Sjkr, bool Vdw, bool Rolling>
struct ContactModel {
  using normal_law = Normal;
  static constexpr bool sjkr = Sjkr;
  static constexpr bool vdw = Vdw;
  static constexpr bool rolling = Rolling;

  // E_t_in: the spring energy stored by the previous step (for the dissipation account only).
  template <class Geometry>
  static ContactResult evaluate(const Geometry& g, const Kinematics& k, const PairParams& p,
                                const Vec3& xi, double dt, double E_t_in = 0.0) {
    ContactResult out;
    out.d = g.overlap();
    if constexpr (Vdw) out.F_coh = g.vdw(p.vdw);
    if (out.d <= 0.0) {  // apart: at most vdW across the gap, history erased
      out.F_i = -out.F_coh * g.n;
      if constexpr (Vdw) out.P_coh = -out.F_coh * k.v_rel.dot(g.n);
      out.P_diss = E_t_in * (1.0 / dt);  // the spring's energy is lost with its history
      return out;
    }
    out.touching = true;
    const double c_i = g.R_i - 0.5 * out.d;
    const double c_j = g.lever_j(out.d);
    const double v_n = k.v_rel.dot(g.n);
    const Vec3 v_t = k.v_rel - v_n * g.n + g.n.cross(c_i * k.w_i + c_j * k.w_j);

    const NormalForce nf = Normal::evaluate(out.d, v_n, p);
    const TangentialForce tf = tangential_history(xi, v_t, g.n, nf.k_t, nf.g_t, nf.F_n, p.mu, dt);
    if constexpr (Sjkr) out.F_coh += sjkr_force(p.k_coh, g.cohesion_area());

    out.F_n = nf.F_n;
    out.F_t = tf.F_t;
    out.xi = tf.xi;
    out.F_i = (nf.F_n - out.F_coh) * g.n + tf.F_t;
    const Vec3 n_x_Ft = g.n.cross(tf.F_t);
    out.T_i = -c_i * n_x_Ft;
    out.T_j = -c_j * n_x_Ft;
    // Dissipation: normal damping (F_n - F_el) opposes v_n. Tangentially, the work the force does
    // on the bodies that the spring did not store (damping while sticking, friction while
    // sliding, and the spring energy lost when the Hertz k_t or the cap changes).
    out.E_t = 0.5 * nf.k_t * tf.xi.squaredNorm();
    // (1/dt is loop-invariant once inlined: no division per contact.)
    out.P_diss = -(nf.F_n - nf.F_el) * v_n - tf.F_t.dot(v_t) - (out.E_t - E_t_in) * (1.0 / dt);
    out.P_coh = -out.F_coh * v_n;
    if constexpr (Rolling) {
      const Vec3 w_rel = k.w_i - k.w_j;
      const Vec3 T_r = cdt_torque(w_rel, g.n, nf.F_el, p.R_star, p.mu_r);
      out.T_i -= T_r;
      out.T_j += T_r;
      out.P_diss += T_r.dot(w_rel);
    }
    return out;
  }
};

// Every combination, as one variant; picked once per run by make_contact_model.
template <int I>
using ModelAt = ContactModel<std::conditional_t<(I & 8) != 0, HookeNormal, HertzNormal>,
                             (I & 4) != 0, (I & 2) != 0, (I & 1) != 0>;

template <int... I>
std::variant<ModelAt<I>...> model_variant_of(std::integer_sequence<int, I...>);

using AnyContactModel = decltype(model_variant_of(std::make_integer_sequence<int, 16>{}));

AnyContactModel make_contact_model(NormalModel normal, bool sjkr, bool vdw, bool rolling);

}  // namespace cohpack
