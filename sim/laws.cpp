#include "sim/laws.hpp"

#include <algorithm>
#include <numbers>

namespace cohpack {

double hooke_stiffness(double R_star, double m_star, double Y_star, double v_ch) {
  return std::pow(16.0 / 15.0 * std::sqrt(R_star) * Y_star, 0.8) *
         std::pow(m_star * v_ch * v_ch, 0.2);
}

double hooke_damping(double m_star, double k_n, double beta) {
  // beta^2 = ln^2 e / (ln^2 e + pi^2), so this is the paper's sqrt(4 m* k_n / (1 + pi^2/ln^2 e)).
  return std::sqrt(4.0 * m_star * k_n * beta * beta);
}

void set_pair_constants(PairParams& p) {
  p.k_hooke = hooke_stiffness(p.R_star, p.m_star, p.Y_star, p.v_ch);
  p.g_hooke = hooke_damping(p.m_star, p.k_hooke, p.beta);
  const double damp = -2.0 * std::sqrt(5.0 / 6.0) * p.beta;
  p.c_gn = damp * std::sqrt(2.0 * p.Y_star * p.m_star);
  p.c_gt = damp * std::sqrt(8.0 * p.G_star * p.m_star);
}

}  // namespace cohpack
