#pragma once
// Material constants and the named mixing functions that turn two partners into pair constants.
namespace cohpack {

struct Material {
  double density = 0;           // rho [kg/m^3]
  double youngs_modulus = 0;    // Y [Pa]
  double poisson_ratio = 0;     // nu [-]
  double restitution = 0;       // e [-], in (0, 1]
  double friction = 0;          // mu_s [-]
  double rolling_friction = 0;  // mu_r [-]
};

// R* = R_i R_j / (R_i + R_j) [m]
double effective_radius(double R_i, double R_j);
// m* = m_i m_j / (m_i + m_j) [kg]
double effective_mass(double m_i, double m_j);
// Y* = 1 / ((1 - nu_i^2)/Y_i + (1 - nu_j^2)/Y_j) [Pa]
double effective_youngs_modulus(const Material& a, const Material& b);
// G* = 1 / (2(2 - nu_i)(1 + nu_i)/Y_i + 2(2 - nu_j)(1 + nu_j)/Y_j) [Pa]
double effective_shear_modulus(const Material& a, const Material& b);
// beta = ln(e) / sqrt(ln(e)^2 + pi^2) [-], negative for e < 1, 0 for e = 1
double damping_beta(double e);
// m = rho 4/3 pi R^3 [kg]
double sphere_mass(double rho, double R);
// I = 0.4 m R^2 [kg m^2]
double sphere_inertia(double m, double R);

}  // namespace cohpack
