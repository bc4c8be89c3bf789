// Each contact law alone, against numbers computed by hand from the laws' equations (sim/laws.hpp),
// and action = reaction for every composition of the laws in ContactModel.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <utility>

#include "sim/contact_model.hpp"
#include "sim/laws.hpp"
#include "sim/material.hpp"
#include "sim/rng.hpp"
#include "tests/iron.hpp"

using namespace cohpack;

namespace {

constexpr double pi = std::numbers::pi;

// |a - b| <= tol |b|
bool rel_close(double a, double b, double tol) {
  return std::abs(a - b) <= tol * std::abs(b);
}

Vec3 random_unit(Rng& rng) {
  for (;;) {
    const Vec3 v(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
    const double n = v.norm();
    if (n > 0.1 && n < 1.0) return v / n;
  }
}

Vec3 random_vec(Rng& rng, double scale) {
  return scale * Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
}

// Iron pair constants for radii R_i, R_j (R_j <= 0: a wall), e = 0.75.
PairParams iron_pair(double R_i, double R_j) {
  const Material mat = iron();
  PairParams p;
  const double m_i = mat.density * 4.0 / 3.0 * pi * R_i * R_i * R_i;
  if (R_j > 0) {
    const double m_j = mat.density * 4.0 / 3.0 * pi * R_j * R_j * R_j;
    p.R_star = R_i * R_j / (R_i + R_j);
    p.m_star = m_i * m_j / (m_i + m_j);
  } else {
    p.R_star = R_i;
    p.m_star = m_i;
  }
  p.Y_star = 1.091822251337e11;  // 2e11 / (2 (1 - 0.29^2))
  p.G_star = 2.266648533478e10;  // 2e11 / (4 (2 - 0.29)(1 + 0.29))
  p.beta = -0.09119050964042538;
  p.mu = mat.friction;
  p.mu_r = mat.rolling_friction;
  set_pair_constants(p);
  return p;
}

}  // namespace

TEST_CASE("mixing functions and particle constants", "[laws]") {
  const Material fe = iron();
  CHECK(rel_close(effective_youngs_modulus(fe, fe), 1.091822e11, 1e-6));
  CHECK(rel_close(effective_shear_modulus(fe, fe), 2.266649e10, 1e-6));
  CHECK(rel_close(damping_beta(0.75), -0.0911905, 1e-6));
  CHECK(damping_beta(1.0) == 0.0);
  // beta(e) = ln e / sqrt(ln^2 e + pi^2) at another value, written out: ln 0.5 = -0.693147...
  CHECK(rel_close(damping_beta(0.5),
                  -0.69314718055994531 / std::sqrt(0.48045301391820144 + pi * pi), 1e-14));

  // Two different materials: each term of the sum belongs to its own material.
  Material al = fe;
  al.youngs_modulus = 7e10;
  al.poisson_ratio = 0.33;
  const double Y_hand = 1.0 / ((1 - 0.29 * 0.29) / 2e11 + (1 - 0.33 * 0.33) / 7e10);
  const double G_hand =
      1.0 / (2 * (2 - 0.29) * (1 + 0.29) / 2e11 + 2 * (2 - 0.33) * (1 + 0.33) / 7e10);
  CHECK(rel_close(effective_youngs_modulus(fe, al), Y_hand, 1e-14));
  CHECK(rel_close(effective_youngs_modulus(al, fe), Y_hand, 1e-14));
  CHECK(rel_close(effective_shear_modulus(fe, al), G_hand, 1e-14));
  CHECK(rel_close(effective_shear_modulus(al, fe), G_hand, 1e-14));

  CHECK(rel_close(effective_radius(75e-6, 50e-6), 30e-6, 1e-14));
  CHECK(rel_close(effective_radius(75e-6, 75e-6), 37.5e-6, 1e-14));
  CHECK(rel_close(effective_mass(3.0, 6.0), 2.0, 1e-14));
  // m = 7870 * 4/3 pi (75e-6)^3 = 1.390743797836e-8 kg; I = 0.4 m R^2.
  CHECK(rel_close(sphere_mass(7870, 75e-6), 1.3907437978360312e-08, 1e-13));
  CHECK(rel_close(sphere_inertia(2.0, 3.0), 7.2, 1e-14));
}

TEST_CASE("Hertz normal law at a given overlap", "[laws]") {
  // R_i = 75 um, R_j = 50 um iron, d = 0.2 um, v_n = -0.03 m/s (approaching), e = 0.75.
  const double R_i = 75e-6, R_j = 50e-6, d = 2e-7, v_n = -0.03;
  const PairParams p = iron_pair(R_i, R_j);
  const NormalForce nf = HertzNormal::evaluate(d, v_n, p);

  // By hand: R* = 30 um, sqrt(R* d) = sqrt(6e-12) = 2.449489742783178e-6 m.
  const double Rs = 75.0 * 50.0 / 125.0 * 1e-6;
  const double a = std::pow(Rs, 0.5) * std::pow(d, 0.5);
  const double k_n = (4.0 / 3.0) * p.Y_star * a;
  const double S_n = 2.0 * p.Y_star * a;
  const double S_t = 8.0 * p.G_star * a;
  const double g_n = -2.0 * 0.91287092917527685 * p.beta * std::pow(S_n * p.m_star, 0.5);
  const double g_t = -2.0 * 0.91287092917527685 * p.beta * std::pow(S_t * p.m_star, 0.5);
  CHECK(rel_close(nf.F_el, k_n * d, 1e-13));
  CHECK(rel_close(nf.F_n, k_n * d - g_n * v_n, 1e-13));
  CHECK(rel_close(nf.k_t, S_t, 1e-13));
  CHECK(rel_close(nf.g_t, g_t, 1e-13));
  // The same numbers evaluated independently (Python, double precision).
  CHECK(rel_close(nf.F_el / d, 356587.6540791466, 1e-12));                 // k_n [N/m]
  CHECK(rel_close((nf.F_el - nf.F_n) / v_n, 0.006865186403184312, 1e-9));  // g_n [kg/s]
  CHECK(rel_close(nf.k_t, 444170.58665998967, 1e-12));
  CHECK(rel_close(nf.g_t, 0.006256024641449447, 1e-12));
  CHECK(rel_close(nf.F_n, 0.07152348640792486, 1e-12));

  // Separating: damping opposes the motion and may make F_n attractive (not clipped).
  const NormalForce sep = HertzNormal::evaluate(1e-12, 50.0, p);
  CHECK(sep.F_n < 0.0);
  // Elastic (e = 1): beta = 0, no damping.
  PairParams el = p;
  el.beta = damping_beta(1.0);
  set_pair_constants(el);  // the damping prefactors derive from beta
  const NormalForce nf1 = HertzNormal::evaluate(d, v_n, el);
  CHECK(nf1.F_n == nf1.F_el);
  CHECK(nf1.g_t == 0.0);
}

TEST_CASE("Hooke normal law, iron R = 75 um", "[laws]") {
  const double R = 75e-6;
  const PairParams pair = iron_pair(R, R);
  const PairParams wall = iron_pair(R, 0);
  const double k_pair = hooke_stiffness(pair.R_star, pair.m_star, pair.Y_star, 1.0);
  const double k_wall = hooke_stiffness(wall.R_star, wall.m_star, wall.Y_star, 1.0);
  CHECK(rel_close(k_pair, 2.82488e5, 2e-6));
  CHECK(rel_close(k_wall, 4.28172e5, 2e-6));
  CHECK(rel_close(hooke_damping(pair.m_star, k_pair, pair.beta), 8.0833e-3, 2e-6));

  // LIGGGHTS' form, written out: 16/15 sqrt(R*) Y* (15 m* v^2 / (16 sqrt(R*) Y*))^(1/5).
  for (double v_ch : {1.0, 0.3, 2.0}) {
    const double c = 16.0 / 15.0 * std::sqrt(pair.R_star) * pair.Y_star;
    const double k_hand = c * std::pow(pair.m_star * v_ch * v_ch / c, 0.2);
    CHECK(rel_close(hooke_stiffness(pair.R_star, pair.m_star, pair.Y_star, v_ch), k_hand, 1e-13));
  }
  // g_n = sqrt(4 m* k_n ln^2 e / (ln^2 e + pi^2)), ln 0.75 = -0.2876820724517809.
  const double l2 = 0.2876820724517809 * 0.2876820724517809;
  const double g_hand = std::sqrt(4.0 * pair.m_star * k_pair * l2 / (l2 + pi * pi));
  CHECK(rel_close(hooke_damping(pair.m_star, k_pair, pair.beta), g_hand, 1e-13));

  // The law: F_n = k_n d - g_n v_n, k_t = k_n, g_t = g_n, independent of d in the coefficients.
  PairParams p = pair;
  p.v_ch = 1.0;
  for (double d : {1e-9, 3e-7}) {
    const double v_n = 0.07;
    const NormalForce nf = HookeNormal::evaluate(d, v_n, p);
    CHECK(rel_close(nf.F_el, 2.8248830059691047e5 * d, 1e-12));
    CHECK(rel_close(nf.F_n, 2.8248830059691047e5 * d - 8.083295203787718e-3 * v_n, 1e-11));
    CHECK(rel_close(nf.k_t, 2.8248830059691047e5, 1e-12));
    CHECK(rel_close(nf.g_t, 8.083295203787718e-3, 1e-11));
  }
}

TEST_CASE("SJKR area against sphere-sphere and sphere-plane geometry", "[laws]") {
  Rng rng(7);
  // The circle where two spheres intersect: its plane is a_i = (r^2 + R_i^2 - R_j^2)/(2r) from
  // centre i, its radius^2 = R_i^2 - a_i^2; the area is pi radius^2.
  for (int k = 0; k < 200; ++k) {
    const double R_i = rng.uniform(20e-6, 120e-6), R_j = rng.uniform(20e-6, 120e-6);
    const double d = std::min(R_i, R_j) * std::pow(10.0, rng.uniform(-4, -0.5));
    const double r = R_i + R_j - d;
    const double a_i = (r * r + R_i * R_i - R_j * R_j) / (2 * r);
    const double A_geom = pi * (R_i * R_i - a_i * a_i);
    INFO("R_i " << R_i << " R_j " << R_j << " d " << d);
    CHECK(rel_close(sjkr_area_sphere_sphere(r, R_i, R_j), A_geom, 1e-8));
    // Symmetric in i and j.
    CHECK(rel_close(sjkr_area_sphere_sphere(r, R_j, R_i), A_geom, 1e-8));
  }
  // Small overlap: A -> 2 pi R* d; for equal spheres A = pi (R d - d^2/4) exactly.
  const double R = 75e-6;
  for (double d : {1e-6, 1e-8, 1e-10}) {
    const double A = sjkr_area_sphere_sphere(2 * R - d, R, R);
    CHECK(rel_close(A, pi * (R * d - d * d / 4), 1e-6));
    CHECK(std::abs(A / (2 * pi * (R / 2) * d) - 1.0) <= d / R);
  }
  {
    const double R_i = 75e-6, R_j = 40e-6, Rs = R_i * R_j / (R_i + R_j);
    double previous = 1.0;
    for (double d : {1e-6, 1e-7, 1e-8, 1e-9}) {
      const double err =
          std::abs(sjkr_area_sphere_sphere(R_i + R_j - d, R_i, R_j) / (2 * pi * Rs * d) - 1.0);
      CHECK(err < previous);
      CHECK(err <= d / R_j);
      previous = err;
    }
  }
  // Goes to zero as the overlap closes.
  CHECK(std::abs(sjkr_area_sphere_sphere(2 * R, R, R)) <= 1e-25);

  // Sphere-plane: pi (R^2 - h^2), the limit of a sphere against a huge sphere at the same gap.
  for (double h : {74e-6, 70e-6, 50e-6}) {
    const double A_plane = sjkr_area_sphere_plane(R, h);
    CHECK(rel_close(A_plane, pi * (R - h) * (R + h), 1e-12));
    const double R_big = 1e7 * R;
    const double A_big = sjkr_area_sphere_sphere(h + R_big, R, R_big);
    CHECK(rel_close(A_plane, A_big, 1e-5));
  }
  const double d = 1e-9;
  CHECK(rel_close(sjkr_area_sphere_plane(R, R - d), 2 * pi * R * d, 1e-4));
  // SJKR between equal spheres at a small overlap d: the lens has radius^2 = R d - d^2 / 4, so the
  // force is k pi R d to first order in d / R.
  for (const double dd : {1e-10, 1e-9, 1e-8}) {
    const double F = sjkr_force(0.28, sjkr_area_sphere_sphere(2 * R - dd, R, R));
    CHECK(rel_close(F, 0.28 * pi * R * dd, 2 * dd / R));
  }
}

TEST_CASE("van der Waals sphere-sphere (Eq. 9) and sphere-plane", "[laws]") {
  const double H_a = 21.1e-20;
  VdwParams p;
  p.H_a = H_a;
  p.h_min = 1e-16;  // effectively unclamped for the limit checks
  p.cutoff = 1e-6;

  // Eq. 9 written out, at a non-small gap.
  const auto eq9 = [H_a](double h, double Ri, double Rj) {
    const double s = h * h + 2 * Ri * h + 2 * Rj * h;
    return H_a / 6 * 64 * std::pow(Ri * Rj, 3) * (h + Ri + Rj) / std::pow(s * (s + 4 * Ri * Rj), 2);
  };
  const double R_i = 75e-6, R_j = 50e-6, Rs = 30e-6;
  CHECK(rel_close(vdw_sphere_sphere(5e-7, R_i, R_j, p), eq9(5e-7, R_i, R_j), 1e-12));

  // Small-h limit: H_a R* / (6 h^2), the ratio -> 1 with an error O(h / R).
  double previous = 1.0;
  for (double h : {1e-7, 1e-8, 1e-9, 1e-10, 1e-11}) {
    const double ratio = vdw_sphere_sphere(h, R_i, R_j, p) / (H_a * Rs / (6 * h * h));
    const double err = std::abs(ratio - 1.0);
    INFO("h " << h << " ratio " << ratio);
    CHECK(err < previous);
    CHECK(err <= 2 * h / Rs);
    previous = err;
  }
  CHECK(previous < 1e-6);

  // Clamp at h_min: closer gaps and overlaps see the force at h_min.
  VdwParams q = p;
  q.h_min = 1e-10;
  const double F_min = vdw_sphere_sphere(1e-10, 75e-6, 75e-6, q);
  CHECK(rel_close(F_min, H_a * 37.5e-6 / (6 * 1e-20), 1e-5));  // ~1.32e-4 N (doc: 1.3e-4 N)
  CHECK(vdw_sphere_sphere(0.5e-10, 75e-6, 75e-6, q) == F_min);
  CHECK(vdw_sphere_sphere(0.0, 75e-6, 75e-6, q) == F_min);
  CHECK(vdw_sphere_sphere(-3e-7, 75e-6, 75e-6, q) == F_min);
  CHECK(vdw_sphere_sphere(2e-10, 75e-6, 75e-6, q) < F_min);

  // Cut-off: zero beyond the cut-off gap, the full Eq. 9 value just inside.
  CHECK(vdw_sphere_sphere(1.000001e-6, R_i, R_j, q) == 0.0);
  CHECK(vdw_sphere_sphere(5e-6, R_i, R_j, q) == 0.0);
  CHECK(rel_close(vdw_sphere_sphere(0.999999e-6, R_i, R_j, q), eq9(0.999999e-6, R_i, R_j), 1e-12));

  // Sphere-plane: 2 H_a R^3 / (3 h^2 (h + 2R)^2); the limit of Eq. 9 as R_j -> infinity, and
  // H_a R / (6 h^2) as h -> 0.
  const double R = 75e-6;
  for (double h : {7.5e-7, 1e-7, 1e-8}) {
    const double F = vdw_sphere_plane(h, R, p);
    CHECK(rel_close(F, 2 * H_a * R * R * R / (3 * h * h * (h + 2 * R) * (h + 2 * R)), 1e-12));
    CHECK(rel_close(F, eq9(h, R, 1e6 * R), 1e-5));
  }
  previous = 1.0;
  for (double h : {1e-8, 1e-9, 1e-10, 1e-11}) {
    const double err = std::abs(vdw_sphere_plane(h, R, p) / (H_a * R / (6 * h * h)) - 1.0);
    CHECK(err < previous);
    CHECK(err <= 2 * h / R);
    previous = err;
  }
  CHECK(vdw_sphere_plane(0.5e-10, R, q) == vdw_sphere_plane(1e-10, R, q));
  CHECK(vdw_sphere_plane(-1e-8, R, q) == vdw_sphere_plane(1e-10, R, q));
  CHECK(vdw_sphere_plane(1.000001e-6, R, q) == 0.0);
  CHECK(vdw_sphere_plane(0.999999e-6, R, q) > 0.0);
}

TEST_CASE("tangential spring with history and Coulomb limit", "[laws]") {
  const Vec3 n(0, 0, 1);
  const double k_t = 4e5, g_t = 6e-3, mu = 0.42, dt = 1e-8;

  SECTION("sticking: spring plus damping, history projected without rescaling") {
    const Vec3 xi0(1e-10, -2e-10, 3e-10);  // has a normal component (0.3 nm) to be removed
    const Vec3 v_t(0.01, 0.02, 0.0);
    const double F_n = 1.0;  // limit 0.42 N >> k_t |xi| ~ 1e-4 N
    const TangentialForce tf = tangential_history(xi0, v_t, n, k_t, g_t, F_n, mu, dt);
    const Vec3 xi_hand(1e-10 + 0.01 * dt, -2e-10 + 0.02 * dt, 0.0);
    CHECK(!tf.sliding);
    CHECK((tf.xi - xi_hand).norm() <= 1e-12 * xi_hand.norm());
    const Vec3 F_hand = -k_t * xi_hand - g_t * v_t;
    CHECK((tf.F_t - F_hand).norm() <= 1e-12 * F_hand.norm());
    // The damping is really there: it is not the bare spring force.
    CHECK((tf.F_t + k_t * xi_hand).norm() > 0.5 * g_t * v_t.norm());
  }

  SECTION("sliding: capped at mu |F_n|, history rewound, no damping") {
    const Vec3 xi0(3e-6, 4e-6, 0.0);  // k_t |xi| = 2 N
    const Vec3 v_t(0.05, -0.01, 0.0);
    for (double F_n : {1.5, -1.5}) {  // |F_n| is used, so an attractive F_n caps the same way
      const TangentialForce tf = tangential_history(xi0, v_t, n, k_t, g_t, F_n, mu, dt);
      const TangentialForce tf0 = tangential_history(xi0, v_t, n, k_t, 0.0, F_n, mu, dt);
      const Vec3 xi_trial = xi0 + v_t * dt;
      CHECK(tf.sliding);
      CHECK(rel_close(tf.F_t.norm(), mu * 1.5, 1e-13));
      CHECK(rel_close(k_t * tf.xi.norm(), mu * 1.5, 1e-13));
      CHECK((tf.xi + tf.F_t / k_t).norm() <= 1e-13 * tf.xi.norm());
      // Along the trial spring, opposing it.
      CHECK(rel_close(tf.F_t.dot(-xi_trial.normalized()), tf.F_t.norm(), 1e-13));
      CHECK(tf.F_t == tf0.F_t);  // no damping while sliding
      CHECK(std::abs(tf.F_t.dot(n)) <= 1e-15 * tf.F_t.norm());
    }
  }

  SECTION("frictionless: no tangential force") {
    const TangentialForce tf =
        tangential_history(Vec3(1e-9, 0, 0), Vec3(0.1, 0, 0), n, k_t, 0.0, 2.0, 0.0, dt);
    CHECK(tf.F_t.norm() == 0.0);
    CHECK(tf.xi.norm() == 0.0);
  }
}

TEST_CASE("CDT rolling torque", "[laws]") {
  const Vec3 n = Vec3(1, 2, -2) / 3.0;
  const double F_el = 0.3, R_star = 37.5e-6, mu_r = 0.05;
  const double T0 = mu_r * F_el * R_star;

  // w_rel perpendicular to n: |T| = mu_r F_el R*, along w_rel.
  const Vec3 w_perp = Vec3(2, -1, 0) * 1e3;  // n . w = 0
  const Vec3 T = cdt_torque(w_perp, n, F_el, R_star, mu_r);
  CHECK(rel_close(T.norm(), T0, 1e-13));
  CHECK(rel_close(T.dot(w_perp.normalized()), T0, 1e-13));
  // Same magnitude whatever the spin rate (a constant torque).
  CHECK(rel_close(cdt_torque(1e-6 * w_perp, n, F_el, R_star, mu_r).norm(), T0, 1e-13));

  // General w_rel: the component along n is removed, without renormalising.
  const Vec3 w = Vec3(300, -50, 120);
  const Vec3 Tg = cdt_torque(w, n, F_el, R_star, mu_r);
  const Vec3 w_hat = w.normalized();
  const Vec3 T_hand = T0 * (w_hat - w_hat.dot(n) * n);
  CHECK(std::abs(Tg.dot(n)) <= 1e-14 * T0);
  CHECK((Tg - T_hand).norm() <= 1e-13 * T0);
  CHECK(Tg.norm() < T0);

  CHECK(cdt_torque(Vec3::Zero(), n, F_el, R_star, mu_r) == Vec3::Zero());
}

namespace {

// One random pair contact, evaluated from i's side and from j's side.
template <class Model>
void check_action_reaction(Rng& rng, int trials) {
  for (int k = 0; k < trials; ++k) {
    const double R_i = rng.uniform(30e-6, 120e-6), R_j = rng.uniform(30e-6, 120e-6);
    PairParams p = iron_pair(R_i, R_j);
    p.mu_r = 0.05;  // large enough to stand out of the round-off
    p.k_coh = 3e5;  // J/m^3, SJKR comparable to the elastic force
    p.vdw.H_a = 21.1e-20;
    p.vdw.h_min = 1e-10;
    p.vdw.cutoff = 1e-6;
    p.v_ch = 1.0;
    const Vec3 n = random_unit(rng);
    const double d = std::min(R_i, R_j) * std::pow(10.0, rng.uniform(-5, -2));
    const double r = R_i + R_j - d;
    const Vec3 v_rel = random_vec(rng, 0.1);
    const Vec3 w_i = random_vec(rng, 2e3), w_j = random_vec(rng, 2e3);
    Vec3 xi = random_vec(rng, rng.uniform() < 0.5 ? 1e-9 : 1e-6);  // sticking or sliding
    xi -= xi.dot(n) * n;
    const double dt = 1e-8;

    const ContactResult a = Model::evaluate(SphereSphere{n, r, R_i, R_j, 1.0 / r},
                                            Kinematics{v_rel, w_i, w_j}, p, xi, dt);
    const ContactResult b = Model::evaluate(SphereSphere{-n, r, R_j, R_i, 1.0 / r},
                                            Kinematics{-v_rel, w_j, w_i}, p, -xi, dt);
    REQUIRE(a.touching);
    REQUIRE(b.touching);
    const double F = a.F_i.norm();
    INFO("R_i " << R_i << " R_j " << R_j << " d " << d);
    // The force on j is -F_i, whichever side evaluates; the torques swap; the history flips.
    CHECK((b.F_i + a.F_i).norm() <= 1e-12 * F);
    CHECK((b.T_i - a.T_j).norm() <= 1e-12 * (a.T_i.norm() + a.T_j.norm()));
    CHECK((b.T_j - a.T_i).norm() <= 1e-12 * (a.T_i.norm() + a.T_j.norm()));
    CHECK((b.xi + a.xi).norm() <= 1e-12 * a.xi.norm());
    CHECK(rel_close(b.F_n, a.F_n, 1e-12));

    // Angular momentum about a fixed point is conserved: T_i + T_j + x_i x F_i + x_j x (-F_i)
    // = T_i + T_j + (x_i - x_j) x F_i = 0 (the rolling torques cancel as -T and +T).
    const Vec3 L_dot = a.T_i + a.T_j + (r * n).cross(a.F_i);
    CHECK(L_dot.norm() <= 1e-12 * (r * F + a.T_i.norm() + a.T_j.norm()));

    // The composition: F_i = (F_n - F_coh) n + F_t, F_coh = SJKR + vdW at contact.
    double F_coh = 0;
    if constexpr (Model::sjkr) F_coh += p.k_coh * sjkr_area_sphere_sphere(r, R_i, R_j);
    if constexpr (Model::vdw) F_coh += vdw_sphere_sphere(-d, R_i, R_j, p.vdw);
    if (F_coh == 0.0) {
      CHECK(a.F_coh == 0.0);
    } else {
      CHECK(rel_close(a.F_coh, F_coh, 1e-13));
    }
    CHECK(std::abs(a.F_i.dot(n) - (a.F_n - a.F_coh)) <=
          1e-12 * (std::abs(a.F_n) + a.F_coh + a.F_t.norm()));
    CHECK((a.F_i - a.F_i.dot(n) * n - a.F_t).norm() <= 1e-12 * F);
    // Coulomb, after the test: the spring never exceeds mu |F_n|.
    const double k_t = Model::normal_law::evaluate(a.d, v_rel.dot(n), p).k_t;
    CHECK(k_t * a.xi.norm() <= p.mu * std::abs(a.F_n) * (1 + 1e-12));
  }
}

template <int... I>
void check_all_models(std::integer_sequence<int, I...>) {
  Rng rng(2024);
  (check_action_reaction<ModelAt<I>>(rng, 50), ...);
}

}  // namespace

TEST_CASE("action = reaction for every composition of the laws", "[laws]") {
  check_all_models(std::make_integer_sequence<int, 16>{});
}

TEST_CASE("contact model composition details", "[laws]") {
  using HertzAll = ContactModel<HertzNormal, true, true, true>;
  using HertzNoRoll = ContactModel<HertzNormal, true, true, false>;
  const double R_i = 75e-6, R_j = 60e-6;
  PairParams p = iron_pair(R_i, R_j);
  p.mu_r = 0.05;
  p.k_coh = 3e5;
  p.vdw.H_a = 21.1e-20;
  const Vec3 n(0, 0, 1);

  SECTION("apart within the vdW cut-off: only vdW, no history") {
    const double r = R_i + R_j + 3e-7;
    const ContactResult c = HertzAll::evaluate(
        SphereSphere{n, r, R_i, R_j, 1.0 / r},
        Kinematics{Vec3(0.1, 0, -0.1), Vec3(0, 100, 0), Vec3::Zero()}, p, Vec3(1e-9, 0, 0), 1e-8);
    CHECK(!c.touching);
    CHECK(c.xi == Vec3::Zero());
    CHECK(c.T_i == Vec3::Zero());
    CHECK(c.T_j == Vec3::Zero());
    const double F_v = vdw_sphere_sphere(r - R_i - R_j, R_i, R_j, p.vdw);
    CHECK(F_v > 0);
    CHECK((c.F_i - (-F_v * n)).norm() <= 1e-14 * F_v);
  }

  SECTION("rolling torque: elastic normal force only, -T on i and +T on j") {
    const double d = 1e-7;
    const Vec3 w_i(0, 500, 0), w_j(-100, 0, 0);
    const Kinematics kin{Vec3(0, 0, -0.5), w_i, w_j};  // damping makes F_n != F_el
    const SphereSphere g{n, R_i + R_j - d, R_i, R_j, 1.0 / (R_i + R_j - d)};
    const ContactResult with = HertzAll::evaluate(g, kin, p, Vec3::Zero(), 1e-8);
    const ContactResult without = HertzNoRoll::evaluate(g, kin, p, Vec3::Zero(), 1e-8);
    const double Rs = R_i * R_j / (R_i + R_j);
    const double F_el = 4.0 / 3.0 * p.Y_star * std::sqrt(Rs) * std::pow(g.overlap(), 1.5);
    const Vec3 w_rel = w_i - w_j;  // perpendicular to n here
    const Vec3 T_hand = p.mu_r * F_el * Rs * w_rel.normalized();
    CHECK(with.F_n > 1.05 * F_el);  // the approach damping is sizeable ...
    CHECK(((without.T_i - with.T_i) - T_hand).norm() <= 1e-12 * T_hand.norm());  // ... unused
    CHECK(((with.T_j - without.T_j) - T_hand).norm() <= 1e-12 * T_hand.norm());
    CHECK((with.T_i - without.T_i).dot(w_rel) < 0);  // opposes the relative spin
  }

  SECTION("wall contact: lever arm R - d/2, SJKR with the sphere-plane area") {
    const PairParams pw = iron_pair(R_i, 0);
    PairParams q = pw;
    q.k_coh = 3e5;
    const double h = R_i - 1e-7, d = R_i - h;
    const Vec3 w(0, 200, 0);
    using HookeSjkr = ContactModel<HookeNormal, true, false, false>;
    const ContactResult c = HookeSjkr::evaluate(
        SpherePlane{n, h, R_i}, Kinematics{Vec3::Zero(), w, Vec3::Zero()}, q, Vec3::Zero(), 1e-8);
    // v_t = n x (c_i w), c_i = R - d/2: the contact point moves along -x for w along +y.
    const double c_i = R_i - 0.5 * d;
    const Vec3 v_t = n.cross(c_i * w);
    CHECK(v_t.x() < 0);
    const double k_n = hooke_stiffness(R_i, q.m_star, q.Y_star, 1.0);
    const double g_n = hooke_damping(q.m_star, k_n, q.beta);
    const Vec3 F_t = -k_n * (v_t * 1e-8) - g_n * v_t;  // sticking: k_t = k_n, g_t = g_n
    CHECK((c.F_t - F_t).norm() <= 1e-12 * F_t.norm());
    CHECK(rel_close(c.F_coh, 3e5 * pi * (R_i * R_i - h * h), 1e-12));
    CHECK(rel_close(c.F_i.z(), k_n * d - 3e5 * pi * (R_i * R_i - h * h), 1e-12));
    CHECK((c.T_i - (-c_i * n.cross(F_t))).norm() <= 1e-12 * c_i * F_t.norm());
  }
}
