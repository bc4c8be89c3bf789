// The pair loop evaluates kLanes touching contacts at once (Pack numbers, sim/lanes.hpp) with the
// same law templates as one contact. Every lane must equal the one-contact result bit for bit,
// for every model combination (touching lanes, with and without vdW), including sliding contacts
// and contacts without relative spin (the CDT torque's 0/0 case). The pair and wall loops also
// pass pairs that do not touch through the lanes (evaluate_any: vdW across a gap, history
// erased): those lanes must equal evaluate(), for spheres and for walls. tests/test_system.cpp
// compares whole runs.
#include <sys/mman.h>
#include <unistd.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <utility>
#include <vector>

#include "sim/contact_model.hpp"
#include "sim/lanes.hpp"
#include "sim/laws.hpp"
#include "sim/material.hpp"
#include "sim/rng.hpp"
#include "tests/iron.hpp"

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

// The 21 numbers of a result, lane l of a batch or one contact, for a bitwise comparison.
struct Flat {
  double v[21];
};
Flat flat(const ContactForces<Pack>& a, int l) {
  return {{a.F_i.x[l], a.F_i.y[l], a.F_i.z[l], a.T_i.x[l], a.T_i.y[l], a.T_i.z[l],  a.T_j.x[l],
           a.T_j.y[l], a.T_j.z[l], a.xi.x[l],  a.xi.y[l],  a.xi.z[l],  a.F_t.x[l],  a.F_t.y[l],
           a.F_t.z[l], a.E_t[l],   a.F_n[l],   a.F_coh[l], a.d[l],     a.P_diss[l], a.P_coh[l]}};
}
template <class R>
Flat flat(const R& a) {
  return {{a.F_i.x(), a.F_i.y(), a.F_i.z(), a.T_i.x(), a.T_i.y(), a.T_i.z(), a.T_j.x(),
           a.T_j.y(), a.T_j.z(), a.xi.x(),  a.xi.y(),  a.xi.z(),  a.F_t.x(), a.F_t.y(),
           a.F_t.z(), a.E_t,     a.F_n,     a.F_coh,   a.d,       a.P_diss,  a.P_coh}};
}
bool same_bits(const Flat& a, const Flat& b) {
  return std::memcmp(a.v, b.v, sizeof a.v) == 0;
}

template <class Model>
void check_model(Rng& rng) {
  const Material fe = iron();
  PairParams base;
  base.Y_star = effective_youngs_modulus(fe, fe);
  base.G_star = effective_shear_modulus(fe, fe);
  base.beta = damping_beta(fe.restitution);
  base.mu = fe.friction;
  base.mu_r = fe.rolling_friction;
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
    const ContactForces<Pack> all =
        Model::touching(g, k, p, pack3([](const Draw& d) { return d.xi; }), dt,
                        pack([](const Draw& d) { return d.E_t; }));
    const ContactForces<Pack> any =
        Model::evaluate_any(g, k, p, pack3([](const Draw& d) { return d.xi; }), dt,
                            pack([](const Draw& d) { return d.E_t; }));
    for (int l = 0; l < kLanes; ++l) {
      const Draw& d = c[l];
      const SphereSphere g1{d.n, d.r, d.R_i, d.R_j, 1.0 / d.r};
      const ContactForces<double> one =
          Model::touching(g1, Kinematics{d.v_rel, d.w_i, d.w_j}, d.p, d.xi, dt, d.E_t);
      const ContactResult full =
          Model::evaluate(g1, Kinematics{d.v_rel, d.w_i, d.w_j}, d.p, d.xi, dt, d.E_t);
      ++lanes;
      if (!same_bits(flat(all, l), flat(one))) ++different;
      if (!same_bits(flat(any, l), flat(full))) ++different;
      if (full.F_i != one.F_i || full.xi != one.xi || full.P_diss != one.P_diss) ++different;
      if (std::isnan(one.P_diss) || !full.touching) ++different;
      const double cap = base.mu * std::abs(one.F_n);
      if (std::abs(one.F_t.norm() - cap) <= 1e-9 * cap) ++sliding;
    }
  }
  INFO("lanes " << lanes << ", at the Coulomb cap " << sliding);
  CHECK(different == 0);
  CHECK(sliding > lanes / 8);

  // Lanes apart (gaps up to 2x the vdW cut-off, with a stale history), spheres and walls, mixed
  // with touching lanes: evaluate_any must give evaluate()'s values.
  long apart = 0, with_vdw = 0, apart_different = 0;
  for (int batch = 0; batch < 40; ++batch) {
    Draw c[kLanes];
    SpherePlane w1[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      c[l] = draw(rng, l, base);
      const double overlap = c[l].R_i + c[l].R_j - c[l].r;
      const double gap = std::pow(10.0, rng.uniform(-10.5, -5.7));
      if (l % 2 == 1) c[l].r = c[l].R_i + c[l].R_j + gap;  // apart
      Vec3 n = Vec3::Zero();
      n[l % 3] = l % 4 < 2 ? 1.0 : -1.0;
      w1[l] = SpherePlane{n, l % 2 == 1 ? c[l].R_i + gap : c[l].R_i - overlap, c[l].R_i};
    }
    const auto pack = [&](auto get) {
      Pack v;
      for (int l = 0; l < kLanes; ++l) v[l] = get(l);
      return v;
    };
    const auto pack3 = [&](auto get) {
      return PackVec3{pack([&](int l) { return get(l).x(); }),
                      pack([&](int l) { return get(l).y(); }),
                      pack([&](int l) { return get(l).z(); })};
    };
    const Pack r = pack([&](int l) { return c[l].r; });
    const SphereSphereT<Pack> g{pack3([&](int l) { return c[l].n; }), r,
                                pack([&](int l) { return c[l].R_i; }),
                                pack([&](int l) { return c[l].R_j; }), 1.0 / r};
    const SpherePlaneT<Pack> gw{pack3([&](int l) { return w1[l].n; }),
                                pack([&](int l) { return w1[l].h; }),
                                pack([&](int l) { return w1[l].R_i; })};
    const KinematicsT<Pack> k{pack3([&](int l) { return c[l].v_rel; }),
                              pack3([&](int l) { return c[l].w_i; }),
                              pack3([&](int l) { return c[l].w_j; })};
    const KinematicsT<Pack> kw{k.v_rel, k.w_i, Lanes<Pack>::zero3()};
    PairParamsT<Pack> p = run_wide<Pack>(base);
    p.R_star = pack([&](int l) { return c[l].p.R_star; });
    p.m_star = pack([&](int l) { return c[l].p.m_star; });
    p.k_hooke = pack([&](int l) { return c[l].p.k_hooke; });
    p.g_hooke = pack([&](int l) { return c[l].p.g_hooke; });
    p.c_gn = pack([&](int l) { return c[l].p.c_gn; });
    p.c_gt = pack([&](int l) { return c[l].p.c_gt; });
    const PackVec3 xi = pack3([&](int l) { return c[l].xi; });
    const Pack E_t = pack([&](int l) { return c[l].E_t; });
    const ContactForces<Pack> spheres = Model::evaluate_any(g, k, p, xi, dt, E_t);
    const ContactForces<Pack> walls = Model::evaluate_any(gw, kw, p, xi, dt, E_t);
    for (int l = 0; l < kLanes; ++l) {
      const Draw& d = c[l];
      const SphereSphere g1{d.n, d.r, d.R_i, d.R_j, 1.0 / d.r};
      const ContactResult one =
          Model::evaluate(g1, Kinematics{d.v_rel, d.w_i, d.w_j}, d.p, d.xi, dt, d.E_t);
      const ContactResult wall =
          Model::evaluate(w1[l], Kinematics{d.v_rel, d.w_i, Vec3::Zero()}, d.p, d.xi, dt, d.E_t);
      if (!same_bits(flat(spheres, l), flat(one))) ++apart_different;
      if (!same_bits(flat(walls, l), flat(wall))) ++apart_different;
      if (!one.touching) ++apart;
      if (!one.touching && one.F_coh > 0) ++with_vdw;
      if (one.touching != (l % 2 == 0) || wall.touching != (l % 2 == 0)) ++apart_different;
    }
  }
  INFO("apart lanes " << apart << ", with vdW across the gap " << with_vdw);
  CHECK(apart_different == 0);
  CHECK(apart == 40 * kLanes / 2);
  if (Model::vdw) CHECK(with_vdw > apart / 4);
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

// The gathers move bits only: lane l of field c is record idx[l]'s field c, for records anywhere
// in the array, with repeated indices. The records are copied to the end of a page followed by an
// inaccessible one, so a gather of the last record that read past its fields would crash.
template <int Stride, int Count>
void check_gather_fields(const std::vector<double>& records, const std::uint32_t* idx) {
  const std::size_t page = std::size_t(sysconf(_SC_PAGESIZE));
  const std::size_t bytes = records.size() * sizeof(double);
  REQUIRE(bytes <= page);
  void* map = mmap(nullptr, 2 * page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  REQUIRE(map != MAP_FAILED);
  char* const guard = static_cast<char*>(map) + page;
  REQUIRE(mprotect(guard, page, PROT_NONE) == 0);
  double* const a = reinterpret_cast<double*>(guard - bytes);
  std::memcpy(a, records.data(), bytes);
  Pack got[Count];
  gather_fields<Stride, Count>(a, idx, got);
  for (int c = 0; c < Count; ++c)
    for (int l = 0; l < kLanes; ++l) {
      INFO("stride " << Stride << " count " << Count << " field " << c << " lane " << l);
      CHECK(std::memcmp(&got[c][l], &a[std::size_t(Stride) * idx[l] + c], sizeof(double)) == 0);
    }
  munmap(map, 2 * page);
}

TEST_CASE("lanes: gathered fields are the records' fields, bit for bit", "[lanes]") {
  constexpr std::uint32_t kRecords = 11;
  Rng rng(5);
  std::vector<double> a(6 * kRecords);
  for (double& x : a) x = rng.uniform(-1.0, 1.0);
  a[7] = -0.0;
  a[8] = std::numeric_limits<double>::infinity();
  const auto part = [&](std::size_t from, std::size_t to) {
    return std::vector<double>(a.begin() + std::ptrdiff_t(from), a.begin() + std::ptrdiff_t(to));
  };
  // Each set has the last record (10): in the array of Vec3, the records of 6 (fields 0-3, and
  // fields 4-5 read from the fifth double on, the layout of wide_params), the records of 4 (the
  // pair histories) and plain doubles.
  const std::uint32_t idx[2][kLanes] = {{10, 0, 3, 3, 9, 1, 5, 10}, {2, 4, 6, 8, 7, 10, 0, 1}};
  for (const auto* id : idx) {
    check_gather_fields<3, 3>(part(0, 3 * kRecords), id);
    check_gather_fields<6, 4>(part(0, 6 * kRecords - 2), id);
    check_gather_fields<6, 2>(part(4, 6 * kRecords), id);
    check_gather_fields<4, 4>(part(0, 4 * kRecords), id);  // the PairHistory records
    check_gather_fields<1, 1>(part(0, kRecords), id);
  }
  const std::vector<Vec3> v = {Vec3(1, 2, 3), Vec3(4, 5, 6), Vec3(7, 8, 9)};
  const std::uint32_t idv[kLanes] = {2, 1, 0, 2, 2, 0, 1, 1};
  const PackVec3 g = gather3(v.data(), idv);
  for (int l = 0; l < kLanes; ++l) {
    CHECK(g.x[l] == v[idv[l]].x());
    CHECK(g.y[l] == v[idv[l]].y());
    CHECK(g.z[l] == v[idv[l]].z());
  }
}
