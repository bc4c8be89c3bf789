// Two-body and sphere-wall problems through cohpack::System, against closed-form results.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <numbers>

#include "sim/material.hpp"
#include "sim/system.hpp"

using namespace cohpack;

namespace {

constexpr double pi = std::numbers::pi;
constexpr double R75 = 75e-6;
constexpr int kFloor = 4;  // box_walls: index 4 is the plane z = 0

Material iron(double e = 0.75, double mu = 0.42, double mu_r = 2e-4) {
  Material m;
  m.density = 7870;
  m.youngs_modulus = 2e11;
  m.poisson_ratio = 0.29;
  m.restitution = e;
  m.friction = mu;
  m.rolling_friction = mu_r;
  return m;
}

// Iron, no gravity, a 2 mm box whose walls are far from the particles.
SolverParams params(NormalModel normal, double dt, const Material& mat = iron()) {
  SolverParams p;
  p.dt = dt;
  p.gravity = Vec3::Zero();
  p.box = Box{2e-3, 2e-3, 2e-3};
  p.material = mat;
  p.normal = normal;
  return p;
}

constexpr double Y_star = 2e11 / (2 * (1 - 0.29 * 0.29));        // 1.0918e11 Pa
constexpr double G_star = 2e11 / (4 * (2 - 0.29) * (1 + 0.29));  // 2.2666e10 Pa
double mass(double R) {
  return 7870 * 4.0 / 3.0 * pi * R * R * R;
}

// Two spheres on the x axis through the box centre, gap `gap`, closing at speed `v` (each
// moves at v/2 toward the other).
State head_on(double R_i, double R_j, double gap, double v) {
  State s;
  const Vec3 c(1e-3, 1e-3, 1e-3);
  s.add(0, c - Vec3(R_i + 0.5 * gap, 0, 0), R_i, 7870);
  s.add(1, c + Vec3(R_j + 0.5 * gap, 0, 0), R_j, 7870);
  s.v[0] = Vec3(0.5 * v, 0, 0);
  s.v[1] = Vec3(-0.5 * v, 0, 0);
  return s;
}

double overlap(const System& sys) {
  const State& s = sys.state();
  return s.R[0] + s.R[1] - (s.x[0] - s.x[1]).norm();
}

struct Collision {
  double t_start = -1, t_end = -1;       // interpolated times where the overlap changes sign [s]
  double v_n_before = 0, v_n_after = 0;  // (v_i - v_j) . n with n from j to i [m/s]
  double contact_time() const { return t_end - t_start; }
  double restitution() const { return -v_n_after / v_n_before; }
};

// Run until the pair has touched and come apart (or max_steps), interpolating the overlap.
Collision collide(System& sys, long max_steps) {
  Collision c;
  const auto v_n = [&] {
    const State& s = sys.state();
    return (s.v[0] - s.v[1]).dot((s.x[0] - s.x[1]).normalized());
  };
  c.v_n_before = v_n();
  double d_prev = overlap(sys), t_prev = sys.time();
  for (long k = 0; k < max_steps; ++k) {
    sys.step();
    const double d = overlap(sys), t = sys.time();
    if (d_prev <= 0 && d > 0 && c.t_start < 0)
      c.t_start = t_prev + (t - t_prev) * (-d_prev) / (d - d_prev);
    if (d_prev > 0 && d <= 0 && c.t_start >= 0) {
      c.t_end = t_prev + (t - t_prev) * d_prev / (d_prev - d);
      break;
    }
    d_prev = d;
    t_prev = t;
  }
  // A few more steps apart: nothing acts any more without cohesion.
  for (int k = 0; k < 5; ++k) sys.step();
  c.v_n_after = v_n();
  return c;
}

}  // namespace

TEST_CASE("head-on restitution and contact time", "[two-body]") {
  const double v = 0.1;
  const double m_star = 0.5 * mass(R75), R_star = 0.5 * R75;

  SECTION("Hooke, e = 0.75: restitution and damped half period") {
    System sys(params(NormalModel::Hooke, 1e-9), head_on(R75, R75, 2e-8, v));
    const Collision c = collide(sys, 100000);
    REQUIRE(c.t_end > 0);
    // k_n = (16/15 sqrt(R*) Y*)^(4/5) (m* v_ch^2)^(1/5); g_n = 2 |beta| sqrt(m* k_n).
    const double k_n =
        std::pow(16.0 / 15.0 * std::sqrt(R_star) * Y_star, 0.8) * std::pow(m_star, 0.2);
    const double l = std::log(0.75);
    const double g_n = std::sqrt(4 * m_star * k_n * l * l / (l * l + pi * pi));
    const double t_theory = pi / std::sqrt(k_n / m_star - std::pow(g_n / (2 * m_star), 2));
    INFO("Hooke e " << c.restitution() << " t_c " << c.contact_time() << " theory " << t_theory);
    CHECK(std::abs(c.restitution() / 0.75 - 1) < 0.003);  // brief: 1 %
    CHECK(std::abs(c.contact_time() / t_theory - 1) < 0.01);
    CHECK(std::abs(c.contact_time() / 4.95e-7 - 1) < 0.01);  // docs/physics.md's figure
  }

  SECTION("Hertz, e = 0.75: restitution at two speeds") {
    for (double speed : {0.1, 1.0}) {
      System sys(params(NormalModel::Hertz, 1e-9), head_on(R75, R75, 2e-8, speed));
      const Collision c = collide(sys, 100000);
      REQUIRE(c.t_end > 0);
      INFO("Hertz v " << speed << " e " << c.restitution());
      CHECK(std::abs(c.restitution() / 0.75 - 1) < 0.003);  // brief: 1 %
    }
  }

  SECTION("Hertz, e = 1: beta = 0 and the elastic Hertz contact time") {
    REQUIRE(damping_beta(1.0) == 0.0);
    System sys(params(NormalModel::Hertz, 1e-9, iron(1.0)), head_on(R75, R75, 2e-8, v));
    const Collision c = collide(sys, 100000);
    REQUIRE(c.t_end > 0);
    const double t_theory = 2.87 * std::pow(m_star * m_star / (R_star * Y_star * Y_star * v), 0.2);
    INFO("Hertz elastic e " << c.restitution() << " t_c " << c.contact_time() << " theory "
                            << t_theory);
    CHECK(std::abs(c.restitution() - 1) < 1e-4);
    CHECK(std::abs(c.contact_time() / t_theory - 1) < 0.02);
  }
}

TEST_CASE("resting sphere on the floor: static overlap", "[two-body]") {
  const double m = mass(R75), W = m * 9.81;
  for (NormalModel model : {NormalModel::Hertz, NormalModel::Hooke}) {
    SolverParams p = params(model, 1e-8);
    p.gravity = Vec3(0, 0, -9.81);
    State s;
    s.add(0, Vec3(1e-3, 1e-3, R75), R75, 7870);  // just touching, at rest
    System sys(p, s);
    for (int k = 0; k < 40000; ++k) sys.step();  // 0.4 ms: many damping times
    const double d = R75 - sys.state().x[0].z();
    // Hertz wall: W = 4/3 Y* sqrt(R) d^1.5; Hooke wall: W = k_n d (R* = R, m* = m).
    const double d_theory =
        model == NormalModel::Hertz
            ? std::pow(W / (4.0 / 3.0 * Y_star * std::sqrt(R75)), 2.0 / 3.0)
            : W / (std::pow(16.0 / 15.0 * std::sqrt(R75) * Y_star, 0.8) * std::pow(m, 0.2));
    INFO(to_string(model) << " d " << d << " theory " << d_theory << " |v| "
                          << sys.state().v[0].norm());
    CHECK(std::abs(d / d_theory - 1) < 0.01);
    CHECK(sys.state().v[0].norm() < 1e-9);
  }
}

TEST_CASE("oblique wall impact: Coulomb limit holds at every step", "[two-body]") {
  // Grazing (tangential / normal speed 3.2 > 3.5 mu (1 + e)): slides throughout; steeper (1.3):
  // slides, then sticks.
  for (const Vec3& v : {Vec3(0.3, 0.1, -0.1), Vec3(0.12, 0.05, -0.1)})
    for (NormalModel model : {NormalModel::Hertz, NormalModel::Hooke}) {
      const double mu = 0.42;
      const bool grazing = v.x() > 0.2;
      State s;
      s.add(0, Vec3(1e-3, 1e-3, R75 + 1e-8), R75, 7870);
      s.v[0] = v;
      System sys(params(model, 1e-9), s);
      sys.set_record_contacts(true);
      int contact_steps = 0, sliding = 0, sticking = 0;
      bool was_touching = false, ended = false;
      for (int k = 0; k < 5000 && !ended; ++k) {
        sys.step();
        const ContactRecord* rec = nullptr;
        for (const ContactRecord& c : sys.contacts())
          if (c.i == 0 && c.j == -1 - kFloor) rec = &c;
        const Vec3 xi = sys.wall_history()[6 * 0 + kFloor];
        if (!rec || rec->d <= 0) {
          CHECK(xi == Vec3::Zero());  // history erased as soon as the contact opens
          ended = was_touching;
          continue;
        }
        was_touching = true;
        ++contact_steps;
        const double d = rec->d;
        const double k_t =
            model == NormalModel::Hertz
                ? 8 * G_star * std::sqrt(R75 * d)
                : std::pow(16.0 / 15.0 * std::sqrt(R75) * Y_star, 0.8) * std::pow(mass(R75), 0.2);
        const double spring = k_t * xi.norm(), limit = mu * std::abs(rec->F_n);
        INFO(to_string(model) << " step " << k << " k_t|xi| " << spring << " mu|F_n| " << limit);
        CHECK(spring <= limit * (1 + 1e-12));
        CHECK(std::abs(xi.z()) <= 1e-15 * xi.norm());  // in the tangent plane
        if (spring >= limit * (1 - 1e-9)) {
          ++sliding;
          CHECK(std::abs(rec->F_t.norm() / limit - 1) < 1e-12);  // no damping while sliding
        } else {
          ++sticking;
        }
      }
      INFO(to_string(model) << " contact steps " << contact_steps << " sliding " << sliding
                            << " sticking " << sticking);
      CHECK(ended);
      CHECK(contact_steps > 100);
      if (grazing) {
        CHECK(sliding > contact_steps / 2);
      } else {
        CHECK(sliding > 10);
        CHECK(sticking > 10);
      }
    }
}

TEST_CASE("a sphere sliding on the floor ends up rolling", "[two-body]") {
  const double m = mass(R75), W = m * 9.81, v0 = 0.01;
  for (NormalModel model : {NormalModel::Hertz, NormalModel::Hooke}) {
    SolverParams p = params(model, 1e-8, iron(0.75, 0.42, 0.0));
    p.gravity = Vec3(0, 0, -9.81);
    // Start at the static overlap so it does not bounce.
    const double d0 =
        model == NormalModel::Hertz
            ? std::pow(W / (4.0 / 3.0 * Y_star * std::sqrt(R75)), 2.0 / 3.0)
            : W / (std::pow(16.0 / 15.0 * std::sqrt(R75) * Y_star, 0.8) * std::pow(m, 0.2));
    State s;
    s.add(0, Vec3(0.5e-3, 1e-3, R75 - d0), R75, 7870);
    s.v[0] = Vec3(v0, 0, 0);
    System sys(p, s);
    // Slip decays at mu g (1 + m R^2 / I) = 3.5 mu g: rolling after v0 / (3.5 mu g) = 0.69 ms.
    for (int k = 0; k < 100000; ++k) sys.step();
    const Vec3 v = sys.state().v[0], w = sys.state().w[0];
    INFO(to_string(model) << " v_x " << v.x() << " w_y R " << w.y() * R75 << " 5/7 v0 "
                          << 5.0 / 7.0 * v0);
    // Floor normal +z, contact point at -R z: rolling means v_x = w_y R (w_y > 0).
    CHECK(std::abs(v.x() / (w.y() * R75) - 1) < 0.01);
    CHECK(std::abs(v.x() / (5.0 / 7.0 * v0) - 1) < 0.01);
    CHECK(std::abs(w.x()) < 1e-6 * std::abs(w.y()));
    CHECK(std::abs(v.y()) < 1e-9);
  }
}

TEST_CASE("slow van der Waals pair sticks; without cohesion it rebounds", "[two-body]") {
  const double v = 1e-3, gap = 2e-7;
  for (bool cohesive : {true, false}) {
    SolverParams p = params(NormalModel::Hertz, 1e-8);
    p.vdw = cohesive;
    p.vdw_params = VdwParams{21.1e-20, 1e-10, 1e-6};
    System sys(p, head_on(R75, R75, gap, v));
    bool touched = false;
    for (int k = 0; k < 60000; ++k) {  // 0.6 ms; the approach alone takes ~0.2 ms
      sys.step();
      touched = touched || overlap(sys) > 0;
    }
    const State& s = sys.state();
    const Vec3 n = (s.x[0] - s.x[1]).normalized();
    const double v_rel = (s.v[0] - s.v[1]).norm();
    const double v_n = (s.v[0] - s.v[1]).dot(n);
    INFO((cohesive ? "vdW" : "no vdW")
         << " overlap " << overlap(sys) << " |v_rel| " << v_rel << " v_n " << v_n);
    CHECK(touched);
    if (cohesive) {
      CHECK(overlap(sys) > 0);
      CHECK(v_rel < 1e-6);  // at rest relative to each other (< 0.1 % of the approach speed)
    } else {
      CHECK(overlap(sys) < 0);
      CHECK(v_n > 0.7 * v);  // separating at about e v
    }
  }
}

TEST_CASE("momentum conservation in an off-centre collision with friction", "[two-body]") {
  const double R_i = 75e-6, R_j = 60e-6;
  Material mat = iron();
  mat.rolling_friction = 0.05;
  for (NormalModel model : {NormalModel::Hertz, NormalModel::Hooke}) {
    SolverParams p = params(model, 1e-9, mat);
    p.rolling = true;
    State s;
    const Vec3 c(1e-3, 1e-3, 1e-3);
    s.add(0, c, R_i, 7870);
    // Impact parameter 0.5 (R_i + R_j) along y, a little out of plane, a small gap along x.
    const double b = 0.5 * (R_i + R_j);
    s.add(1, c + Vec3(std::sqrt(3.0) / 2 * (R_i + R_j) + 2e-8, b, 0.1 * b), R_j, 7870);
    s.v[0] = Vec3(0.3, 0, 0.02);
    s.v[1] = Vec3(-0.2, 0.05, 0);
    s.w[0] = Vec3(0, 0, 500);
    s.w[1] = Vec3(100, 0, -300);
    const auto momentum = [](const State& st) {
      Vec3 P = Vec3::Zero();
      for (std::size_t i = 0; i < st.size(); ++i) P += st.m[i] * st.v[i];
      return P;
    };
    // Angular momentum about the initial centre of particle 0 (a fixed point).
    const auto angular = [c](const State& st) {
      Vec3 L = Vec3::Zero();
      for (std::size_t i = 0; i < st.size(); ++i)
        L += st.m[i] * (st.x[i] - c).cross(st.v[i]) + st.w[i] / st.inv_I[i];
      return L;
    };
    const Vec3 P0 = momentum(s), L0 = angular(s);
    System sys(p, s);
    const Collision col = collide(sys, 200000);
    REQUIRE(col.t_end > 0);
    const Vec3 P1 = momentum(sys.state()), L1 = angular(sys.state());
    const double dv = (sys.state().v[0] - s.v[0]).norm();
    const double dw = (sys.state().w[0] - s.w[0]).norm();
    INFO(to_string(model) << " |dP|/|P| " << (P1 - P0).norm() / P0.norm() << " |dL|/|L| "
                          << (L1 - L0).norm() / L0.norm() << " |dv0| " << dv << " |dw0| " << dw);
    CHECK(dv > 0.05);   // a real collision ...
    CHECK(dw > 100.0);  // ... with friction spinning the spheres
    CHECK((P1 - P0).norm() <= 1e-12 * P0.norm());
    CHECK((L1 - L0).norm() <= 1e-11 * L0.norm());
  }
}
