#include "sim/analysis.hpp"

#include "sim/text.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <numbers>
#include <numeric>
#include <sstream>

#include "sim/convert.hpp"
#include "sim/fileio.hpp"
#include "sim/state_io.hpp"

namespace cohpack::analysis {

namespace {

constexpr double kPi = std::numbers::pi;

// The most slices of a profile, bins of an RDF, columns of the bed height: 2^24, 128 MB of
// doubles. A bed needing more (a box of 1e300 m, or analyze --box for one) is refused by name.
constexpr std::size_t kMaxSlices = std::size_t(1) << 24;
constexpr const char* kBoxTooLarge =
    " (a box far larger than its particles: check box.lx/ly/lz, or analyze --box)";

// The slices [first, last] of n slices of height w from 0 that the interval [lo, hi] meets, or
// nullopt when it lies wholly below or above them (or is NaN).
struct SliceSpan {
  std::size_t first, last;
};
std::optional<SliceSpan> slices_spanned(double lo, double hi, double w, std::size_t n) {
  const double k0 = std::floor(lo / w), k1 = std::floor(hi / w);
  if (!(k1 >= 0.0 && k0 <= double(n - 1))) return std::nullopt;
  return SliceSpan{clamp_index(k0, n), clamp_index(k1, n)};
}

double sphere_volume(double R) {
  return 4.0 / 3.0 * kPi * R * R * R;
}

// sqrt(r^2 - x^2) without the cancellation of r^2 - x^2 near |x| = r (0 beyond).
double half_chord(double r, double x) {
  const double p = (r - x) * (r + x);
  return p > 0 ? std::sqrt(p) : 0.0;
}

// The volume of the ball of radius R about the origin beyond the plane x = d (0 <= d < R) with
// zl <= z <= zh [m^3]: the integral over z of the disk segment's area
// S = rho^2 acos(d / rho) - d sqrt(rho^2 - d^2), rho^2 = R^2 - z^2, which is F(zh) - F(zl) with
// F(z) = (R^2 z - z^3/3) acos(d/rho) - (2/3) d z w - (d/3)(3R^2 - d^2) asin(z/c)
//        + (2/3) R^3 atan(d z / (R w)),   c^2 = R^2 - d^2, w^2 = c^2 - z^2, |z| <= c.
// F(c) - F(-c) is the cap pi (R - d)^2 (2R + d) / 3.
double segment_volume(double R, double d, double zl, double zh) {
  const double c = half_chord(R, d);
  const double a = std::clamp(zl, -c, c), b = std::clamp(zh, -c, c);
  if (!(b > a)) return 0.0;
  // acos(d / rho) = atan2(w, d) and asin(z / c) = atan2(z, w) (rho^2 - d^2 = w^2): acos and asin
  // near 1 would turn a rounding of their argument into an error of its square root.
  const auto F = [&](double z) {
    const double w = half_chord(c, z);
    return (R * R * z - z * z * z / 3.0) * std::atan2(w, d) - (2.0 / 3.0) * d * z * w -
           (d / 3.0) * (3.0 * R * R - d * d) * std::atan2(z, w) +
           (2.0 / 3.0) * R * R * R * std::atan2(d * z, R * w);
  };
  return std::max(F(b) - F(a), 0.0);
}

// Area of the disk of radius r at the origin ∩ [0,a] x [0,b], a, b >= 0 [m^2].
double quadrant_area(double r, double a, double b) {
  a = std::min(a, r);
  b = std::min(b, r);
  if (a * a + b * b <= r * r) return a * b;
  // Here the corner (a, b) is outside: the circle crosses y = b at xs < a.
  const double xs = half_chord(r, b);
  // P(x) = integral_0^x sqrt(r^2 - t^2) dt = (x sqrt(r^2 - x^2) + r^2 asin(x/r)) / 2
  const auto P = [r](double x) {
    const double s = std::clamp(x / r, -1.0, 1.0);
    return 0.5 * (x * half_chord(r, x) + r * r * std::asin(s));
  };
  return b * xs + P(a) - P(xs);
}

// Signed integral_0^a integral_0^b of the disk indicator (odd in a and in b).
double signed_quadrant_area(double r, double a, double b) {
  const double q = quadrant_area(r, std::abs(a), std::abs(b));
  return ((a < 0) != (b < 0)) ? -q : q;
}

// Gauss-Kronrod 7-15 nodes on [-1, 1] (the non-negative half) and weights.
constexpr std::array<double, 8> kXgk = {
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.000000000000000000000000000000000};
constexpr std::array<double, 8> kWgk = {
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
// 7-point Gauss weights at kXgk[1], kXgk[3], kXgk[5], kXgk[7].
constexpr std::array<double, 4> kWg = {
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327};

// Adaptive bisection with the 7-15 rule; the error estimate is QUADPACK's qk15 one
// resasc min(1, (200 |K - G| / resasc)^1.5); an interval is also accepted once the estimate is
// down to the rounding level 50 eps integral |f|.
template <class F>
double gauss_kronrod_adaptive(const F& f, double a, double b, double tol, int depth) {
  const double c = 0.5 * (a + b), h = 0.5 * (b - a);
  std::array<double, 15> fv;
  fv[7] = f(c);
  for (int i = 0; i < 7; ++i) {
    fv[i] = f(c - h * kXgk[std::size_t(i)]);
    fv[14 - i] = f(c + h * kXgk[std::size_t(i)]);
  }
  double k = kWgk[7] * fv[7], g = kWg[3] * fv[7], kabs = kWgk[7] * std::abs(fv[7]);
  for (std::size_t i = 0; i < 7; ++i) {
    const double s = fv[i] + fv[14 - i];
    k += kWgk[i] * s;
    kabs += kWgk[i] * (std::abs(fv[i]) + std::abs(fv[14 - i]));
    if (i % 2 == 1) g += kWg[i / 2] * s;
  }
  const double mean = 0.5 * k;
  double asc = kWgk[7] * std::abs(fv[7] - mean);
  for (std::size_t i = 0; i < 7; ++i)
    asc += kWgk[i] * (std::abs(fv[i] - mean) + std::abs(fv[14 - i] - mean));
  k *= h;
  asc *= std::abs(h);
  kabs *= std::abs(h);
  double err = std::abs((k - g * h));
  if (asc != 0 && err != 0) err = asc * std::min(1.0, std::pow(200 * err / asc, 1.5));
  const double noise = 50 * std::numeric_limits<double>::epsilon() * kabs;  // rounding level
  if (!std::isfinite(k) || err <= std::max(tol, noise) || depth <= 0) return k;
  return gauss_kronrod_adaptive(f, a, c, 0.5 * tol, depth - 1) +
         gauss_kronrod_adaptive(f, c, b, 0.5 * tol, depth - 1);
}

// Calls f(i, j) for every unordered pair of the listed particles closer than cutoff (i, j are
// particle indices; each pair once). Uniform cells of width >= cutoff.
template <class F>
void for_each_pair_within(const Vec3Array& x, const std::vector<std::size_t>& idx, double cutoff,
                          const F& f) {
  const std::size_t n = idx.size();
  if (n < 2 || !(cutoff > 0)) return;
  Vec3 lo = x[idx[0]], hi = x[idx[0]];
  for (std::size_t k : idx) {
    lo = lo.cwiseMin(x[k]);
    hi = hi.cwiseMax(x[k]);
  }
  std::array<long, 3> dims{};
  Vec3 width;
  for (int a = 0; a < 3; ++a) {
    const double ext = hi[a] - lo[a];
    dims[a] = std::max(1L, clamp_index(std::floor(ext / cutoff), 101L));
    width[a] = ext > 0 ? ext / double(dims[a]) : 1.0;
  }
  const auto cell_of = [&](const Vec3& p, int a) {
    return clamp_index(std::floor((p[a] - lo[a]) / width[a]), dims[a]);
  };
  const std::size_t ncell = std::size_t(dims[0] * dims[1] * dims[2]);
  std::vector<std::uint32_t> start(ncell + 1, 0), items(n);
  std::vector<std::array<long, 3>> cell(n);
  for (std::size_t k = 0; k < n; ++k) {
    cell[k] = {cell_of(x[idx[k]], 0), cell_of(x[idx[k]], 1), cell_of(x[idx[k]], 2)};
    ++start[std::size_t((cell[k][2] * dims[1] + cell[k][1]) * dims[0] + cell[k][0]) + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t k = 0; k < n; ++k)
    items[fill[std::size_t((cell[k][2] * dims[1] + cell[k][1]) * dims[0] + cell[k][0])]++] =
        std::uint32_t(k);
  const double c2 = cutoff * cutoff;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& p = x[idx[k]];
    for (long dz = -1; dz <= 1; ++dz) {
      const long cz = cell[k][2] + dz;
      if (cz < 0 || cz >= dims[2]) continue;
      for (long dy = -1; dy <= 1; ++dy) {
        const long cy = cell[k][1] + dy;
        if (cy < 0 || cy >= dims[1]) continue;
        for (long dx = -1; dx <= 1; ++dx) {
          const long cx = cell[k][0] + dx;
          if (cx < 0 || cx >= dims[0]) continue;
          const std::size_t c = std::size_t((cz * dims[1] + cy) * dims[0] + cx);
          for (std::uint32_t e = start[c]; e < start[c + 1]; ++e) {
            const std::uint32_t q = items[e];
            if (q <= k) continue;
            const double r2 = (p - x[idx[q]]).squaredNorm();
            if (r2 < c2) f(idx[k], idx[q], r2);
          }
        }
      }
    }
  }
}

std::vector<std::size_t> all_indices(std::size_t n) {
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), std::size_t(0));
  return idx;
}

nlohmann::json opt_json(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json vec_json(const Vec3& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Geometry

double Aabb::volume() const {
  return empty() ? 0.0 : (hi.x() - lo.x()) * (hi.y() - lo.y()) * (hi.z() - lo.z());
}
bool Aabb::empty() const {
  return !(hi.x() > lo.x() && hi.y() > lo.y() && hi.z() > lo.z());
}

Aabb bed_box(const Box& box, double height) {
  return Aabb{Vec3::Zero(), Vec3(box.lx, box.ly, height)};
}

double circle_rect_area(double r, double x0, double x1, double y0, double y1) {
  if (!(r > 0) || !(x1 > x0) || !(y1 > y0)) return 0.0;
  const double A = signed_quadrant_area(r, x1, y1) - signed_quadrant_area(r, x0, y1) -
                   signed_quadrant_area(r, x1, y0) + signed_quadrant_area(r, x0, y0);
  return std::max(A, 0.0);
}

double sphere_slab_volume(double cz, double R, double z0, double z1) {
  const double zl = std::max(z0 - cz, -R), zh = std::min(z1 - cz, R);
  if (!(zh > zl) || !(R > 0)) return 0.0;
  // pi integral_p^q (R^2 - z^2) dz for 0 <= p < q <= R, in the distances from the pole
  // w = R - p, u = R - q: pi (w - u) [R (w + u) - (w^2 + w u + u^2) / 3], free of the
  // cancellation of R^2 z - z^3 / 3 for thin caps and slabs.
  const auto half = [R](double p, double q) {
    if (!(q > p)) return 0.0;
    const double w = R - p, u = R - q;
    return kPi * (w - u) * (R * (w + u) - (w * w + w * u + u * u) / 3.0);
  };
  return half(std::max(zl, 0.0), zh) + half(std::max(-zh, 0.0), -zl);
}

double sphere_box_volume(const Vec3& c, double R, const Aabb& box, double rel_tol) {
  if (!(R > 0) || box.empty()) return 0.0;
  const double x0 = box.lo.x() - c.x(), x1 = box.hi.x() - c.x();
  const double y0 = box.lo.y() - c.y(), y1 = box.hi.y() - c.y();
  const double zl = std::max(box.lo.z() - c.z(), -R), zh = std::min(box.hi.z() - c.z(), R);
  if (x0 >= R || x1 <= -R || y0 >= R || y1 <= -R || !(zh > zl)) return 0.0;
  if (x0 <= -R && x1 >= R && y0 <= -R && y1 >= R)
    return sphere_slab_volume(0.0, R, zl, zh);  // the disk never leaves the rectangle
  // The centre's column inside the rectangle and no vertical edge of the box through the sphere
  // (a sphere at a side wall, or an RDF shell reaching one or two walls): the parts beyond the
  // side planes are disjoint and each has a closed form (segment_volume), ~100x cheaper than the
  // quadrature below, which was most of an analysis's time.
  if (x0 < 0 && x1 > 0 && y0 < 0 && y1 > 0) {
    bool edge = false;
    for (double xa : {x0, x1})
      for (double ya : {y0, y1}) edge = edge || std::hypot(xa, ya) < R;
    if (!edge) {
      double V = sphere_slab_volume(0.0, R, zl, zh);
      for (const double d : {-x0, x1, -y0, y1})  // centre to side plane, > 0
        if (d < R) V -= segment_volume(R, d, zl, zh);
      return std::max(V, 0.0);
    }
  }
  // Heights where A(z) is not smooth: rho(z) = distance to an edge line or to a corner.
  std::vector<double> zs{zl, zh};
  const auto add_break = [&](double h) {
    if (h < R) {
      const double zb = half_chord(R, h);
      for (double z : {-zb, zb})
        if (z > zl && z < zh) zs.push_back(z);
    }
  };
  for (double h : {x0, x1, y0, y1}) add_break(std::abs(h));
  for (double xa : {x0, x1})
    for (double ya : {y0, y1}) add_break(std::hypot(xa, ya));
  std::sort(zs.begin(), zs.end());
  zs.erase(std::unique(zs.begin(), zs.end()), zs.end());
  const double tol = std::max(rel_tol, 1e-16) * sphere_volume(R) / double(zs.size() - 1);
  double V = 0;
  for (std::size_t p = 0; p + 1 < zs.size(); ++p) {
    const double a = zs[p], L = zs[p + 1] - zs[p];
    // z = a + L (3u^2 - 2u^3), dz = 6 L u (1 - u) du: endpoint (z - z_b)^(k/2) terms become smooth.
    const auto integrand = [&](double u) {
      const double z = a + L * u * u * (3.0 - 2.0 * u);
      const double rho = half_chord(R, z);
      return circle_rect_area(rho, x0, x1, y0, y1) * 6.0 * L * u * (1.0 - u);
    };
    V += gauss_kronrod_adaptive(integrand, 0.0, 1.0, tol, 30);
  }
  return V;
}

double particle_volume_in_box(const State& s, const Aabb& box, double rel_tol) {
  double V = 0;
  for (std::size_t i = 0; i < s.size(); ++i) V += sphere_box_volume(s.x[i], s.R[i], box, rel_tol);
  return V;
}

std::optional<double> porosity_in_box(const State& s, const Aabb& box) {
  if (box.empty()) return std::nullopt;
  return 1.0 - particle_volume_in_box(s, box) / box.volume();
}

// ---------------------------------------------------------------------------------------------
// Histograms

std::size_t Histogram::total() const {
  return std::accumulate(counts.begin(), counts.end(), std::size_t(0));
}

std::vector<double> Histogram::centres() const {
  std::vector<double> c(bins());
  for (std::size_t k = 0; k < bins(); ++k) c[k] = 0.5 * (edges[k] + edges[k + 1]);
  return c;
}

std::vector<double> Histogram::density() const {
  std::vector<double> d(bins(), 0.0);
  const double n = double(total());
  if (n == 0) return d;
  for (std::size_t k = 0; k < bins(); ++k)
    d[k] = double(counts[k]) / (n * (edges[k + 1] - edges[k]));
  return d;
}

Histogram histogram(const std::vector<double>& values, double lo, double hi, std::size_t bins) {
  Histogram h;
  if (bins == 0 || !(hi > lo)) return h;
  h.edges.resize(bins + 1);
  for (std::size_t k = 0; k <= bins; ++k) h.edges[k] = lo + (hi - lo) * double(k) / double(bins);
  h.edges.back() = hi;
  h.counts.assign(bins, 0);
  for (double v : values) {
    if (!(v >= lo)) {
      ++h.underflow;  // also NaN
    } else if (v > hi) {
      ++h.overflow;
    } else {
      ++h.counts[clamp_index(std::floor((v - lo) / (hi - lo) * double(bins)), bins)];
    }
  }
  return h;
}

Histogram histogram_from_zero(const std::vector<double>& values, std::size_t bins) {
  double hi = 0;
  for (double v : values)
    if (std::isfinite(v)) hi = std::max(hi, v);
  return histogram(values, 0.0, hi > 0 ? hi : 1.0, bins);
}

Histogram histogram_integers(const std::vector<int>& values) {
  int top = 0;
  for (int v : values) top = std::max(top, v);
  Histogram h;
  h.edges.resize(std::size_t(top) + 2);
  for (std::size_t k = 0; k < h.edges.size(); ++k) h.edges[k] = double(k) - 0.5;
  h.counts.assign(std::size_t(top) + 1, 0);
  for (int v : values) {
    if (v < 0)
      ++h.underflow;
    else
      ++h.counts[std::size_t(v)];
  }
  return h;
}

// ---------------------------------------------------------------------------------------------
// Coordination

std::vector<std::pair<std::size_t, std::size_t>> close_pairs(const State& s, double factor) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  const double cutoff = factor * 2.0 * s.max_radius();
  for_each_pair_within(s.x, all_indices(s.size()), cutoff,
                       [&](std::size_t i, std::size_t j, double r2) {
                         const double c = factor * (s.R[i] + s.R[j]);
                         if (r2 < c * c) out.emplace_back(std::min(i, j), std::max(i, j));
                       });
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<int> coordination_numbers(const State& s, double factor) {
  std::vector<int> z(s.size(), 0);
  for (const auto& [i, j] : close_pairs(s, factor)) {
    ++z[i];
    ++z[j];
  }
  return z;
}

std::optional<double> mean_of(const std::vector<int>& values, const std::vector<bool>& mask) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < values.size(); ++k)
    if (mask.empty() || (k < mask.size() && mask[k])) {
      sum += values[k];
      ++n;
    }
  return n ? std::optional<double>(sum / double(n)) : std::nullopt;
}

std::optional<double> mean_of(const std::vector<double>& values, const std::vector<bool>& mask) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < values.size(); ++k)
    if (mask.empty() || (k < mask.size() && mask[k])) {
      sum += values[k];
      ++n;
    }
  return n ? std::optional<double>(sum / double(n)) : std::nullopt;
}

std::vector<bool> centres_in(const State& s, const Aabb& box) {
  std::vector<bool> in(s.size(), false);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& p = s.x[i];
    in[i] = (p.array() >= box.lo.array()).all() && (p.array() <= box.hi.array()).all();
  }
  return in;
}

// ---------------------------------------------------------------------------------------------
// Bed height and porosity

BedHeight bed_height(const State& s, const Box& box, double cell) {
  BedHeight h;
  const auto columns = [cell](double l, const char* what) {
    return (cell > 0 && l > 0) ? std::max<std::size_t>(1, to_count(std::round(l / cell), kMaxSlices,
                                                                   what, kBoxTooLarge))
                               : 1;
  };
  h.nx = columns(box.lx, "bed height: columns along x (box lx / column width)");
  h.ny = columns(box.ly, "bed height: columns along y (box ly / column width)");
  to_count(double(h.nx) * double(h.ny), kMaxSlices, "bed height: columns (along x times y)",
           kBoxTooLarge);
  h.column_top.assign(h.nx * h.ny, 0.0);
  const double wx = box.lx / double(h.nx), wy = box.ly / double(h.ny);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double top = s.x[i].z() + s.R[i];
    h.max = std::max(h.max, top);
    const auto col = [](double x, double w, std::size_t n) {
      return clamp_index(w > 0 ? std::floor(x / w) : 0.0, n);
    };
    const std::size_t c = col(s.x[i].y(), wy, h.ny) * h.nx + col(s.x[i].x(), wx, h.nx);
    h.column_top[c] = std::max(h.column_top[c], top);
  }
  h.mean =
      std::accumulate(h.column_top.begin(), h.column_top.end(), 0.0) / double(h.column_top.size());
  return h;
}

Aabb core_box(const Box& box, double bed_height, double band_wall, double band_floor,
              double band_surface) {
  return Aabb{Vec3(band_wall, band_wall, band_floor),
              Vec3(box.lx - band_wall, box.ly - band_wall, bed_height - band_surface)};
}

PorosityProfile porosity_profile(const State& s, const Box& box, double dz, double top) {
  PorosityProfile p;
  if (!(dz > 0) || !(top > 0)) return p;
  const auto n = std::max<std::size_t>(
      1, to_count(std::ceil(top / dz - 1e-9), kMaxSlices,
                  "porosity profile: slices (bed height / slice height)", kBoxTooLarge));
  const double w = top / double(n);
  p.z_edges.resize(n + 1);
  for (std::size_t k = 0; k <= n; ++k) p.z_edges[k] = top * double(k) / double(n);
  std::vector<double> solid(n, 0.0);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double z = s.x[i].z(), R = s.R[i];
    const std::optional<SliceSpan> span = slices_spanned(z - R, z + R, w, n);
    for (std::size_t k = span ? span->first : 1; span && k <= span->last; ++k) {
      const Aabb slice{Vec3(0, 0, p.z_edges[k]), Vec3(box.lx, box.ly, p.z_edges[k + 1])};
      solid[k] += sphere_box_volume(s.x[i], R, slice);
    }
  }
  p.porosity.resize(n);
  for (std::size_t k = 0; k < n; ++k)
    p.porosity[k] = 1.0 - solid[k] / (box.lx * box.ly * (p.z_edges[k + 1] - p.z_edges[k]));
  return p;
}

// ---------------------------------------------------------------------------------------------
// RDF

std::vector<double> Rdf::r_centres() const {
  std::vector<double> r(g.size());
  for (std::size_t k = 0; k < g.size(); ++k) r[k] = 0.5 * (r_edges[k] + r_edges[k + 1]);
  return r;
}

std::vector<double> Rdf::r_over_d() const {
  std::vector<double> r = r_centres();
  for (double& v : r) v = mean_diameter > 0 ? v / mean_diameter : 0.0;
  return r;
}

Rdf radial_distribution(const State& s, const Aabb& bed, double r_max, std::size_t bins,
                        double rel_tol) {
  Rdf out;
  if (bins == 0 || !(r_max > 0)) return out;
  out.r_edges.resize(bins + 1);
  for (std::size_t k = 0; k <= bins; ++k) out.r_edges[k] = r_max * double(k) / double(bins);
  out.g.assign(bins, 0.0);
  out.pair_counts.assign(bins, 0);
  out.ideal_counts.assign(bins, 0.0);
  const std::vector<bool> in = centres_in(s, bed);
  std::vector<std::size_t> refs;
  double sumR = 0;
  for (std::size_t i = 0; i < s.size(); ++i)
    if (in[i]) {
      refs.push_back(i);
      sumR += s.R[i];
    }
  out.particles = refs.size();
  if (refs.empty() || bed.empty()) return out;
  out.mean_diameter = 2.0 * sumR / double(refs.size());
  out.number_density = double(refs.size()) / bed.volume();
  const double dr = r_max / double(bins);
  for_each_pair_within(s.x, refs, r_max, [&](std::size_t, std::size_t, double r2) {
    const auto k = std::size_t(std::sqrt(r2) / dr);
    if (k < bins) out.pair_counts[k] += 2;  // ordered pairs: each particle is a reference
  });
  // Ideal gas: the other N - 1 points uniform in the bed; expected count in the shell of
  // reference i = (N - 1) / V_bed x |shell ∩ bed|.
  const double rho_other = double(refs.size() - 1) / bed.volume();  // [1/m^3]
  std::vector<double> shell(bins, 0.0);
  for (std::size_t i : refs) {
    double V_prev = 0;
    for (std::size_t k = 1; k <= bins; ++k) {
      const double V = sphere_box_volume(s.x[i], out.r_edges[k], bed, rel_tol);
      shell[k - 1] += V - V_prev;
      V_prev = V;
    }
  }
  for (std::size_t k = 0; k < bins; ++k) {
    out.ideal_counts[k] = rho_other * shell[k];
    out.g[k] = out.ideal_counts[k] > 0 ? double(out.pair_counts[k]) / out.ideal_counts[k] : 0.0;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Forces

std::vector<double> net_contact_force_magnitudes(const State& s) {
  std::vector<double> f(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) f[i] = s.f[i].norm();
  return f;
}

std::vector<double> net_normal_forces(const std::vector<ContactRecord>& contacts,
                                      bool include_walls) {
  std::vector<double> f;
  for (const ContactRecord& c : contacts) {
    if (!(c.d > 0)) continue;
    if (c.j < 0 && !include_walls) continue;
    f.push_back(c.F_n - c.F_coh);
  }
  return f;
}

std::vector<double> normal_force_magnitudes(const std::vector<ContactRecord>& contacts,
                                            bool include_walls) {
  std::vector<double> f = net_normal_forces(contacts, include_walls);
  for (double& v : f) v = std::abs(v);
  return f;
}

ForceNetworkSplit force_network_split(const std::vector<double>& net_normal) {
  ForceNetworkSplit out;
  double load = 0;
  for (double f : net_normal) {
    if (f > 0) {
      ++out.compressive;
      load += f;
    } else if (f < 0) {
      ++out.tensile;
    }
  }
  if (out.compressive == 0) return out;
  out.mean_compressive = load / double(out.compressive);
  double strong_load = 0;
  for (double f : net_normal)
    if (f > out.mean_compressive) {
      ++out.strong;
      strong_load += f;
    }
  out.strong_fraction_contacts = double(out.strong) / double(out.compressive);
  out.strong_fraction_load = strong_load / load;
  return out;
}

Vec3 contact_force_on_i(const ContactRecord& c) {
  return (c.F_n - c.F_coh) * c.n + c.F_t;
}

Vec3 contact_point(const State& s, const ContactRecord& c) {
  if (c.j < 0) return c.point;
  const std::size_t j = std::size_t(c.j);
  return s.x[j] + (s.R[j] - 0.5 * c.d) * c.n;
}

ParticleStress particle_stress(const State& s, const std::vector<ContactRecord>& contacts) {
  ParticleStress out;
  out.sigma.assign(s.size(), Eigen::Matrix3d::Zero());
  out.pressure.assign(s.size(), 0.0);
  out.contact_force_sum.assign(s.size(), 0.0);
  for (const ContactRecord& c : contacts) {
    // A record naming a particle this state does not have (a stray contact list) adds nothing.
    if (c.i >= s.size() || (c.j >= 0 && std::size_t(c.j) >= s.size())) continue;
    const Vec3 f = contact_force_on_i(c);
    const Vec3 x_c = contact_point(s, c);
    const double load = std::abs(c.F_n - c.F_coh);
    out.sigma[c.i] += (x_c - s.x[c.i]) * f.transpose();
    out.contact_force_sum[c.i] += load;
    if (c.j >= 0) {
      const std::size_t j = std::size_t(c.j);
      out.sigma[j] -= (x_c - s.x[j]) * f.transpose();
      out.contact_force_sum[j] += load;
    }
  }
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double V = 4.0 / 3.0 * std::numbers::pi * s.R[i] * s.R[i] * s.R[i];
    out.sigma[i] /= V;
    out.pressure[i] = 0.0 - out.sigma[i].trace() / 3.0;  // +0, not -0, for a particle without load
  }
  return out;
}

Histogram normalised_histogram(const std::vector<double>& f, std::size_t bins, double x_max) {
  const std::optional<double> mean = mean_of(f);
  if (!mean || !(*mean > 0)) return {};
  std::vector<double> x(f.size());
  double top = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    x[k] = f[k] / *mean;
    top = std::max(top, x[k]);
  }
  return histogram(x, 0.0, x_max > 0 ? x_max : top, bins);
}

// ---------------------------------------------------------------------------------------------
// Rattlers, wall loads, fabric, force balance, stress profile

Rattlers find_rattlers(const State& s, const std::vector<ContactRecord>& contacts,
                       const RattlerRule& rule) {
  Rattlers out;
  const std::size_t N = s.size();
  out.force_bearing.assign(N, 0);
  out.rattler.assign(N, 0);
  double sum = 0;
  std::size_t touching = 0;
  for (const ContactRecord& c : contacts)
    if (c.d > 0) {
      sum += std::abs(c.F_n - c.F_coh);
      ++touching;
    }
  out.threshold = touching ? rule.force_fraction * sum / double(touching) : 0.0;
  std::vector<std::vector<std::uint32_t>> partners(rule.recursive ? N : 0);
  for (const ContactRecord& c : contacts) {
    if (!(c.d > 0) || !(std::abs(c.F_n - c.F_coh) > out.threshold)) continue;
    if (c.i >= N || (c.j >= 0 && std::size_t(c.j) >= N)) continue;  // a stray record
    ++out.force_bearing[c.i];
    if (c.j < 0) continue;
    const auto j = std::uint32_t(c.j);
    ++out.force_bearing[j];
    if (rule.recursive) {
      partners[c.i].push_back(j);
      partners[j].push_back(c.i);
    }
  }
  std::vector<int> left = out.force_bearing;  // the removal counts down a copy
  std::vector<std::uint32_t> removed;
  for (std::size_t i = 0; i < N; ++i)
    if (left[i] < rule.min_contacts) {
      out.rattler[i] = 1;
      removed.push_back(std::uint32_t(i));
    }
  if (rule.recursive)
    while (!removed.empty()) {
      const std::uint32_t i = removed.back();
      removed.pop_back();
      for (const std::uint32_t j : partners[i])
        if (!out.rattler[j] && --left[j] < rule.min_contacts) {
          out.rattler[j] = 1;
          removed.push_back(j);
        }
    }
  out.count = std::size_t(std::count(out.rattler.begin(), out.rattler.end(), std::uint8_t(1)));
  out.fraction = N ? double(out.count) / double(N) : 0.0;
  return out;
}

WallForces zero_wall_forces() {
  WallForces w;
  w.fill(Vec3::Zero());
  return w;
}

WallForces wall_forces(const std::vector<ContactRecord>& contacts) {
  WallForces w = zero_wall_forces();
  for (const ContactRecord& c : contacts) {
    if (c.j >= 0) continue;
    const std::int32_t k = -1 - c.j;
    if (k < 6) w[std::size_t(k)] -= contact_force_on_i(c);
  }
  return w;
}

Fabric fabric_of(const std::vector<Vec3>& normals) {
  Fabric f;
  f.contacts = normals.size();
  if (normals.empty()) return f;
  for (const Vec3& n : normals) f.tensor += n * n.transpose();
  f.tensor /= double(normals.size());
  const Eigen::Matrix3d a = 7.5 * (f.tensor - f.tensor.trace() / 3.0 * Eigen::Matrix3d::Identity());
  f.anisotropy = std::sqrt(1.5 * a.cwiseProduct(a).sum());
  return f;
}

Fabric pair_fabric(const std::vector<ContactRecord>& contacts) {
  std::vector<Vec3> n;
  for (const ContactRecord& c : contacts)
    if (c.j >= 0 && c.d > 0) n.push_back(c.n);
  return fabric_of(n);
}

Fabric pair_fabric(const State& s) {
  std::vector<Vec3> n;
  for (const auto& [i, j] : close_pairs(s, 1.0)) n.push_back((s.x[i] - s.x[j]).normalized());
  return fabric_of(n);
}

ForceBalance force_balance(const State& s, const Vec3& gravity) {
  ForceBalance b;
  for (std::size_t i = 0; i < s.size(); ++i) {
    b.residual += (s.f[i] + s.m[i] * gravity).norm();
    b.weight += s.m[i] * gravity.norm();
  }
  b.relative = b.weight > 0 ? b.residual / b.weight : 0.0;
  return b;
}

LayerWeights layer_weights(const State& s, const Box& box, double g_z, double top,
                           std::size_t layers) {
  LayerWeights out;
  if (layers == 0 || !(top > 0)) return out;
  out.h = top / double(layers);
  out.w.assign(layers, 0.0);
  const auto edge = [&](long k) { return top * double(k) / double(layers); };
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double z = s.x[i].z(), R = s.R[i];
    if (!(R > 0)) continue;
    const double density = s.m[i] / sphere_volume(R);
    const std::optional<SliceSpan> span = slices_spanned(z - R, z + R, out.h, layers);
    for (std::size_t k = span ? span->first : 1; span && k <= span->last; ++k)
      out.w[k] += density * sphere_slab_volume(z, R, edge(long(k)), edge(long(k) + 1));
  }
  const double scale = g_z / (box.lx * box.ly);
  for (double& w : out.w) w *= scale;
  return out;
}

std::vector<double> janssen_at_edges(const LayerWeights& w, double lambda) {
  const std::size_t layers = w.w.size();
  std::vector<double> sigma(layers + 1, 0.0);
  const double x = lambda * w.h;
  const double decay = std::exp(-x);
  const double mean = x > 0 ? -std::expm1(-x) / x : 1.0;  // of exp(-lambda s) over a layer
  for (std::size_t k = layers; k-- > 0;) sigma[k] = w.w[k] * mean + decay * sigma[k + 1];
  return sigma;
}

JanssenFit fit_janssen(const LayerWeights& w, const std::vector<std::size_t>& edge,
                       const std::vector<double>& sigma, double lambda_max) {
  JanssenFit fit;
  if (edge.empty() || edge.size() != sigma.size() || !(lambda_max > 0)) return fit;
  const auto cost = [&](double lambda) {
    const std::vector<double> J = janssen_at_edges(w, lambda);
    double sum = 0;
    for (std::size_t k = 0; k < edge.size(); ++k) {
      const double d = J[std::min(edge[k], J.size() - 1)] - sigma[k];
      sum += d * d;
    }
    return sum;
  };
  constexpr int kScan = 200;
  const double step = lambda_max / kScan;
  int best = 0;
  double best_cost = cost(0.0);
  for (int k = 1; k <= kScan; ++k)
    if (const double c = cost(step * k); c < best_cost) {
      best_cost = c;
      best = k;
    }
  // Golden section in the scan's bracket around the best value.
  double a = step * std::max(0, best - 1), b = step * std::min(kScan, best + 1);
  const double r = (std::sqrt(5.0) - 1) / 2;
  double x1 = b - r * (b - a), x2 = a + r * (b - a);
  double c1 = cost(x1), c2 = cost(x2);
  while (b - a > 1e-10 * lambda_max) {
    if (c1 < c2) {
      b = x2;
      x2 = x1;
      c2 = c1;
      x1 = b - r * (b - a);
      c1 = cost(x1);
    } else {
      a = x1;
      x1 = x2;
      c1 = c2;
      x2 = a + r * (b - a);
      c2 = cost(x2);
    }
  }
  fit.lambda = 0.5 * (a + b);
  double c = cost(fit.lambda);
  if (best_cost < c) {  // the bracket's edge (e.g. lambda = 0) was better
    fit.lambda = step * best;
    c = best_cost;
  }
  fit.rms = std::sqrt(c / double(edge.size()));
  return fit;
}

StressProfile stress_profile(const State& s, const ParticleStress& stress, const Box& box,
                             double dz, double top, double fit_below,
                             const std::optional<Vec3>& gravity,
                             const std::optional<double>& wall_friction) {
  StressProfile p;
  if (!(dz > 0) || !(top > 0) || stress.sigma.size() != s.size()) return p;
  const auto n = std::max<std::size_t>(
      1, to_count(std::ceil(top / dz - 1e-9), kMaxSlices,
                  "stress profile: slices (bed height / slice height)", kBoxTooLarge));
  const double width = top / double(n), A = box.lx * box.ly;
  p.z_edges.resize(n + 1);
  for (std::size_t k = 0; k <= n; ++k) p.z_edges[k] = top * double(k) / double(n);
  p.particles.assign(n, 0);
  p.sigma_zz.assign(n, 0.0);
  const double inf = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double z = s.x[i].z(), R = s.R[i], V = sphere_volume(R);
    ++p.particles[clamp_index(std::floor(z / width), n)];
    if (!(V > 0)) continue;
    // Shared by volume, so a layer of spheres cut by a slice boundary counts on both sides
    // (by centre, a bed's layering made neighbouring slices alternate by a factor of 2).
    const std::size_t k0 = clamp_index(std::floor((z - R) / width), n);
    const std::size_t k1 = clamp_index(std::floor((z + R) / width), n);
    for (std::size_t u = k0; u <= k1; ++u) {
      const double lo = u == 0 ? -inf : p.z_edges[u], hi = u + 1 == n ? inf : p.z_edges[u + 1];
      p.sigma_zz[u] += sphere_slab_volume(z, R, lo, hi) * stress.sigma[i](2, 2);
    }
  }
  for (std::size_t k = 0; k < n; ++k) p.sigma_zz[k] /= A * (p.z_edges[k + 1] - p.z_edges[k]);
  if (!gravity) return p;
  // Layers of a sixteenth of a slice: the slice centres are layer edges.
  constexpr std::size_t kHalf = 8;
  const LayerWeights w = layer_weights(s, box, gravity->z(), top, 2 * kHalf * n);
  std::vector<std::size_t> centre(n);
  for (std::size_t k = 0; k < n; ++k) centre[k] = (2 * k + 1) * kHalf;
  const std::vector<double> hydro = janssen_at_edges(w, 0.0);
  std::vector<std::size_t> fit_edges;
  std::vector<double> fit_sigma;
  p.hydrostatic.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    p.hydrostatic[k] = hydro[centre[k]];
    if (p.particles[k] > 0 && 0.5 * (p.z_edges[k] + p.z_edges[k + 1]) <= fit_below) {
      fit_edges.push_back(centre[k]);
      fit_sigma.push_back(p.sigma_zz[k]);
    }
  }
  if (fit_edges.empty() || !(fit_below > 0)) return p;
  // Up to a decay length of a hundredth of the bed: beyond it the profile is flat anyway.
  const JanssenFit fit = fit_janssen(w, fit_edges, fit_sigma, 100.0 / fit_below);
  p.janssen_lambda = fit.lambda;
  p.janssen_rms = fit.rms;
  p.fitted_slices = fit_edges.size();
  const std::vector<double> J = janssen_at_edges(w, fit.lambda);
  p.janssen.resize(n);
  for (std::size_t k = 0; k < n; ++k) p.janssen[k] = J[centre[k]];
  if (wall_friction && *wall_friction > 0)
    p.janssen_k = fit.lambda * A / (*wall_friction * 2.0 * (box.lx + box.ly));
  return p;
}

// ---------------------------------------------------------------------------------------------
// Whole analysis

AnalysisOptions run_analysis_options(const SolverParams& params, AnalysisOptions base) {
  base.gravity = params.gravity;
  base.wall_friction = params.material.friction;
  return base;
}

Analysis analyze(const State& s, const std::vector<ContactRecord>* contacts, const Box& box,
                 const AnalysisOptions& o) {
  Analysis a;
  a.options = o;
  a.particles = s.size();
  a.mean_radius = s.mean_radius();
  a.box = box;
  const double Rm = a.mean_radius, D = 2.0 * Rm;

  // porosity
  a.height = bed_height(s, box, o.column_cell * D);
  a.porosity_bulk = porosity_in_box(s, bed_box(box, a.height.mean));
  a.porosity_bulk_max = porosity_in_box(s, bed_box(box, a.height.max));
  a.core = core_box(box, a.height.mean, o.band_wall * Rm, o.band_floor * Rm, o.band_surface * Rm);
  a.porosity_core = porosity_in_box(s, a.core);
  // The profiles end at the bed's top, or at the lid when a particle is above it (one flung out
  // of the box in a failed run would stretch them to its height).
  const double profile_top = std::min(a.height.max, box.lz);
  a.profile = porosity_profile(s, box, o.profile_dz * D, profile_top);

  // coordination
  a.coordination = coordination_numbers(s, o.critical_factor);
  a.coordination_histogram = histogram_integers(a.coordination);
  a.coordination_mean = mean_of(a.coordination).value_or(0.0);
  if (!a.core.empty()) a.coordination_mean_core = mean_of(a.coordination, centres_in(s, a.core));
  const std::vector<int> touching = coordination_numbers(s, 1.0);
  a.coordination_mean_touching = mean_of(touching).value_or(0.0);
  a.touching_pairs = std::size_t(std::accumulate(touching.begin(), touching.end(), 0L) / 2);
  for (std::size_t i = 0; i < s.size(); ++i) {
    const Vec3& p = s.x[i];
    const double R = s.R[i];
    a.touching_wall_contacts += std::size_t(p.x() < R) + std::size_t(box.lx - p.x() < R) +
                                std::size_t(p.y() < R) + std::size_t(box.ly - p.y() < R) +
                                std::size_t(p.z() < R) + std::size_t(box.lz - p.z() < R);
  }

  // RDF
  if (D > 0) {
    const auto bins = std::max<std::size_t>(
        1, to_count(std::round(o.rdf_r_max / o.rdf_bin), kMaxSlices, "rdf: bins (r_max / bin)"));
    a.rdf = radial_distribution(s, bed_box(box, a.height.mean), o.rdf_r_max * D, bins);
  }

  // forces
  a.net_force = net_contact_force_magnitudes(s);
  a.net_force_mean = mean_of(a.net_force).value_or(0.0);
  a.net_force_histogram = histogram_from_zero(a.net_force, o.force_bins);
  if (contacts) {
    a.contact_forces_known = true;
    a.normal_force = normal_force_magnitudes(*contacts, o.contact_force_include_walls);
    a.contact_count = a.normal_force.size();
    a.normal_force_mean = mean_of(a.normal_force);
    a.normal_force_histogram = histogram_from_zero(a.normal_force, o.force_bins);
    a.net_normal = net_normal_forces(*contacts, o.contact_force_include_walls);
    a.network = force_network_split(a.net_normal);
    std::vector<double> compressive;
    for (double f : a.net_normal)
      if (f > 0) compressive.push_back(f);
    a.normal_force_pdf = normalised_histogram(compressive, o.force_bins, o.pdf_x_max);
    a.stress = particle_stress(s, *contacts);
    const double V_bed = box.lx * box.ly * a.height.mean;
    if (V_bed > 0) {
      Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
      for (std::size_t i = 0; i < s.size(); ++i)
        sum += (4.0 / 3.0 * std::numbers::pi * s.R[i] * s.R[i] * s.R[i]) * a.stress.sigma[i];
      a.stress_mean = sum / V_bed;
      a.pressure_mean = 0.0 - a.stress_mean->trace() / 3.0;
    }
    a.stress_profile = stress_profile(s, a.stress, box, o.stress_profile_dz * D, profile_top,
                                      a.height.mean, o.gravity, o.wall_friction);
    a.rattlers = find_rattlers(s, *contacts, o.rattlers);
    std::vector<bool> others(s.size());
    for (std::size_t i = 0; i < s.size(); ++i) others[i] = !a.rattlers.rattler[i];
    a.coordination_mean_without_rattlers = mean_of(a.coordination, others);
    constexpr std::array<int, 3> kBelow = {1, 2, 4};
    for (std::size_t k = 0; k < kBelow.size(); ++k) {
      RattlerRule rule = o.rattlers;
      rule.min_contacts = kBelow[k];
      a.rattler_fraction_below[k] = find_rattlers(s, *contacts, rule).fraction;
    }
    a.wall_force = wall_forces(*contacts);
    a.fabric = pair_fabric(*contacts);
  } else {
    a.contact_forces_known = false;
    a.contact_count =
        a.touching_pairs + (o.contact_force_include_walls ? a.touching_wall_contacts : 0);
    a.note =
        "no contact data: pair contact forces are unknown (they need a .vtp frame or a live run); "
        "contact_force.count is the geometric count of touching (d > 0) contacts";
    a.fabric = pair_fabric(s);
  }
  if (o.gravity) a.balance = force_balance(s, *o.gravity);
  return a;
}

nlohmann::json to_json(const Analysis& a) {
  using nlohmann::json;
  const AnalysisOptions& o = a.options;
  json core_box = nullptr;
  if (!a.core.empty()) core_box = {{"lo", vec_json(a.core.lo)}, {"hi", vec_json(a.core.hi)}};
  json out;
  out["particles"] = a.particles;
  out["mean_radius"] = a.mean_radius;
  out["porosity"] = {
      {"bulk", opt_json(a.porosity_bulk)},
      {"bulk_max_height", opt_json(a.porosity_bulk_max)},
      {"core", opt_json(a.porosity_core)},
      {"bed_height", a.height.mean},
      {"bed_height_max", a.height.max},
      {"columns", json::array({a.height.nx, a.height.ny})},
      {"core_box", core_box},
      {"definition",
       "1 - particle volume inside [0,lx]x[0,ly]x[0,H] (exact sphere-box) / (lx ly H); H = mean "
       "over a grid of columns (cell " +
           general(o.column_cell) +
           " mean diameters) of the highest particle top z+R of the particles centred in the "
           "column; bulk_max_height uses the highest top; core leaves out bands of " +
           general(o.band_wall) + "/" + general(o.band_floor) + "/" + general(o.band_surface) +
           " mean radii at the side walls/floor/free surface (null: empty core)"}};
  out["coordination"] = {
      {"mean", a.coordination_mean},
      {"mean_core", opt_json(a.coordination_mean_core)},
      {"mean_touching", a.coordination_mean_touching},
      {"critical_factor", o.critical_factor},
      {"touching_pairs", a.touching_pairs},
      {"touching_wall_contacts", a.touching_wall_contacts},
      {"definition",
       "number of particles j with |x_i - x_j| < critical_factor (R_i + R_j), walls not counted; "
       "mean over all particles (paper); mean_core: particles centred in the core box; "
       "mean_touching: critical_factor 1 (d > 0)"}};
  {
    json& c = out["coordination"];
    const RattlerRule& r = o.rattlers;
    c["rattler_rule"] = {{"force_fraction", r.force_fraction},
                         {"min_contacts", r.min_contacts},
                         {"recursive", r.recursive}};
    if (a.contact_forces_known) {
      c["rattlers"] = a.rattlers.count;
      c["rattler_fraction"] = a.rattlers.fraction;
      c["mean_without_rattlers"] = opt_json(a.coordination_mean_without_rattlers);
      c["rattler_fraction_below"] = {{"1", opt_json(a.rattler_fraction_below[0])},
                                     {"2", opt_json(a.rattler_fraction_below[1])},
                                     {"4", opt_json(a.rattler_fraction_below[2])}};
    } else {
      for (const char* k :
           {"rattlers", "rattler_fraction", "mean_without_rattlers", "rattler_fraction_below"})
        c[k] = nullptr;
    }
    c["rattler_definition"] =
        "a rattler has fewer than min_contacts force-bearing contacts, touching (d > 0) pair or "
        "wall contacts with |F_n - F_coh| > force_fraction x the mean over all touching "
        "contacts (recursive: rattlers taken out and their partners recounted until none is "
        "new); mean_without_rattlers: mean coordination of the others; rattler_fraction_below "
        "{k}: the same rule with min_contacts k (null: no contact data)";
  }
  out["net_contact_force"] = {
      {"mean_magnitude", a.net_force_known ? json(a.net_force_mean) : json(nullptr)},
      {"definition", "mean over the particles of |F_i|, F_i the sum of every force but gravity"}};
  out["contact_force"] = {
      {"mean_normal", opt_json(a.normal_force_mean)},
      {"count", a.contact_count},
      {"include_walls", o.contact_force_include_walls},
      {"source", a.contact_forces_known ? "contacts" : "geometry"},
      {"definition",
       "|F_n - F_coh| (normal law + SJKR/vdW attraction) of the touching (d > 0) contacts"}};
  if (a.contact_forces_known) {
    const ForceNetworkSplit& w = a.network;
    out["contact_force"]["compressive"] = w.compressive;
    out["contact_force"]["tensile"] = w.tensile;
    out["contact_force"]["mean_compressive"] = w.mean_compressive;
    out["contact_force"]["strong"] = w.strong;
    out["contact_force"]["strong_fraction_contacts"] = w.strong_fraction_contacts;
    out["contact_force"]["strong_fraction_load"] = w.strong_fraction_load;
    out["contact_force"]["network_definition"] =
        "net normal force f = F_n - F_coh (compression > 0); strong: f above the mean "
        "compressive force; fractions of the compressive contacts and of their load; "
        "contact_force_pdf.csv: P(f/<f>) of the compressive contacts";
  }
  if (a.stress_mean) {
    json rows = json::array();
    for (int r = 0; r < 3; ++r)
      rows.push_back({(*a.stress_mean)(r, 0), (*a.stress_mean)(r, 1), (*a.stress_mean)(r, 2)});
    out["stress"] = {
        {"mean_tensor", rows},
        {"mean_pressure", *a.pressure_mean},
        {"definition",
         "Love-Weber: sigma_i = (1/V_i) sum_c (x_c - x_i) (outer) f_c over i's contacts (pairs "
         "across a vdW gap and walls included), component [a][b] from (x_c - x_i)_a f_b; "
         "mean_tensor = "
         "sum_i V_i sigma_i / (lx ly H), H the bed height; tension positive, mean_pressure = "
         "-trace / 3 (compression positive) [Pa]"}};
  }
  if (a.stress_mean) {
    const StressProfile& p = a.stress_profile;
    out["stress"]["profile"] = {
        {"slices", p.sigma_zz.size()},
        {"slice_thickness",
         p.z_edges.size() > 1 ? json(p.z_edges[1] - p.z_edges[0]) : json(nullptr)},
        {"janssen_lambda", opt_json(p.janssen_lambda)},
        {"janssen_k", opt_json(p.janssen_k)},
        {"janssen_rms", opt_json(p.janssen_rms)},
        {"fitted_slices", p.fitted_slices},
        {"wall_friction", opt_json(o.wall_friction)},
        {"definition",
         "analysis/stress_profile.csv: sigma_zz of horizontal slices (sum V_ik sigma_i,zz / "
         "(lx ly dz), V_ik the part of particle i's volume in slice k), the hydrostatic sigma_zz "
         "g_z x "
         "(particle mass above the slice centre) / (lx ly), and Janssen's with the weight of "
         "each layer carried down with the loss exp(-lambda depth), lambda = mu_w K 2(lx+ly) / "
         "(lx ly) fitted (least squares) over the slices below the bed height; null: no "
         "gravity, or K without a wall friction [Pa, 1/m]"}};
  }
  if (a.wall_force) {
    json force = json::object();
    Vec3 total = Vec3::Zero();
    for (std::size_t w = 0; w < 6; ++w) {
      force[kWallNames[w]] = vec_json((*a.wall_force)[w]);
      total += (*a.wall_force)[w];
    }
    json walls = {{"force", force}, {"total", vec_json(total)}};
    walls["weight"] = nullptr;
    walls["floor_load"] = nullptr;
    walls["floor_load_over_weight"] = nullptr;
    walls["side_load_over_weight"] = nullptr;
    if (a.balance && o.gravity && o.gravity->norm() > 0) {
      const Vec3 down = o.gravity->normalized();
      double side = 0;
      for (std::size_t w = 0; w < 4; ++w) side += (*a.wall_force)[w].dot(down);
      const double floor = (*a.wall_force)[4].dot(down), weight = a.balance->weight;
      walls["weight"] = weight;
      walls["floor_load"] = floor;
      walls["floor_load_over_weight"] = weight > 0 ? json(floor / weight) : json(nullptr);
      walls["side_load_over_weight"] = weight > 0 ? json(side / weight) : json(nullptr);
    }
    walls["definition"] =
        "force of the bed on each wall (x0: x = 0, x1: x = lx, ..., z0: the floor, z1: z = lz), "
        "minus the sum of its contacts' forces on the particles (vdW across a gap included) "
        "[N]; floor_load: the floor's along gravity; side_load_over_weight: the four side "
        "walls' along gravity over the weight sum m_i |g| (null: no gravity)";
    out["walls"] = walls;
  } else {
    out["walls"] = nullptr;
  }
  {
    json rows = json::array();
    for (int r = 0; r < 3; ++r)
      rows.push_back({a.fabric.tensor(r, 0), a.fabric.tensor(r, 1), a.fabric.tensor(r, 2)});
    out["fabric"] = {
        {"tensor", rows},
        {"anisotropy", a.fabric.anisotropy},
        {"contacts", a.fabric.contacts},
        {"source", a.contact_forces_known ? "contacts" : "geometry"},
        {"definition",
         "F = <n (outer) n> over the touching (d > 0) pair contacts, n their unit normals; "
         "anisotropy a = sqrt(3/2 a':a'), a' = (15/2) dev(F): 0 isotropic, 7.5 all along one "
         "axis"}};
  }
  if (a.balance && a.net_force_known) {
    out["force_balance"] = {
        {"residual", a.balance->residual},
        {"weight", a.balance->weight},
        {"relative", a.balance->relative},
        {"definition",
         "sum_i |F_i + m_i g| [N] (0 at rest), F_i the net contact force; relative: over the "
         "weight sum_i m_i |g|"}};
  } else {
    out["force_balance"] = nullptr;
  }
  std::optional<double> peak;
  double gmax = 0;
  for (std::size_t k = 0; k < a.rdf.g.size(); ++k)
    if (a.rdf.g[k] > gmax) {
      gmax = a.rdf.g[k];
      peak = 0.5 * (a.rdf.r_edges[k] + a.rdf.r_edges[k + 1]) / a.rdf.mean_diameter;
    }
  out["rdf"] = {{"r_max", a.rdf.r_edges.empty() ? 0.0 : a.rdf.r_edges.back()},
                {"bins", a.rdf.g.size()},
                {"mean_diameter", a.rdf.mean_diameter},
                {"particles", a.rdf.particles},
                {"peak_g", gmax},
                {"peak_r_over_d", opt_json(peak)}};
  if (!a.note.empty()) out["note"] = a.note;
  return out;
}

nlohmann::json analysis_json(const State& s, const std::vector<ContactRecord>& contacts,
                             const Box& box, const AnalysisOptions& options) {
  return to_json(analyze(s, &contacts, box, options));
}

void write_histogram_csv(const std::filesystem::path& path, const Histogram& h,
                         const std::string& name) {
  const std::vector<double> c = h.centres(), d = h.density();
  write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(17);
    out << name << "_lo," << name << "_hi," << name << "_centre,count,density\n";
    for (std::size_t k = 0; k < h.bins(); ++k)
      out << h.edges[k] << ',' << h.edges[k + 1] << ',' << c[k] << ',' << h.counts[k] << ',' << d[k]
          << '\n';
  });
}

void write_rdf_csv(const std::filesystem::path& path, const Rdf& rdf) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(17);
    out << "r_lo_m,r_hi_m,r_m,r_over_d,g,pairs,ideal\n";
    const std::vector<double> r = rdf.r_centres(), rd = rdf.r_over_d();
    for (std::size_t k = 0; k < rdf.g.size(); ++k)
      out << rdf.r_edges[k] << ',' << rdf.r_edges[k + 1] << ',' << r[k] << ',' << rd[k] << ','
          << rdf.g[k] << ',' << rdf.pair_counts[k] << ',' << rdf.ideal_counts[k] << '\n';
  });
}

void write_porosity_profile_csv(const std::filesystem::path& path, const PorosityProfile& p) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(17);
    out << "z_lo_m,z_hi_m,z_m,porosity\n";
    for (std::size_t k = 0; k < p.porosity.size(); ++k)
      out << p.z_edges[k] << ',' << p.z_edges[k + 1] << ','
          << 0.5 * (p.z_edges[k] + p.z_edges[k + 1]) << ',' << p.porosity[k] << '\n';
  });
}

void write_stress_profile_csv(const std::filesystem::path& path, const StressProfile& p) {
  write_file_atomic(path, [&](std::ostream& out) {
    out << std::setprecision(17);
    out << "z_lo_m,z_hi_m,z_m,particles,sigma_zz_Pa,hydrostatic_Pa,janssen_Pa\n";
    for (std::size_t k = 0; k < p.sigma_zz.size(); ++k) {
      out << p.z_edges[k] << ',' << p.z_edges[k + 1] << ','
          << 0.5 * (p.z_edges[k] + p.z_edges[k + 1]) << ',' << p.particles[k] << ','
          << p.sigma_zz[k] << ',';
      if (k < p.hydrostatic.size()) out << p.hydrostatic[k];
      out << ',';
      if (k < p.janssen.size()) out << p.janssen[k];
      out << '\n';
    }
  });
}

void write_analysis_csvs(const Analysis& a, const std::filesystem::path& dir) {
  ensure_directory(dir);
  write_histogram_csv(dir / "coordination.csv", a.coordination_histogram, "coordination");
  write_rdf_csv(dir / "rdf.csv", a.rdf);
  write_porosity_profile_csv(dir / "porosity_profile.csv", a.profile);
  if (a.net_force_known)
    write_histogram_csv(dir / "net_contact_force.csv", a.net_force_histogram, "net_force_N");
  if (a.contact_forces_known) {
    write_histogram_csv(dir / "contact_force.csv", a.normal_force_histogram, "normal_force_N");
    write_histogram_csv(dir / "contact_force_pdf.csv", a.normal_force_pdf, "f_over_mean");
    if (!a.stress_profile.sigma_zz.empty())
      write_stress_profile_csv(dir / "stress_profile.csv", a.stress_profile);
  }
}

Analysis analyze_state_csv(const std::filesystem::path& csv, double density, const Box& box,
                           const AnalysisOptions& options) {
  const State s = read_state_csv(csv, density);
  bool has_f = false;
  {
    std::ifstream in(csv);
    std::string header, cell;
    std::getline(in, header);
    std::istringstream cells(header);
    int found = 0;
    while (std::getline(cells, cell, ',')) {
      const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
      const std::string name = b == std::string::npos ? "" : cell.substr(b, e - b + 1);
      found += int(name == "fx" || name == "fy" || name == "fz");
    }
    has_f = found == 3;
  }
  Analysis a = analyze(s, nullptr, box, options);
  if (!has_f) {
    a.net_force_known = false;
    a.balance.reset();  // it needs the net forces
    a.note += "; the state has no fx,fy,fz columns: net contact forces are unknown";
  }
  return a;
}

}  // namespace cohpack::analysis
