#pragma once
// Step counts: how many steps of dt a duration takes, within what a run may count.
#include <cmath>
#include <cstdint>
#include <optional>

namespace cohpack {

// The most steps a run may take (run.t_end / run.dt), and the most between two frames
// (output.every / run.dt): 10^15. Up to it a step count is exact in a double (< 2^53), so
// step x dt, t_end / dt and the int64 step counters neither overflow nor lose a step, and it is
// far beyond any run (10^15 steps at 10^5 steps/s: 300 years). The scene loader refuses more.
inline constexpr std::int64_t kMaxSteps = 1'000'000'000'000'000;

// `duration` / `dt` rounded to the nearest integer (half away from zero, as std::llround) as the
// run counts steps, or nullopt when that is not a number in [0, kMaxSteps] (NaN, inf, negative,
// too large): never an out-of-range conversion.
inline std::optional<std::int64_t> step_count(double duration, double dt) {
  const double n = std::round(duration / dt);
  if (!(n >= 0 && n <= double(kMaxSteps))) return std::nullopt;
  return static_cast<std::int64_t>(n);
}

}  // namespace cohpack
