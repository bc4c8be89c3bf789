#include "sim/material.hpp"

#include <cmath>
#include <numbers>

namespace cohpack {

double effective_radius(double R_i, double R_j) {
  return R_i * R_j / (R_i + R_j);
}
double effective_mass(double m_i, double m_j) {
  return m_i * m_j / (m_i + m_j);
}

double effective_youngs_modulus(const Material& a, const Material& b) {
  return 1.0 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}

double effective_shear_modulus(const Material& a, const Material& b) {
  const auto term = [](const Material& m) {
    return 2 * (2 - m.poisson_ratio) * (1 + m.poisson_ratio) / m.youngs_modulus;
  };
  return 1.0 / (term(a) + term(b));
}

double damping_beta(double e) {
  const double l = std::log(e);
  return l / std::sqrt(l * l + std::numbers::pi * std::numbers::pi);
}

double sphere_mass(double rho, double R) {
  return rho * 4.0 / 3.0 * std::numbers::pi * R * R * R;
}
double sphere_inertia(double m, double R) {
  return 0.4 * m * R * R;
}

}  // namespace cohpack
