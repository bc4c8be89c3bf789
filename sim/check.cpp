#include "sim/check.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>

#include "sim/contact_model.hpp"
#include "sim/material.hpp"
#include "sim/memory.hpp"
#include "sim/steps.hpp"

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

namespace {
SceneNumbers scene_numbers(const Scene& s, double lz, double mean_R, double min_R, double max_R,
                           std::size_t count) {
  SceneNumbers n;
  const Material& mat = s.material;
  const double R = mean_R;
  n.R = R;
  n.m = sphere_mass(mat.density, R);
  const double g = s.gravity.norm();
  n.weight = n.m * g;
  PairParams pp;
  pp.Y_star = effective_youngs_modulus(mat, mat);
  pp.G_star = effective_shear_modulus(mat, mat);
  pp.beta = damping_beta(mat.restitution);
  pp.v_ch = s.contact.characteristic_velocity;
  pp.R_star = effective_radius(R, R);
  pp.m_star = effective_mass(n.m, n.m);
  set_pair_constants(pp);
  PairParams wall = pp;
  wall.R_star = R;
  wall.m_star = n.m;
  set_pair_constants(wall);
  n.Y_star = pp.Y_star;
  n.G_star = pp.G_star;
  n.beta = pp.beta;

  // A typical overlap in a settled bed: the resting one on the floor.
  n.d_rest = resting_overlap(s, wall, n.weight);
  const double d = n.d_rest;
  const NormalForce nf = s.contact.model == NormalModel::Hooke ? HookeNormal::evaluate(d, 0.0, pp)
                                                               : HertzNormal::evaluate(d, 0.0, pp);
  n.k_n = nf.F_el / d;
  n.g_n = s.contact.model == NormalModel::Hooke
              ? hooke_damping(pp.m_star, n.k_n, pp.beta)
              : -2.0 * std::sqrt(5.0 / 6.0) * pp.beta *
                    std::sqrt(2.0 * pp.Y_star * std::sqrt(pp.R_star * d) * pp.m_star);
  n.k_t = nf.k_t;

  n.t_R = rayleigh_time(min_R, mat);
  n.dt_over_t_R = s.run.dt / n.t_R;
  // Largest impact speed: free fall through the box height.
  n.impact_speed = std::sqrt(2.0 * g * lz);
  if (s.contact.model == NormalModel::Hooke) {
    const double kh = hooke_stiffness(pp.R_star, pp.m_star, pp.Y_star, pp.v_ch);
    const double gh = hooke_damping(pp.m_star, kh, pp.beta);
    n.t_contact =
        std::numbers::pi / std::sqrt(kh / pp.m_star - std::pow(gh / (2.0 * pp.m_star), 2.0));
  } else {
    n.t_contact = hertz_contact_time(pp.R_star, pp.m_star, pp.Y_star, n.impact_speed);
  }
  n.steps_per_contact = n.t_contact / s.run.dt;

  if (s.contact.cohesion == Cohesion::Sjkr)
    n.sjkr_force =
        sjkr_force(s.contact.cohesion_energy_density, sjkr_area_sphere_sphere(2 * R - d, R, R));
  if (s.contact.van_der_waals) {
    const VdwParams vp{s.contact.hamaker, s.contact.h_min, s.contact.vdw_cutoff};
    n.vdw_force = vdw_sphere_sphere(vp.h_min, R, R, vp);
    n.vdw_jump = vdw_sphere_sphere(vp.cutoff, R, R, vp);
  }
  n.lx = s.box.lx;
  n.ly = s.box.ly;
  n.lz = lz;
  n.lz_given = s.box.lz.has_value();
  n.min_R = min_R;
  n.max_R = max_R;
  // As the run counts them (the scene loader refuses a count out of [1, kMaxSteps]).
  n.steps = double(step_count(s.run.t_end, s.run.dt).value_or(0));
  n.particles = double(count);
  return n;
}

std::vector<CheckRow> check_rows(const SceneNumbers& n, NormalModel model) {
  std::vector<CheckRow> rows = {
      {"Y* (effective Young's modulus)", n.Y_star, "Pa", ""},
      {"G* (effective shear modulus)", n.G_star, "Pa", ""},
      {"beta (damping from e)", n.beta, "-", ""},
      {"mean radius", n.R, "m", ""},
      {"particle mass (mean radius)", n.m, "kg", ""},
      {"particle weight", n.weight, "N", ""},
      {"resting overlap on the floor d_rest", n.d_rest, "m", "k_n(d) d = m g"},
      {"d_rest / R", n.d_rest / n.R, "-", ""},
      {"k_n (pair, at d_rest)", n.k_n, "N/m", ""},
      {"g_n (pair, at d_rest)", n.g_n, "kg/s", ""},
      {"k_t (pair, at d_rest)", n.k_t, "N/m", ""},
      {"Rayleigh time t_R (smallest particle)", n.t_R, "s", ""},
      {"dt / t_R", n.dt_over_t_R, "-", "keep below ~0.2-0.3"},
  };
  if (model == NormalModel::Hooke) {
    rows.push_back({"Hooke contact time (pair)", n.t_contact, "s", "independent of speed"});
  } else {
    char speed[64];
    std::snprintf(speed, sizeof speed, "impact speed %.6g m/s", n.impact_speed);
    rows.push_back({"Hertz contact time (pair, free fall through lz)", n.t_contact, "s", speed});
  }
  rows.push_back({"steps per contact", n.steps_per_contact, "-", ""});
  if (n.sjkr_force) {
    rows.push_back({"SJKR force at d_rest (pair)", *n.sjkr_force, "N", ""});
    rows.push_back(
        {"SJKR / weight", *n.sjkr_force / n.weight, "-", "k taken in J/m^3 as LIGGGHTS"});
  }
  if (n.vdw_force) {
    rows.push_back({"vdW force at h_min (pair)", *n.vdw_force, "N", ""});
    rows.push_back({"vdW at h_min / weight", *n.vdw_force / n.weight, "-", ""});
    rows.push_back(
        {"vdW jump at the cut-off gap", *n.vdw_jump, "N", "force cut (not shifted) there"});
    rows.push_back({"vdW jump / weight", *n.vdw_jump / n.weight, "-", ""});
  }
  rows.push_back({"box lx", n.lx, "m", ""});
  rows.push_back({"box ly", n.ly, "m", ""});
  rows.push_back({"box lz (height)", n.lz, "m", n.lz_given ? "given" : "from initial_porosity"});
  rows.push_back({"smallest radius", n.min_R, "m", ""});
  rows.push_back({"largest radius", n.max_R, "m", ""});
  rows.push_back({"steps to t_end", n.steps, "-", ""});
  rows.push_back({"cost (upper bound)", n.cost(), "particle-steps", "settling may stop it sooner"});
  return rows;
}
}  // namespace

CheckReport check_scene(const Scene& s, double lz, double mean_R, double min_R, double max_R,
                        std::size_t count) {
  CheckReport rep;
  rep.numbers = scene_numbers(s, lz, mean_R, min_R, max_R, count);
  rep.rows = check_rows(rep.numbers, s.contact.model);
  const MemoryEstimate mem =
      estimate_memory(s, double(count), lz, mean_R, max_R, !s.particles.initial_state.has_value());
  const MemoryLimit limit = memory_limit();
  rep.rows.push_back(
      {"memory (estimate)", mem.bytes(), "B",
       bytes_text(mem.bytes()) + "; limit " + bytes_text(limit.bytes) + " (" + limit.source + ")"});
  if (const TimeStepCheck c = time_step_check(s, min_R); c.verdict != TimeStepVerdict::Ok)
    rep.warnings.push_back(c.message);
  return rep;
}

}  // namespace cohpack
