#pragma once
// The one place where the law pieces are composed into a contact model. A model is a type
// (normal law x SJKR x vdW x rolling) chosen once per run, so the force loops have no per-pair
// branches on the model. Spheres and walls are both partners: only their geometry differs.
#include <variant>

#include "sim/laws.hpp"
#include "sim/scene.hpp"

namespace cohpack {

// Partner j is a sphere (S = double: one pair; S = Pack: kLanes pairs).
template <class S = double>
struct SphereSphereT {
  using number = S;
  typename Lanes<S>::V n;  // unit normal from j to i
  S r;                     // centre distance [m]
  S R_i, R_j;
  S inv_r;  // 1/r [1/m] (the caller has it: the area needs no division)
  S overlap() const { return R_i + R_j - r; }
  S gap() const { return r - R_i - R_j; }
  S lever_j(S d) const { return R_j - 0.5 * d; }
  S cohesion_area() const { return sjkr_area_sphere_sphere_inv(r, inv_r, R_i, R_j); }
  S vdw(const VdwParams& p) const { return vdw_sphere_sphere(gap(), R_i, R_j, p); }
};
using SphereSphere = SphereSphereT<double>;

// Partner j is a fixed plane (a wall).
template <class S = double>
struct SpherePlaneT {
  using number = S;
  typename Lanes<S>::V n;  // unit normal from the wall to the centre
  S h;                     // centre-to-plane distance [m]
  S R_i;
  S overlap() const { return R_i - h; }
  S gap() const { return h - R_i; }
  S lever_j(S) const { return S{}; }
  S cohesion_area() const { return sjkr_area_sphere_plane(R_i, h); }
  S vdw(const VdwParams& p) const { return vdw_sphere_plane(gap(), R_i, p); }
};
using SpherePlane = SpherePlaneT<double>;

// Relative kinematics at the contact (half-step velocities of the integrator).
template <class S = double>
struct KinematicsT {
  typename Lanes<S>::V v_rel;  // v_i - v_j [m/s]
  typename Lanes<S>::V w_i;    // [rad/s]
  typename Lanes<S>::V w_j;    // [rad/s] (zero for a wall)
};
using Kinematics = KinematicsT<double>;

// What a contact gives: touching() assumes d > 0, evaluate_any takes any d.
template <class S = double>
struct ContactForces {
  using V = typename Lanes<S>::V;
  V F_i;     // total force on i; j gets -F_i [N]
  V T_i;     // torque on i [N m]
  V T_j;     // torque on j [N m]
  V xi;      // new tangential history [m]
  V F_t;     // tangential force on i [N]
  S E_t;     // energy stored in the tangential spring, 1/2 k_t |xi|^2 [J]
  S F_n;     // normal-law force (elastic + damping), repulsive > 0 [N]
  S F_coh;   // SJKR + vdW attraction magnitude [N]
  S d;       // overlap [m]
  S P_diss;  // power dissipated by damping, sliding and rolling [W]
  S P_coh;   // power of the cohesive forces (SJKR + vdW) on the pair [W]
};

// One contact's result (touching or not), as the one-contact loops and the tests see it.
struct ContactResult : ContactForces<double> {
  bool touching = false;  // d > 0
};

template <class Normal, bool Sjkr, bool Vdw, bool Rolling>
struct ContactModel {
  using normal_law = Normal;
  static constexpr bool sjkr = Sjkr;
  static constexpr bool vdw = Vdw;
  static constexpr bool rolling = Rolling;

  // The composition for a touching contact (d > 0), for one pair or kLanes pairs at once.
  // E_t_in: the spring energy stored by the previous step (for the dissipation account only).
  template <class Geometry, class S = typename Geometry::number>
  static ContactForces<S> touching(const Geometry& g, const KinematicsT<S>& k,
                                   const PairParamsT<S>& p, const typename Lanes<S>::V& xi,
                                   double dt, std::type_identity_t<S> E_t_in) {
    using V = typename Lanes<S>::V;
    ContactForces<S> out;
    out.d = g.overlap();
    S F_coh{};
    if constexpr (Vdw) F_coh = g.vdw(p.vdw);
    const S c_i = g.R_i - 0.5 * out.d;
    const S c_j = g.lever_j(out.d);
    const S v_n = dot(k.v_rel, g.n);
    const V v_t = (k.v_rel - v_n * g.n) + cross(g.n, V(c_i * k.w_i + c_j * k.w_j));

    const NormalForceT<S> nf = Normal::evaluate(out.d, v_n, p);
    const TangentialForceT<S> tf =
        tangential_history(xi, v_t, g.n, nf.k_t, nf.g_t, nf.F_n, p.mu, dt);
    if constexpr (Sjkr) F_coh = F_coh + sjkr_force(p.k_coh, g.cohesion_area());

    out.F_coh = F_coh;
    out.F_n = nf.F_n;
    out.F_t = tf.F_t;
    out.xi = tf.xi;
    out.F_i = (nf.F_n - F_coh) * g.n + tf.F_t;
    const V n_x_Ft = cross(g.n, tf.F_t);
    out.T_i = (-c_i) * n_x_Ft;
    out.T_j = (-c_j) * n_x_Ft;
    // Dissipation: normal damping (F_n - F_el) opposes v_n. Tangentially, the work the force does
    // on the bodies that the spring did not store (damping while sticking, friction while
    // sliding, and the spring energy lost when the Hertz k_t or the cap changes).
    out.E_t = 0.5 * nf.k_t * dot(tf.xi, tf.xi);
    // (1/dt is loop-invariant once inlined: no division per contact.)
    out.P_diss = -(nf.F_n - nf.F_el) * v_n - dot(tf.F_t, v_t) - (out.E_t - E_t_in) * (1.0 / dt);
    out.P_coh = -F_coh * v_n;
    if constexpr (Rolling) {
      const V w_rel = k.w_i - k.w_j;
      const V T_r = cdt_torque(w_rel, g.n, nf.F_el, p.R_star, p.mu_r);
      out.T_i = out.T_i - T_r;
      out.T_j = out.T_j + T_r;
      out.P_diss = out.P_diss + dot(T_r, w_rel);
    }
    return out;
  }

  // Any contact within reach, for kLanes pairs at once (or one), by selects: touching() where
  // d > 0; apart, at most vdW across the gap, the history erased and its spring energy lost.
  template <class Geometry, class S = typename Geometry::number>
  static ContactForces<S> evaluate_any(const Geometry& g, const KinematicsT<S>& k,
                                       const PairParamsT<S>& p, const typename Lanes<S>::V& xi,
                                       double dt, std::type_identity_t<S> E_t_in) {
    using V = typename Lanes<S>::V;
    const ContactForces<S> c = touching(g, k, p, xi, dt, E_t_in);
    const auto on = c.d > 0.0;
    const V zero3 = Lanes<S>::zero3();
    const S zero{};
    S F_coh{};
    if constexpr (Vdw) F_coh = g.vdw(p.vdw);
    ContactForces<S> out;
    out.d = c.d;
    out.F_i = choose(on, c.F_i, (-F_coh) * g.n);
    out.T_i = choose(on, c.T_i, zero3);
    out.T_j = choose(on, c.T_j, zero3);
    out.xi = choose(on, c.xi, zero3);
    out.F_t = choose(on, c.F_t, zero3);
    out.E_t = choose(on, c.E_t, zero);
    out.F_n = choose(on, c.F_n, zero);
    out.F_coh = choose(on, c.F_coh, F_coh);
    out.P_diss = choose(on, c.P_diss, E_t_in * (1.0 / dt));
    S P_coh_apart{};  // (+0 without vdW, as evaluate() leaves it)
    if constexpr (Vdw) P_coh_apart = (-F_coh) * dot(k.v_rel, g.n);
    out.P_coh = choose(on, c.P_coh, P_coh_apart);
    return out;
  }

  // One contact, touching or not (apart: at most vdW across the gap, history erased): the
  // composition the lanes use, for one pair.
  template <class Geometry>
  static ContactResult evaluate(const Geometry& g, const Kinematics& k, const PairParams& p,
                                const Vec3& xi, double dt, double E_t_in = 0.0) {
    ContactResult out;
    static_cast<ContactForces<double>&>(out) = evaluate_any(g, k, p, xi, dt, E_t_in);
    out.touching = out.d > 0.0;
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
