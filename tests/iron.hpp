// The paper's iron (Table 1), shared by the law tests.
#pragma once

#include "sim/material.hpp"

namespace cohpack {

inline Material iron() {
  Material m;
  m.density = 7870;           // [kg/m^3]
  m.youngs_modulus = 2e11;    // [Pa]
  m.poisson_ratio = 0.29;     // [-]
  m.restitution = 0.75;       // [-]
  m.friction = 0.42;          // [-]
  m.rolling_friction = 2e-4;  // [-]
  return m;
}

}  // namespace cohpack
