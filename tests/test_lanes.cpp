// The pair loop evaluates kLanes touching contacts at once (Pack numbers, sim/lanes.hpp) with the
// same law templates as one contact. Every lane must equal the one-contact result bit for bit,
// for every model combination (touching lanes, with and without vdW), including sliding contacts
// and contacts without relative spin (the CDT torque's 0/0 case). Pairs that do not touch take
// the one-contact path in the pair loop; tests/test_system.cpp compares whole runs.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <utility>

#include "sim/contact_model.hpp"
#include "sim/lanes.hpp"
#include "sim/laws.hpp"
#include "sim/material.hpp"
#include "sim/rng.hpp"

using namespace cohpack;

namespace {

struct Draw {
  Vec3 n, v_rel, w_i, w_j, xi;
  double r, R_i, R_j, E_t;
  PairParams p;
};

Draw draw(Rng& rng, int lane, const PairParams& base) {
  Draw c;
  c.R_i = rng.uniform(40e-6, 120e-6);
  c.R_j = rng.uniform(40e-6, 120e-6);
  const double d = std::pow(10.0, rng.uniform(-11, -7));  // overlap [m]
  c.n = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)).normalized();
  c.r = c.R_i + c.R_j - d;
  c.v_rel = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * 1e-2;
  c.w_i = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * 50.0;
  c.w_j = lane % 4 == 1 ? c.w_i : Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
  // Lanes 2 and 6: a spring far beyond the Coulomb cap (sliding); others small (sticking).
  const double xi_scale = lane % 4 == 2 ? 1e-5 : 1e-10;
  c.xi = Vec3(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1)) * xi_scale;
  c.E_t = rng.uniform(0, 1e-15);
  c.p = base;
  c.p.R_star = effective_radius(c.R_i, c.R_j);
  c.p.m_star = 7870 * 4.0 / 3.0 * 3.14159 * std::pow(c.p.R_star, 3) * rng.uniform(1, 2);
  set_pair_constants(c.p);
  return c;
}

template <class Model>
void check_model(Rng& rng) {
  Material iron;
  iron.youngs_modulus = 2e11;
  iron.poisson_ratio = 0.29;
  iron.restitution = 0.75;
  iron.friction = 0.42;
  iron.rolling_friction = 2e-4;
  PairParams base;
  base.Y_star = effective_youngs_modulus(iron, iron);
  base.G_star = effective_shear_modulus(iron, iron);
  base.beta = damping_beta(iron.restitution);
  base.mu = iron.friction;
  base.mu_r = iron.rolling_friction;
  base.v_ch = 1.0;
  base.k_coh = 0.28;
  base.vdw = VdwParams{21.1e-20, 1e-10, 1e-6};
  const double dt = 1e-8;
  long lanes = 0, different = 0, sliding = 0;
  for (int batch = 0; batch < 40; ++batch) {
    Draw c[kLanes];
    for (int l = 0; l < kLanes; ++l) c[l] = draw(rng, l, base);
    const auto pack = [&](auto get) {
      Pack v;
      for (int l = 0; l < kLanes; ++l) v[l] = get(c[l]);
      return v;
    };
    const auto pack3 = [&](auto get) {
      return PackVec3{pack([&](const Draw& d) { return get(d).x(); }),
                      pack([&](const Draw& d) { return get(d).y(); }),
                      pack([&](const Draw& d) { return get(d).z(); })};
    };
    const Pack r = pack([](const Draw& d) { return d.r; });
    const SphereSphereT<Pack> g{pack3([](const Draw& d) { return d.n; }), r,
                                pack([](const Draw& d) { return d.R_i; }),
                                pack([](const Draw& d) { return d.R_j; }), 1.0 / r};
    const KinematicsT<Pack> k{pack3([](const Draw& d) { return d.v_rel; }),
                              pack3([](const Draw& d) { return d.w_i; }),
                              pack3([](const Draw& d) { return d.w_j; })};
    PairParamsT<Pack> p = run_wide<Pack>(base);
    p.R_star = pack([](const Draw& d) { return d.p.R_star; });
    p.m_star = pack([](const Draw& d) { return d.p.m_star; });
    p.k_hooke = pack([](const Draw& d) { return d.p.k_hooke; });
    p.g_hooke = pack([](const Draw& d) { return d.p.g_hooke; });
    p.c_gn = pack([](const Draw& d) { return d.p.c_gn; });
    p.c_gt = pack([](const Draw& d) { return d.p.c_gt; });
    const TouchingResult<Pack> all =
        Model::touching(g, k, p, pack3([](const Draw& d) { return d.xi; }), dt,
                        pack([](const Draw& d) { return d.E_t; }));
    for (int l = 0; l < kLanes; ++l) {
      const Draw& d = c[l];
      const SphereSphere g1{d.n, d.r, d.R_i, d.R_j, 1.0 / d.r};
      const TouchingResult<double> one =
          Model::touching(g1, Kinematics{d.v_rel, d.w_i, d.w_j}, d.p, d.xi, dt, d.E_t);
      const ContactResult full =
          Model::evaluate(g1, Kinematics{d.v_rel, d.w_i, d.w_j}, d.p, d.xi, dt, d.E_t);
      const double lane_values[] = {
          all.F_i.x[l], all.F_i.y[l],  all.F_i.z[l], all.T_i.x[l], all.T_i.y[l], all.T_i.z[l],
          all.T_j.x[l], all.T_j.y[l],  all.T_j.z[l], all.xi.x[l],  all.xi.y[l],  all.xi.z[l],
          all.F_t.x[l], all.F_t.y[l],  all.F_t.z[l], all.E_t[l],   all.F_n[l],   all.F_coh[l],
          all.d[l],     all.P_diss[l], all.P_coh[l]};
      const double one_values[] = {
          one.F_i.x(), one.F_i.y(), one.F_i.z(), one.T_i.x(), one.T_i.y(), one.T_i.z(), one.T_j.x(),
          one.T_j.y(), one.T_j.z(), one.xi.x(),  one.xi.y(),  one.xi.z(),  one.F_t.x(), one.F_t.y(),
          one.F_t.z(), one.E_t,     one.F_n,     one.F_coh,   one.d,       one.P_diss,  one.P_coh};
      ++lanes;
      if (std::memcmp(lane_values, one_values, sizeof one_values) != 0) ++different;
      if (full.F_i != one.F_i || full.xi != one.xi || full.P_diss != one.P_diss) ++different;
      if (std::isnan(one.P_diss) || !full.touching) ++different;
      const double cap = base.mu * std::abs(one.F_n);
      if (std::abs(one.F_t.norm() - cap) <= 1e-9 * cap) ++sliding;
    }
  }
  INFO("lanes " << lanes << ", at the Coulomb cap " << sliding);
  CHECK(different == 0);
  CHECK(sliding > lanes / 8);
}

template <int... I>
void check_all(Rng& rng, std::integer_sequence<int, I...>) {
  (check_model<ModelAt<I>>(rng), ...);
}

}  // namespace

TEST_CASE("lanes: kLanes contacts at once equal one contact at a time, bit for bit",
          "[laws][lanes]") {
  Rng rng(17);
  check_all(rng, std::make_integer_sequence<int, 16>{});
}
