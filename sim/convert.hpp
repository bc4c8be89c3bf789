#pragma once
// Computed doubles turned into counts and indices. Every such conversion goes through these: a
// double beyond the integer's range (a box of 1e300 m, a particle flung to 1e293 m, a NaN) makes
// the plain cast undefined behaviour, which crashed the analysis and the neighbour grid. Here it
// is an error naming the quantity (a count), or the end bin (an index).
#include <cmath>
#include <concepts>
#include <cstddef>
#include <string>
#include <string_view>

#include "sim/fileio.hpp"
#include "sim/text.hpp"

namespace cohpack {

// A count computed from the input (cells of a box, slices of a bed) that no integer of its kind
// holds, or more than cohpack allows: the input is out of range (exit 2, as other bad input).
class RangeError : public InputError {
 public:
  using InputError::InputError;
};

// `value`, a whole number computed as a double (the floor, ceil or round of a ratio), as an Int
// in [0, max]; else RangeError "WHAT = VALUE: expected a count in [0, MAX]" + `why`. `what`
// names the quantity and what it was computed from (e.g. "neighbour grid cells along z
// (box.lz / cell)"), `why` may say which input to change.
template <std::integral Int>
Int to_count(double value, Int max, std::string_view what, std::string_view why = {}) {
  // Below double(max) + 1 the truncation is at most max, also where double(max) is rounded
  // (max = 2^63 - 1 becomes 2^63, itself out of range). NaN fails the comparison.
  if (!(value >= 0.0 && value < double(max) + 1.0))
    throw RangeError(std::string(what) + " = " + general(value) + ": expected a count in [0, " +
                     std::to_string(max) + "]" + std::string(why));
  return static_cast<Int>(value);
}

// `k` (a bin index computed as a double, e.g. floor(x / width)) clamped to [0, n - 1], n >= 1:
// a value beyond either end (a particle outside the box, +-inf) falls in the end bin. NaN, only
// in the state of a run that failed on it, falls in bin 0.
template <std::integral Int>
Int clamp_index(double k, Int n) {
  if (!(k > 0.0)) return 0;
  const double last = double(n - 1);
  return k >= last ? n - 1 : static_cast<Int>(k);
}

}  // namespace cohpack
