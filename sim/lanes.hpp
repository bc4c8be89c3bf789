#pragma once
// One contact, or kLanes contacts at once. The contact laws are templates over the number type:
// S = double with V = Vec3 for one contact, S = Pack with V = PackVec3 for a batch of contacts in
// the pair loop (one instruction per operation for all lanes). The helpers below are the only
// operations the laws use, and both versions perform the same IEEE operations in the same order,
// so a lane's result is bit-identical to the single-contact result (tests/test_lanes.cpp).
// Conditions are selects (choose), not branches: both values are computed, the one not taken
// may be inf or NaN.
#include <cmath>
#include <cstdint>
#include <cstring>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

#include "sim/types.hpp"

namespace cohpack {

constexpr int kLanes = 8;
using Pack = double __attribute__((vector_size(8 * kLanes)));
using PackMask = std::int64_t __attribute__((vector_size(8 * kLanes)));

struct PackVec3 {
  Pack x, y, z;
};
inline PackVec3 operator+(const PackVec3& a, const PackVec3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline PackVec3 operator-(const PackVec3& a, const PackVec3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline PackVec3 operator*(const Pack& s, const PackVec3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline PackVec3 operator*(const PackVec3& a, const Pack& s) {
  return {a.x * s, a.y * s, a.z * s};
}
inline PackVec3 operator*(double s, const PackVec3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline PackVec3 operator*(const PackVec3& a, double s) {
  return {a.x * s, a.y * s, a.z * s};
}

// Eigen's order: (a0 b0 + a1 b1) + a2 b2.
inline double dot(const Vec3& a, const Vec3& b) {
  return a.dot(b);
}
inline Pack dot(const PackVec3& a, const PackVec3& b) {
  return (a.x * b.x + a.y * b.y) + a.z * b.z;
}
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return a.cross(b);
}
inline PackVec3 cross(const PackVec3& a, const PackVec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

inline double root(double a) {
  return std::sqrt(a);
}
inline Pack root(const Pack& a) {
  Pack r;
  for (int l = 0; l < kLanes; ++l) r[l] = __builtin_sqrt(a[l]);
  return r;
}
// |a| (fabs: clears the sign bit, also of -0 and NaN).
inline double magnitude(double a) {
  return std::abs(a);
}
inline Pack magnitude(const Pack& a) {
  PackMask bits;
  std::memcpy(&bits, &a, sizeof bits);
  bits &= INT64_MAX;
  Pack r;
  std::memcpy(&r, &bits, sizeof r);
  return r;
}

inline double choose(bool c, double a, double b) {
  return c ? a : b;
}
inline Vec3 choose(bool c, const Vec3& a, const Vec3& b) {
  return Vec3(c ? a.x() : b.x(), c ? a.y() : b.y(), c ? a.z() : b.z());
}
inline Pack choose(const PackMask& c, const Pack& a, const Pack& b) {
  return c ? a : b;
}
inline PackVec3 choose(const PackMask& c, const PackVec3& a, const PackVec3& b) {
  return {c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z};
}

// Lane l gets base[Stride * idx[l]] (idx: kLanes indices). Plain loads, not the AVX-512 gather
// instruction, which they beat in the solver (bench/README.md, "Queue in reach first").
template <int Stride>
inline Pack gather(const double* base, const std::uint32_t* idx) {
  Pack r;
  for (int l = 0; l < kLanes; ++l) r[l] = base[std::size_t(Stride) * idx[l]];
  return r;
}
// Fields 0..Count-1 (Count <= 4) of the records of Stride doubles at base + Stride * idx[l]:
// out[c][l] = base[Stride * idx[l] + c]. With AVX-512 one load per record and a 4x8 transpose
// (4 shuffles to pair the halves, 4 unpacks, up to 4 permutes) instead of a load and an insert
// per lane and field; it only moves the bits. The loads are masked to the Count fields, so the last
// record of an array is not read past.
template <int Stride, int Count>
inline void gather_fields(const double* base, const std::uint32_t* idx, Pack* out) {
  static_assert(Count >= 1 && Count <= 4 && Count <= Stride);
#ifdef __AVX512F__
  using Quad = double __attribute__((vector_size(32)));
  const auto row = [&](int l) {
    return Quad(
        _mm256_maskz_loadu_pd(__mmask8((1u << Count) - 1u), base + std::size_t(Stride) * idx[l]));
  };
  // Vector shuffles rather than the shuffle intrinsics: GCC 12 warns falsely about those
  // (maybe-uninitialized, once per use).
  const auto pair = [&](int l) {  // records l and l + 4 in the two halves
    return __builtin_shufflevector(row(l), row(l + 4), 0, 1, 2, 3, 4, 5, 6, 7);
  };
  const Pack r0 = pair(0), r1 = pair(1), r2 = pair(2), r3 = pair(3);
  // t0 = (a0.0 a1.0 a0.2 a1.2 | a4.0 a5.0 a4.2 a5.2), t1 the same with fields 1 and 3, t2 and t3
  // the same of records 2, 3, 6, 7.
  const Pack t0 = __builtin_shufflevector(r0, r1, 0, 8, 2, 10, 4, 12, 6, 14);
  const Pack t1 = __builtin_shufflevector(r0, r1, 1, 9, 3, 11, 5, 13, 7, 15);
  const Pack t2 = __builtin_shufflevector(r2, r3, 0, 8, 2, 10, 4, 12, 6, 14);
  const Pack t3 = __builtin_shufflevector(r2, r3, 1, 9, 3, 11, 5, 13, 7, 15);
  const Pack f[4] = {__builtin_shufflevector(t0, t2, 0, 1, 8, 9, 4, 5, 12, 13),
                     __builtin_shufflevector(t1, t3, 0, 1, 8, 9, 4, 5, 12, 13),
                     __builtin_shufflevector(t0, t2, 2, 3, 10, 11, 6, 7, 14, 15),
                     __builtin_shufflevector(t1, t3, 2, 3, 10, 11, 6, 7, 14, 15)};
  for (int c = 0; c < Count; ++c) out[c] = f[c];
#else
  for (int c = 0; c < Count; ++c) out[c] = gather<Stride>(base + c, idx);
#endif
}
// Lane l gets a[idx[l]] of an array of Vec3.
inline PackVec3 gather3(const Vec3* a, const std::uint32_t* idx) {
  Pack f[3];
  gather_fields<3, 3>(a->data(), idx, f);
  return {f[0], f[1], f[2]};
}

// The vector type that goes with a number type.
template <class S>
struct Lanes;
template <>
struct Lanes<double> {
  using V = Vec3;
  static Vec3 zero3() { return Vec3::Zero(); }
};
template <>
struct Lanes<Pack> {
  using V = PackVec3;
  static PackVec3 zero3() { return {Pack{}, Pack{}, Pack{}}; }
};

}  // namespace cohpack
