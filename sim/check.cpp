#include "sim/check.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sim/contact_model.hpp"
#include "sim/material.hpp"
#include "sim/run.hpp"

namespace cohpack {

double rayleigh_time(double R, const Material& m) {
  const double G = m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio));
  return std::numbers::pi * R * std::sqrt(m.density / G) / (0.1631 * m.poisson_ratio + 0.8766);
}

double hertz_contact_time(double R_star, double m_star, double Y_star, double v) {
  return 2.87 * std::pow(m_star * m_star / (R_star * Y_star * Y_star * v), 0.2);
}

TimeStepCheck time_step_check(const Scene& scene, double min_R) {
  TimeStepCheck c;
  const double t_R = rayleigh_time(min_R, scene.material);
  c.ratio = scene.run.dt / t_R;
  // %g, not %f: a dt of 1e300 is 1e+309 % of t_R, not a 310-digit number.
  char what[256];
  std::snprintf(what, sizeof what,
                "run.dt = %g s is %.3g%% of the Rayleigh time of the smallest particle (%.3g s)",
                scene.run.dt, 100.0 * c.ratio, t_R);
  if (c.ratio > 0.5) {
    c.verdict = TimeStepVerdict::Refuse;
    c.message = std::string(what) +
                ": above 50% the run would not be trustworthy (--allow-large-dt runs it)";
  } else if (c.ratio > 0.3) {
    c.verdict = TimeStepVerdict::Warn;
    c.message = std::string(what) + ": above the usual 20-30%";
  }
  return c;
}

namespace {
// Resting overlap of a sphere on the floor under its weight W: k_n(d) d = W.
double resting_overlap(const Scene& s, const PairParams& p, double W) {
  if (s.contact.model == NormalModel::Hooke)
    return W / hooke_stiffness(p.R_star, p.m_star, p.Y_star, p.v_ch);
  return std::pow(W / (4.0 / 3.0 * p.Y_star * std::sqrt(p.R_star)), 2.0 / 3.0);
}
}  // namespace

CheckReport check_scene(const Scene& s, double lz, double mean_R, double min_R, double max_R,
                        std::size_t count) {
  CheckReport rep;
  auto& rows = rep.rows;
  const Material& mat = s.material;
  const double R = mean_R;
  const double m = sphere_mass(mat.density, R);
  const double g = s.gravity.norm();
  const double W = m * g;
  PairParams pp;
  pp.Y_star = effective_youngs_modulus(mat, mat);
  pp.G_star = effective_shear_modulus(mat, mat);
  pp.beta = damping_beta(mat.restitution);
  pp.v_ch = s.contact.characteristic_velocity;
  pp.R_star = effective_radius(R, R);
  pp.m_star = effective_mass(m, m);
  set_pair_constants(pp);
  PairParams wall = pp;
  wall.R_star = R;
  wall.m_star = m;
  set_pair_constants(wall);

  rows.push_back({"Y* (effective Young's modulus)", pp.Y_star, "Pa", ""});
  rows.push_back({"G* (effective shear modulus)", pp.G_star, "Pa", ""});
  rows.push_back({"beta (damping from e)", pp.beta, "-", ""});
  rows.push_back({"mean radius", R, "m", ""});
  rows.push_back({"particle mass (mean radius)", m, "kg", ""});
  rows.push_back({"particle weight", W, "N", ""});

  const double d_rest = resting_overlap(s, wall, W);
  const double d_typ = d_rest;  // a typical overlap in a settled bed: the resting one on the floor
  const auto normal_at = [&](const PairParams& p, double d) {
    return s.contact.model == NormalModel::Hooke ? HookeNormal::evaluate(d, 0.0, p)
                                                 : HertzNormal::evaluate(d, 0.0, p);
  };
  const NormalForce nf = normal_at(pp, d_typ);
  const double k_n = nf.F_el / d_typ;
  const double g_n =
      s.contact.model == NormalModel::Hooke
          ? hooke_damping(pp.m_star, k_n, pp.beta)
          : -2.0 * std::sqrt(5.0 / 6.0) * pp.beta *
                std::sqrt(2.0 * pp.Y_star * std::sqrt(pp.R_star * d_typ) * pp.m_star);
  rows.push_back({"resting overlap on the floor d_rest", d_rest, "m", "k_n(d) d = m g"});
  rows.push_back({"d_rest / R", d_rest / R, "-", ""});
  rows.push_back({"k_n (pair, at d_rest)", k_n, "N/m", ""});
  rows.push_back({"g_n (pair, at d_rest)", g_n, "kg/s", ""});
  rows.push_back({"k_t (pair, at d_rest)", nf.k_t, "N/m", ""});

  const double t_R = rayleigh_time(min_R, mat);
  rows.push_back({"Rayleigh time t_R (smallest particle)", t_R, "s", ""});
  rows.push_back({"dt / t_R", s.run.dt / t_R, "-", "keep below ~0.2-0.3"});
  if (const TimeStepCheck c = time_step_check(s, min_R); c.verdict != TimeStepVerdict::Ok)
    rep.warnings.push_back(c.message);

  // Largest impact speed: free fall through the box height.
  const double v_fall = std::sqrt(2.0 * g * lz);
  double t_c;
  if (s.contact.model == NormalModel::Hooke) {
    const double kh = hooke_stiffness(pp.R_star, pp.m_star, pp.Y_star, pp.v_ch);
    const double gh = hooke_damping(pp.m_star, kh, pp.beta);
    t_c = std::numbers::pi / std::sqrt(kh / pp.m_star - std::pow(gh / (2.0 * pp.m_star), 2.0));
    rows.push_back({"Hooke contact time (pair)", t_c, "s", "independent of speed"});
  } else {
    t_c = hertz_contact_time(pp.R_star, pp.m_star, pp.Y_star, v_fall);
    char speed[64];
    std::snprintf(speed, sizeof speed, "impact speed %.6g m/s", v_fall);
    rows.push_back({"Hertz contact time (pair, free fall through lz)", t_c, "s", speed});
  }
  rows.push_back({"steps per contact", t_c / s.run.dt, "-", ""});

  if (s.contact.cohesion == Cohesion::Sjkr) {
    const double A = sjkr_area_sphere_sphere(2 * R - d_rest, R, R);
    const double F = sjkr_force(s.contact.cohesion_energy_density, A);
    rows.push_back({"SJKR force at d_rest (pair)", F, "N", ""});
    rows.push_back({"SJKR / weight", F / W, "-", "k taken in J/m^3 as LIGGGHTS"});
  }
  if (s.contact.van_der_waals) {
    const VdwParams vp{s.contact.hamaker, s.contact.h_min, s.contact.vdw_cutoff};
    const double F0 = vdw_sphere_sphere(vp.h_min, R, R, vp);
    const double Fc = vdw_sphere_sphere(vp.cutoff, R, R, vp);
    rows.push_back({"vdW force at h_min (pair)", F0, "N", ""});
    rows.push_back({"vdW at h_min / weight", F0 / W, "-", ""});
    rows.push_back({"vdW jump at the cut-off gap", Fc, "N", "force cut (not shifted) there"});
    rows.push_back({"vdW jump / weight", Fc / W, "-", ""});
  }
  rows.push_back({"box lx", s.box.lx, "m", ""});
  rows.push_back({"box ly", s.box.ly, "m", ""});
  rows.push_back({"box lz (height)", lz, "m", s.box.lz ? "given" : "from initial_porosity"});
  rows.push_back({"smallest radius", min_R, "m", ""});
  rows.push_back({"largest radius", max_R, "m", ""});
  // As the run counts them (the scene loader refuses a count out of [1, kMaxSteps]).
  const double steps = double(step_count(s.run.t_end, s.run.dt).value_or(0));
  const double N = double(count);
  rows.push_back({"steps to t_end", steps, "-", ""});
  rows.push_back(
      {"cost (upper bound)", steps * N, "particle-steps", "settling may stop it sooner"});
  return rep;
}

}  // namespace cohpack
