#pragma once
// Derived quantities of a scene, for `cohpack check`: stiffness, damping, time scales, the
// strength of cohesion against weight, and the cost of the run.
#include <string>
#include <vector>

#include "sim/scene.hpp"

namespace cohpack {

struct CheckRow {
  std::string name;
  double value;
  std::string unit;
  std::string note;
};

struct CheckReport {
  std::vector<CheckRow> rows;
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
