#pragma once
// Derived quantities of a scene, for `cohpack check`: stiffness, damping, time scales, the
// strength of cohesion against weight, and the cost of the run.
#include <optional>
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace cohpack {

// The derived quantities of a scene for a pair of mean particles (radius R) and one on the floor,
// typed: code reads these fields; the rows below are only their display.
struct SceneNumbers {
  double Y_star = 0;        // effective Young's modulus [Pa]
  double G_star = 0;        // effective shear modulus [Pa]
  double beta = 0;          // damping coefficient from the restitution [-]
  double R = 0;             // mean radius [m]
  double m = 0;             // mass of a mean particle [kg]
  double weight = 0;        // m g [N]
  double d_rest = 0;        // resting overlap on the floor, k_n(d) d = m g [m]
  double k_n = 0;           // pair normal stiffness at d_rest [N/m]
  double g_n = 0;           // pair normal damping at d_rest [kg/s]
  double k_t = 0;           // pair tangential stiffness at d_rest [N/m]
  double t_R = 0;           // Rayleigh time of the smallest particle [s]
  double dt_over_t_R = 0;   // [-]
  double t_contact = 0;     // pair contact time: Hooke's, or Hertz's at impact_speed [s]
  double impact_speed = 0;  // free fall through the box height [m/s]
  double steps_per_contact = 0;
  std::optional<double> sjkr_force;  // SJKR at d_rest (pair) [N], with cohesion "sjkr"
  std::optional<double> vdw_force;   // vdW at h_min (pair) [N], with van_der_waals
  std::optional<double> vdw_jump;    // vdW at the cut-off gap (pair), where it is cut [N]
  double lx = 0, ly = 0, lz = 0;     // the box [m]
  bool lz_given = false;             // lz from the scene, not from initial_porosity
  double min_R = 0, max_R = 0;       // [m]
  double steps = 0;                  // steps to t_end, as the run counts them
  double particles = 0;
  double cost() const { return steps * particles; }  // particle-steps, an upper bound
};

struct CheckRow {
  std::string name;
  double value;
  std::string unit;
  std::string note;
};

struct CheckReport {
  SceneNumbers numbers;
  std::vector<CheckRow> rows;  // `cohpack check`'s table of the numbers
  std::vector<std::string> warnings;
};

// Rayleigh time t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = Y / (2 (1 + nu)) [s].
double rayleigh_time(double R, const Material& m);
// Hertz contact duration of a head-on elastic pair impact at speed v:
// t_c = 2.87 (m*^2 / (R* Y*^2 v))^(1/5) [s].
double hertz_contact_time(double R_star, double m_star, double Y_star, double v);

// dt against the Rayleigh time of the smallest particle: above 30% a warning, above 50% the run
// is refused (exit 3) unless the user insists.
enum class TimeStepVerdict { Ok, Warn, Refuse };
struct TimeStepCheck {
  double ratio = 0;  // dt / t_R
  TimeStepVerdict verdict = TimeStepVerdict::Ok;
  std::string message;
};
TimeStepCheck time_step_check(const Scene& scene, double min_R);

// lz: the box height in use (given, or from initial_porosity and the drawn radii).
CheckReport check_scene(const Scene& scene, double lz, double mean_R, double min_R, double max_R,
                        std::size_t count);

}  // namespace cohpack
