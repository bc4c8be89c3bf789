#pragma once
// Seeded random numbers with transforms written out here, so a seed gives the same bed with any
// standard library (std::*_distribution are implementation-defined).
#include <cstdint>
#include <random>

namespace cohpack {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  double uniform();                      // [0, 1)
  double uniform(double lo, double hi);  // [lo, hi)
  double normal();                       // standard normal (Box-Muller)
  std::uint64_t below(std::uint64_t n);  // integer in [0, n)

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

}  // namespace cohpack
