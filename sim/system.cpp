#include "sim/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

// The hot loops are flattened: every law, Eigen expression and the composition is inlined, so
// the per-pair temporaries live in registers. Not in sanitizer builds: there flattening made this
// file take over 20 minutes and 4 GB to compile (under 2 minutes without), and inlining does not
// change what the sanitizers check.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define COHPACK_FLATTEN
#else
#define COHPACK_FLATTEN __attribute__((flatten))
#endif

namespace cohpack {

namespace {
using clock = std::chrono::steady_clock;
double seconds(clock::duration d) {
  return std::chrono::duration<double>(d).count();
}
// True unless the spring energy and all of xi are +-0: one branch on the OR of their bits with
// the signs masked off (a pair that never touched costs a few instructions).
inline bool has_history(double E, const Vec3& xi) {
  std::uint64_t b[4];
  std::memcpy(&b[0], &E, 8);
  std::memcpy(&b[1], xi.data(), 24);
  return ((b[0] | b[1] | b[2] | b[3]) << 1) != 0;
}
}  // namespace

std::array<Wall, 6> box_walls(const Box& box) {
  return {Wall{0, 0.0, +1.0},    Wall{0, box.lx, -1.0}, Wall{1, 0.0, +1.0},
          Wall{1, box.ly, -1.0}, Wall{2, 0.0, +1.0},    Wall{2, box.lz, -1.0}};
}

System::System(SolverParams params, State state)
    : params_(std::move(params)),
      state_(std::move(state)),
      walls_(box_walls(params_.box)),
      pair_model_(make_contact_model(params_.normal, params_.sjkr, params_.vdw, params_.rolling)),
      wall_model_(make_contact_model(params_.normal, params_.sjkr && params_.wall_sjkr,
                                     params_.vdw && params_.wall_vdw, params_.rolling)) {
  const Material& mat = params_.material;
  base_.Y_star = effective_youngs_modulus(mat, mat);
  base_.G_star = effective_shear_modulus(mat, mat);
  base_.beta = damping_beta(mat.restitution);
  base_.mu = mat.friction;
  base_.mu_r = mat.rolling_friction;
  base_.v_ch = params_.v_ch;
  base_.k_coh = params_.k_coh;
  base_.vdw = params_.vdw_params;
  if (params_.skin <= 0) params_.skin = 0.5 * state_.mean_radius();
  threads_ = std::max(1, params_.threads);
  nlist_.configure(params_.vdw ? params_.vdw_params.cutoff : 0.0, params_.skin);
  wall_xi_.assign(6 * state_.size(), Vec3::Zero());
  wall_energy_.assign(6 * state_.size(), 0.0);
  rebuild_list();
  compute_forces();
}

SystemSnapshot System::snapshot() const {
  SystemSnapshot snap;
  snap.state = state_;
  snap.list_start = nlist_.start;
  snap.list_j = nlist_.j;
  snap.list_xi = nlist_.xi;
  snap.list_energy = nlist_.spring_energy;
  snap.x_at_build = nlist_.positions_at_build();
  snap.list_builds = nlist_.builds();
  snap.wall_xi = wall_xi_;
  snap.wall_energy = wall_energy_;
  snap.E_diss = E_diss_;
  snap.W_coh = W_coh_;
  snap.steps = steps_;
  snap.touching = touching_;
  snap.max_overlap_ratio = max_overlap_ratio_;
  return snap;
}

void System::restore(const SystemSnapshot& snap) {
  state_ = snap.state;
  nlist_.start = snap.list_start;
  nlist_.j = snap.list_j;
  nlist_.xi = snap.list_xi;
  nlist_.spring_energy = snap.list_energy;
  nlist_.restore(snap.x_at_build, snap.list_builds);
  wall_xi_ = snap.wall_xi;
  wall_energy_ = snap.wall_energy;
  E_diss_ = snap.E_diss;
  W_coh_ = snap.W_coh;
  steps_ = snap.steps;
  touching_ = std::size_t(snap.touching);
  max_overlap_ratio_ = snap.max_overlap_ratio;
  // Thread split, near-wall list and pair constants follow from the restored list.
  split_build_ = -1;
  pair_split_.clear();
}

PairParams System::pair_params(std::size_t i, std::size_t j) const {
  PairParams p = base_;
  p.R_star = effective_radius(state_.R[i], state_.R[j]);
  p.m_star = effective_mass(state_.m[i], state_.m[j]);
  set_pair_constants(p);
  return p;
}

PairParams System::wall_params(std::size_t i) const {
  PairParams p = base_;
  p.R_star = state_.R[i];
  p.m_star = state_.m[i];
  set_pair_constants(p);
  return p;
}

void System::cache_pair_constants() {
  // pair_forces_batched marks queued entries with the top bit of their index.
  if (nlist_.pair_count() >= (std::size_t(1) << 31))
    throw std::length_error("the neighbour list has 2^31 or more pairs");
  pair_const_.resize(nlist_.pair_count());
  for (std::size_t i = 0; i < state_.size(); ++i)
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k)
      pair_const_[k] = constants_of(pair_params(i, nlist_.j[k]));
  // Always, not only when the size changes: a re-order or a restored snapshot permutes particles.
  wall_const_.resize(state_.size());
  for (std::size_t i = 0; i < state_.size(); ++i) wall_const_[i] = constants_of(wall_params(i));
}

// Flattened (COHPACK_FLATTEN: GCC had left tangential_history and the cross products as calls,
// a third of the pair time).
template <class Model, bool Record>
COHPACK_FLATTEN void System::pair_forces(std::size_t i_begin, std::size_t i_end, Vec3* f, Vec3* t,
                                         ThreadTally& tally) {
  if constexpr (!Record) {
    pair_forces_batched<Model>(i_begin, i_end, f, t, tally);
    return;
  }
  const State& s = state_;
  const double dt = params_.dt;
  const double list_reach = nlist_.reach();
  const std::uint32_t* const start = nlist_.start.data();
  const std::uint32_t* const jj = nlist_.j.data();
  Vec3* const hist = nlist_.xi.data();
  double* const spring = nlist_.spring_energy.data();
  const PairConst* const pc = pair_const_.data();
  const Vec3* const x = s.x.data();
  const Vec3* const v = s.v.data();
  const Vec3* const w = s.w.data();
  const double* const R = s.R.data();
  PairParams p = base_;
  double E_diss = 0, W_coh = 0, max_ratio = tally.max_overlap_ratio;
  std::size_t touching = 0;
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const Vec3 x_i = x[i], v_i = v[i], w_i = w[i];
    const double R_i = R[i];
    // i's own sums are kept here and added once: f[i] is not reloaded after every f[j] store.
    Vec3 f_i = Vec3::Zero(), t_i = Vec3::Zero();
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = jj[k];
      const Vec3 delta = x_i - x[j];
      const double r2 = delta.squaredNorm();
      const double reach = R_i + R[j] + list_reach;
      if (r2 >= reach * reach) {
        // Apart: the history is erased (stores only when there is one, most pairs have none).
        if (has_history(spring[k], hist[k])) {
          E_diss += spring[k];
          hist[k].setZero();
          spring[k] = 0;
        }
        continue;
      }
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      const SphereSphere g{delta * inv_r, r, R_i, R[j], inv_r};
      const Kinematics kin{v_i - v[j], w_i, w[j]};
      load_pair_part(p, pc[k]);
      const ContactResult c = Model::evaluate(g, kin, p, hist[k], dt, spring[k]);
      hist[k] = c.xi;
      spring[k] = c.E_t;
      f_i += c.F_i;
      f[j] -= c.F_i;
      t_i += c.T_i;
      t[j] += c.T_j;
      E_diss += c.P_diss * dt;
      W_coh += c.P_coh * dt;
      if (c.touching) {
        ++touching;
        // The division only when it can raise the maximum (the margin keeps the result exact).
        const double R_min = std::min(R_i, R[j]);
        if (c.d > max_ratio * R_min * (1.0 - 1e-12)) max_ratio = std::max(max_ratio, c.d / R_min);
      }
      if constexpr (Record) {
        if (c.touching || c.F_coh != 0.0)
          tally.contacts.push_back({std::uint32_t(i), std::int32_t(j),
                                    x[j] + (R[j] - 0.5 * c.d) * g.n, g.n, c.F_n, c.F_t, c.F_coh,
                                    c.d});
      }
    }
    f[i] += f_i;
    t[i] += t_i;
  }
  tally.E_diss += E_diss;
  tally.W_coh += W_coh;
  tally.touching += touching;
  tally.max_overlap_ratio = max_ratio;
}

namespace {
// kLanes list entries within reach, as the contact laws take them (sim/lanes.hpp).
struct LaneInput {
  double dx[kLanes], dy[kLanes], dz[kLanes];  // x_i - x_j [m]
  double R_i[kLanes], R_j[kLanes];
  double vx[kLanes], vy[kLanes], vz[kLanes];  // v_i - v_j [m/s]
  double wix[kLanes], wiy[kLanes], wiz[kLanes], wjx[kLanes], wjy[kLanes], wjz[kLanes];
  double xix[kLanes], xiy[kLanes], xiz[kLanes], E_t[kLanes];
  double R_star[kLanes], m_star[kLanes], k_hooke[kLanes], g_hooke[kLanes], c_gn[kLanes],
      c_gt[kLanes];
};
struct LaneOutput {
  double Fx[kLanes], Fy[kLanes], Fz[kLanes];
  double Tix[kLanes], Tiy[kLanes], Tiz[kLanes], Tjx[kLanes], Tjy[kLanes], Tjz[kLanes];
  double xix[kLanes], xiy[kLanes], xiz[kLanes];
  double E_t[kLanes], P_diss[kLanes], P_coh[kLanes], d[kLanes];
};
inline Pack load(const double* a) {
  Pack v;
  std::memcpy(&v, a, sizeof v);
  return v;
}
inline void store(double* a, const Pack& v) {
  std::memcpy(a, &v, sizeof v);
}
inline PackVec3 load3(const double* x, const double* y, const double* z) {
  return {load(x), load(y), load(z)};
}
inline void store3(double* x, double* y, double* z, const PackVec3& v) {
  store(x, v.x);
  store(y, v.y);
  store(z, v.z);
}

// The touching composition for kLanes pairs at once: the same operations as one pair's.
template <class Model>
inline void evaluate_lanes(const LaneInput& in, LaneOutput& out, const PairParams& base,
                           double dt) {
  const PackVec3 delta = load3(in.dx, in.dy, in.dz);
  const Pack r = root(dot(delta, delta));
  const Pack inv_r = 1.0 / r;
  const SphereSphereT<Pack> g{delta * inv_r, r, load(in.R_i), load(in.R_j), inv_r};
  const KinematicsT<Pack> kin{load3(in.vx, in.vy, in.vz), load3(in.wix, in.wiy, in.wiz),
                              load3(in.wjx, in.wjy, in.wjz)};
  PairParamsT<Pack> p = run_wide<Pack>(base);
  p.R_star = load(in.R_star);
  p.m_star = load(in.m_star);
  p.k_hooke = load(in.k_hooke);
  p.g_hooke = load(in.g_hooke);
  p.c_gn = load(in.c_gn);
  p.c_gt = load(in.c_gt);
  const TouchingResult<Pack> c =
      Model::touching(g, kin, p, load3(in.xix, in.xiy, in.xiz), dt, load(in.E_t));
  store3(out.Fx, out.Fy, out.Fz, c.F_i);
  store3(out.Tix, out.Tiy, out.Tiz, c.T_i);
  store3(out.Tjx, out.Tjy, out.Tjz, c.T_j);
  store3(out.xix, out.xiy, out.xiz, c.xi);
  store(out.E_t, c.E_t);
  store(out.P_diss, c.P_diss);
  store(out.P_coh, c.P_coh);
  store(out.d, c.d);
}
}  // namespace

// The pair loop of a step without recording: entries within reach are queued, kLanes of them
// evaluated at once, and the results applied in list order (so the sums are the same, in the
// same order, as one pair at a time: bit-identical to pair_forces<Model, true>). A queued pair
// that turns out not to touch (vdW across a gap, or d = 0 at round-off) is done one at a time.
template <class Model>
COHPACK_FLATTEN void System::pair_forces_batched(std::size_t i_begin, std::size_t i_end, Vec3* f,
                                                 Vec3* t, ThreadTally& tally) {
  const State& s = state_;
  const double dt = params_.dt;
  const double list_reach = nlist_.reach();
  const std::uint32_t* const start = nlist_.start.data();
  const std::uint32_t* const jj = nlist_.j.data();
  Vec3* const hist = nlist_.xi.data();
  double* const spring = nlist_.spring_energy.data();
  const PairConst* const pc = pair_const_.data();
  const Vec3* const x = s.x.data();
  const Vec3* const v = s.v.data();
  const Vec3* const w = s.w.data();
  const double* const R = s.R.data();
  PairParams p = base_;
  double E_diss = 0, W_coh = 0, max_ratio = tally.max_overlap_ratio;
  std::size_t touching = 0;
  // Queue: list entries in order (kApart marks a pair to erase); an entry's row is found from
  // `start` (rows only increase).
  constexpr std::uint32_t kApart = 0x80000000u;
  constexpr int kQueue = 64;  // a batch is evaluated when its lanes or the queue are full
  std::uint32_t queue[kQueue];
  int queued = 0;
  LaneInput in;
  LaneOutput out;
  int lanes = 0;
  std::size_t row = i_begin;  // the row being applied
  Vec3 f_i = Vec3::Zero(), t_i = Vec3::Zero();
  const auto apply = [&]() {
    for (int l = lanes; l < kLanes && lanes > 0; ++l) {  // pad with lane 0 (results unused)
      for (double* a :
           {in.dx,  in.dy,  in.dz,     in.R_i,    in.R_j,     in.vx,      in.vy,   in.vz,
            in.wix, in.wiy, in.wiz,    in.wjx,    in.wjy,     in.wjz,     in.xix,  in.xiy,
            in.xiz, in.E_t, in.R_star, in.m_star, in.k_hooke, in.g_hooke, in.c_gn, in.c_gt})
        a[l] = a[0];
    }
    if (lanes > 0) evaluate_lanes<Model>(in, out, base_, dt);
    int l = 0;
    for (int q = 0; q < queued; ++q) {
      const std::uint32_t item = queue[q];
      const std::uint32_t k = item & ~kApart;
      while (k >= start[row + 1]) {
        f[row] += f_i;
        t[row] += t_i;
        f_i.setZero();
        t_i.setZero();
        ++row;
      }
      if (item & kApart) {  // apart: the history is erased
        E_diss += spring[k];
        hist[k].setZero();
        spring[k] = 0;
        continue;
      }
      const std::uint32_t j = jj[k];
      const int lane = l++;
      Vec3 F, T_i, T_j;
      double d;
      if (out.d[lane] > 0.0) {
        F = Vec3(out.Fx[lane], out.Fy[lane], out.Fz[lane]);
        T_i = Vec3(out.Tix[lane], out.Tiy[lane], out.Tiz[lane]);
        T_j = Vec3(out.Tjx[lane], out.Tjy[lane], out.Tjz[lane]);
        hist[k] = Vec3(out.xix[lane], out.xiy[lane], out.xiz[lane]);
        spring[k] = out.E_t[lane];
        E_diss += out.P_diss[lane] * dt;
        W_coh += out.P_coh[lane] * dt;
        d = out.d[lane];
        ++touching;
        const double R_min = std::min(R[row], R[j]);
        if (d > max_ratio * R_min * (1.0 - 1e-12)) max_ratio = std::max(max_ratio, d / R_min);
      } else {
        const Vec3 delta = x[row] - x[j];
        const double r = std::sqrt(delta.squaredNorm());
        const double inv_r = 1.0 / r;
        const SphereSphere g{delta * inv_r, r, R[row], R[j], inv_r};
        const Kinematics kin{v[row] - v[j], w[row], w[j]};
        load_pair_part(p, pc[k]);
        const ContactResult c = Model::evaluate(g, kin, p, hist[k], dt, spring[k]);
        hist[k] = c.xi;
        spring[k] = c.E_t;
        F = c.F_i;
        T_i = c.T_i;
        T_j = c.T_j;
        E_diss += c.P_diss * dt;
        W_coh += c.P_coh * dt;
      }
      f_i += F;
      f[j] -= F;
      t_i += T_i;
      t[j] += T_j;
    }
    queued = 0;
    lanes = 0;
  };
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const Vec3 x_i = x[i], v_i = v[i], w_i = w[i];
    const double R_i = R[i];
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = jj[k];
      const Vec3 delta = x_i - x[j];
      const double r2 = delta.squaredNorm();
      const double reach = R_i + R[j] + list_reach;
      if (r2 >= reach * reach) {
        // Apart: only a pair with history needs the ordered pass (most pairs have none).
        if (has_history(spring[k], hist[k])) {
          queue[queued++] = k | kApart;
          if (queued == kQueue) apply();
        }
        continue;
      }
      queue[queued++] = k;
      const int l = lanes++;
      in.dx[l] = delta.x();
      in.dy[l] = delta.y();
      in.dz[l] = delta.z();
      in.R_i[l] = R_i;
      in.R_j[l] = R[j];
      in.vx[l] = v_i.x() - v[j].x();
      in.vy[l] = v_i.y() - v[j].y();
      in.vz[l] = v_i.z() - v[j].z();
      in.wix[l] = w_i.x();
      in.wiy[l] = w_i.y();
      in.wiz[l] = w_i.z();
      in.wjx[l] = w[j].x();
      in.wjy[l] = w[j].y();
      in.wjz[l] = w[j].z();
      in.xix[l] = hist[k].x();
      in.xiy[l] = hist[k].y();
      in.xiz[l] = hist[k].z();
      in.E_t[l] = spring[k];
      const PairConst& c = pc[k];
      in.R_star[l] = c.R_star;
      in.m_star[l] = c.m_star;
      in.k_hooke[l] = c.k_hooke;
      in.g_hooke[l] = c.g_hooke;
      in.c_gn[l] = c.c_gn;
      in.c_gt[l] = c.c_gt;
      if (lanes == kLanes || queued == kQueue) apply();
    }
  }
  apply();
  if (row < i_end) {
    f[row] += f_i;
    t[row] += t_i;
  }
  tally.E_diss += E_diss;
  tally.W_coh += W_coh;
  tally.touching += touching;
  tally.max_overlap_ratio = max_ratio;
}

template <class Model, bool Record>
COHPACK_FLATTEN void System::wall_forces(std::size_t k_begin, std::size_t k_end,
                                         ThreadTally& tally) {
  State& s = state_;
  const double dt = params_.dt;
  const double reach = Model::vdw ? params_.vdw_params.cutoff : 0.0;
  PairParams p = base_;
  for (std::size_t k = k_begin; k < k_end; ++k) {
    const std::uint32_t i = near_wall_[k].i;
    const int w = near_wall_[k].wall;
    const Wall& wall = walls_[w];
    Vec3& xi = wall_xi_[6 * i + w];
    double& E_t = wall_energy_[6 * i + w];
    const double h = wall.sign * (s.x[i][wall.axis] - wall.position);
    if (h >= s.R[i] + reach) {
      if (has_history(E_t, xi)) {
        tally.E_diss += E_t;
        xi.setZero();
        E_t = 0;
      }
      continue;
    }
    Vec3 n = Vec3::Zero();
    n[wall.axis] = wall.sign;
    const SpherePlane g{n, h, s.R[i]};
    const Kinematics kin{s.v[i], s.w[i], Vec3::Zero()};
    load_pair_part(p, wall_const_[i]);
    const ContactResult c = Model::evaluate(g, kin, p, xi, dt, E_t);
    xi = c.xi;
    E_t = c.E_t;
    s.f[i] += c.F_i;
    s.t[i] += c.T_i;
    tally.E_diss += c.P_diss * dt;
    tally.W_coh += c.P_coh * dt;
    if (c.touching) {
      ++tally.touching;
      if (c.d > tally.max_overlap_ratio * s.R[i] * (1.0 - 1e-12))
        tally.max_overlap_ratio = std::max(tally.max_overlap_ratio, c.d / s.R[i]);
    }
    if constexpr (Record) {
      if (c.touching || c.F_coh != 0.0)
        tally.contacts.push_back({i, -1 - w, s.x[i] - h * n, n, c.F_n, c.F_t, c.F_coh, c.d});
    }
  }
}

namespace {
// Bits of v spread to every third position (v < 2^21).
std::uint64_t spread3(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}
}  // namespace

// With several threads the particles are re-ordered along a Morton curve (cells of one
// diameter) before every list build: each thread's block of indices is then a compact, wide
// region, so the positions and velocities it reads were mostly written by itself (with the
// insertion order a 2-thread step ran slower than a 1-thread one: cache lines travelling
// between the cores) and the floor's contacts are shared between the blocks. The order is a
// function of the positions only (stable sort), so runs stay bit-identical for a thread count.
// One thread keeps the given order (its results do not change; the gain there is a few %).
void System::rebuild_list() {
  if (threads_ > 1) sort_particles();
  nlist_.build(state_, params_.box);
}

void System::sort_particles() {
  State& s = state_;
  const std::size_t N = s.size();
  const double h = 2.0 * s.max_radius();
  if (N < 2 || !(h > 0)) return;
  const auto cell = [h](double x) {  // (a NaN position, before the blow-up guard sees it: 0)
    const double c = std::floor(x / h);
    return c > 0 ? std::uint64_t(std::min(c, double(0x1fffff))) : std::uint64_t(0);
  };
  std::vector<std::uint64_t> key(N);
  for (std::size_t i = 0; i < N; ++i)
    key[i] =
        spread3(cell(s.x[i].x())) | spread3(cell(s.x[i].y())) << 1 | spread3(cell(s.x[i].z())) << 2;
  std::vector<std::uint32_t> order(N);  // order[new] = old
  for (std::size_t i = 0; i < N; ++i) order[i] = std::uint32_t(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
  bool same = true;
  for (std::size_t i = 0; i < N && same; ++i) same = order[i] == i;
  if (same) return;

  const auto permute = [&](auto& v, std::size_t per) {
    std::remove_reference_t<decltype(v)> out(v.size());
    for (std::size_t i = 0; i < N; ++i)
      for (std::size_t c = 0; c < per; ++c) out[per * i + c] = v[per * order[i] + c];
    v.swap(out);
  };
  permute(s.id, 1);
  permute(s.R, 1);
  permute(s.m, 1);
  permute(s.inv_m, 1);
  permute(s.inv_I, 1);
  permute(s.x, 1);
  permute(s.v, 1);
  permute(s.w, 1);
  permute(s.f, 1);
  permute(s.t, 1);
  permute(wall_xi_, 6);
  permute(wall_energy_, 6);

  std::vector<std::uint32_t> new_of(N);
  for (std::size_t i = 0; i < N; ++i) new_of[order[i]] = std::uint32_t(i);
  nlist_.reorder(new_of);
}

// The (particle, wall) pairs that can touch before the next rebuild: a particle moves less than
// half the skin in that time, so only those within R + reach + skin of a wall are tested.
void System::find_near_walls() {
  const State& s = state_;
  // From the positions at the build (not the current ones), so a restored System picks the same.
  const std::vector<Vec3>& x = nlist_.positions_at_build();
  const double reach = (params_.vdw && params_.wall_vdw) ? params_.vdw_params.cutoff : 0.0;
  near_wall_.clear();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int w = 0; w < 6; ++w) {
      const Wall& wall = walls_[w];
      const double h = wall.sign * (x[i][wall.axis] - wall.position);
      if (h < s.R[i] + reach + params_.skin) near_wall_.push_back({std::uint32_t(i), w});
    }
}

// Split particles into one contiguous range per thread with about equal numbers of list entries,
// so the work is balanced and the partition depends only on the list.
void System::split_pairs() {
  const std::size_t N = state_.size();
  const std::size_t T = std::size_t(threads_);
  pair_split_.assign(T + 1, N);
  pair_split_[0] = 0;
  const double total = double(nlist_.pair_count()) + double(N);
  std::size_t k = 1;
  for (std::size_t i = 0; i < N && k < T; ++i) {
    const double done = double(nlist_.start[i + 1]) + double(i + 1);
    if (done >= total * double(k) / double(T)) pair_split_[k++] = i + 1;
  }
}

// The list-derived data (thread split, near-wall list, pair constants) for the current list.
void System::prepare_for_list() {
  if (tally_.size() != std::size_t(threads_)) tally_.resize(std::size_t(threads_));
  if (pair_split_.size() != std::size_t(threads_) + 1 || nlist_.builds() != split_build_) {
    split_pairs();
    find_near_walls();
    cache_pair_constants();
    split_build_ = nlist_.builds();
  }
}

// Thread me's part of a force evaluation, called inside a parallel region of threads_ threads:
// its share of the pairs into its own buffer (thread 0: straight into the state), a barrier, then
// for its chunk of particles the other threads' pair forces in thread order and the wall contacts.
// After it, the forces of chunk(me) are complete (the others' chunks may not be yet).
void System::force_phase(int me) {
  State& s = state_;
  const std::size_t N = s.size();
  const int T = threads_;
  ThreadTally& tally = tally_[std::size_t(me)];
  Vec3* f = s.f.data();
  Vec3* t = s.t.data();
  if (me > 0) {
    tally.f.assign(N, Vec3::Zero());
    tally.t.assign(N, Vec3::Zero());
    f = tally.f.data();
    t = tally.t.data();
  } else {
    std::fill(s.f.begin(), s.f.end(), Vec3::Zero());
    std::fill(s.t.begin(), s.t.end(), Vec3::Zero());
  }
  tally.contacts.clear();
  tally.touching = 0;
  tally.max_overlap_ratio = 0;
  tally.E_diss = tally.W_coh = 0;
  const bool record = record_;
  const auto p0 = clock::now();
  const std::size_t pb = pair_split_[std::size_t(me)], pe = pair_split_[std::size_t(me) + 1];
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        if (record)
          pair_forces<M, true>(pb, pe, f, t, tally);
        else
          pair_forces<M, false>(pb, pe, f, t, tally);
      },
      pair_model_);
  if (T > 1) {
#pragma omp barrier
  }
  const auto p1 = clock::now();
  if (me == 0) timers_.pairs += seconds(p1 - p0);
  const std::size_t b = chunk_begin(me), e = chunk_begin(me + 1);
  for (int k = 1; k < T; ++k) {
    const ThreadTally& other = tally_[std::size_t(k)];
    for (std::size_t i = b; i < e; ++i) {
      s.f[i] += other.f[i];
      s.t[i] += other.t[i];
    }
  }
  const auto by_particle = [](const NearWall& a, std::size_t i) { return a.i < i; };
  const std::size_t wb = std::size_t(
      std::lower_bound(near_wall_.begin(), near_wall_.end(), b, by_particle) - near_wall_.begin());
  const std::size_t we = std::size_t(
      std::lower_bound(near_wall_.begin(), near_wall_.end(), e, by_particle) - near_wall_.begin());
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        if (record)
          wall_forces<M, true>(wb, we, tally);
        else
          wall_forces<M, false>(wb, we, tally);
      },
      wall_model_);
  if (me == 0) timers_.reduce_walls += seconds(clock::now() - p1);
}

// The run-wide sums of the threads' tallies, in thread order.
void System::gather_tallies() {
  touching_ = 0;
  max_overlap_ratio_ = 0;
  contacts_.clear();
  for (const ThreadTally& tally : tally_) {
    touching_ += tally.touching;
    max_overlap_ratio_ = std::max(max_overlap_ratio_, tally.max_overlap_ratio);
    E_diss_ += tally.E_diss;
    W_coh_ += tally.W_coh;
    if (record_) contacts_.insert(contacts_.end(), tally.contacts.begin(), tally.contacts.end());
  }
}

void System::compute_forces() {
  prepare_for_list();
  const int T = threads_;
#pragma omp parallel num_threads(T) if (T > 1)
  {
#ifdef _OPENMP
    const int me = omp_get_thread_num();
#else
    const int me = 0;
#endif
    force_phase(me);
  }
  gather_tallies();
}

// One parallel region per step (a fork/join or a barrier costs tens of microseconds on a shared
// machine with passive waiting): each thread kicks and drifts its chunk of particles, a barrier,
// the list is rebuilt by one thread if any particle travelled too far, the force phase, and each
// thread's second half kick of its chunk as soon as that chunk's forces are complete.
void System::step() {
  State& s = state_;
  const double dt = params_.dt;
  const double half = 0.5 * dt;
  const Vec3 g = params_.gravity;
  const int T = threads_;
  prepare_for_list();
  const auto t0 = clock::now();
  double t_drift = 0, t_list = 0;
#pragma omp parallel num_threads(T) if (T > 1)
  {
#ifdef _OPENMP
    const int me = omp_get_thread_num();
#else
    const int me = 0;
#endif
    const std::size_t b = chunk_begin(me), e = chunk_begin(me + 1);
    // The drift also finds the largest travel since the last list build (max is exact, so the
    // decision does not depend on the thread count).
    const std::vector<Vec3>& x0 = nlist_.positions_at_build();
    const bool have_x0 = x0.size() == s.size();
    double travel2 = 0;
    for (std::size_t i = b; i < e; ++i) {
      s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
      s.w[i] += s.t[i] * (s.inv_I[i] * half);
      s.x[i] += s.v[i] * dt;
      if (have_x0) travel2 = std::max(travel2, (s.x[i] - x0[i]).squaredNorm());
    }
    tally_[std::size_t(me)].travel2 = travel2;
    if (T > 1) {
#pragma omp barrier
    }
    const auto t1 = clock::now();
    double travel_all = 0;
    for (const ThreadTally& tally : tally_) travel_all = std::max(travel_all, tally.travel2);
    if (!have_x0 || nlist_.travel_needs_rebuild(travel_all)) {  // the same answer in all threads
#pragma omp single
      {
        rebuild_list();
        prepare_for_list();
      }
    }
    const auto t2 = clock::now();
    if (me == 0) {
      t_drift = seconds(t1 - t0);
      t_list = seconds(t2 - t1);
    }
    force_phase(me);
    const auto t3 = clock::now();
    for (std::size_t i = b; i < e; ++i) {
      s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
      s.w[i] += s.t[i] * (s.inv_I[i] * half);
    }
    if (me == 0) t_drift += seconds(clock::now() - t3);
  }
  gather_tallies();
  timers_.integrate += t_drift;
  timers_.neighbours += t_list;
  ++steps_;
}

template <class Model>
void System::add_elastic_energy(Energies& e) const {
  const State& s = state_;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k) {
      const std::uint32_t j = nlist_.j[k];
      const double d = s.R[i] + s.R[j] - (s.x[i] - s.x[j]).norm();
      if (d > 0)
        e.elastic_normal += Model::normal_law::elastic_energy(d, params_with(pair_const_[k]));
    }
}

template <class Model>
void System::add_wall_elastic_energy(Energies& e) const {
  const State& s = state_;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int w = 0; w < 6; ++w) {
      const Wall& wall = walls_[w];
      const double d = s.R[i] - wall.sign * (s.x[i][wall.axis] - wall.position);
      if (d > 0)
        e.elastic_normal += Model::normal_law::elastic_energy(d, params_with(wall_const_[i]));
    }
}

Energies System::energies() const {
  Energies e;
  const State& s = state_;
  for (std::size_t i = 0; i < s.size(); ++i) {
    e.kinetic += 0.5 * s.m[i] * s.v[i].squaredNorm();
    e.rotational += 0.5 / s.inv_I[i] * s.w[i].squaredNorm();
    e.potential -= s.m[i] * params_.gravity.dot(s.x[i]);
  }
  std::visit([&](auto model) { add_elastic_energy<decltype(model)>(e); }, pair_model_);
  std::visit([&](auto model) { add_wall_elastic_energy<decltype(model)>(e); }, wall_model_);
  for (double E_t : nlist_.spring_energy) e.elastic_tangential += E_t;
  for (double E_t : wall_energy_) e.elastic_tangential += E_t;
  e.dissipated = E_diss_;
  e.cohesion_work = W_coh_;
  return e;
}

namespace {
template <class T>
std::size_t bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}
}  // namespace

std::size_t System::memory_bytes() const {
  const State& s = state_;
  std::size_t b = bytes(s.id) + bytes(s.R) + bytes(s.m) + bytes(s.inv_m) + bytes(s.inv_I) +
                  bytes(s.x) + bytes(s.v) + bytes(s.w) + bytes(s.f) + bytes(s.t);
  b += nlist_.memory_bytes();
  b += bytes(pair_const_) + bytes(wall_const_);
  b += bytes(wall_xi_) + bytes(wall_energy_) + bytes(near_wall_) + bytes(contacts_) +
       bytes(pair_split_);
  for (const ThreadTally& t : tally_) b += bytes(t.f) + bytes(t.t) + bytes(t.contacts);
  return b;
}

double System::mean_speed() const {
  if (state_.size() == 0) return 0;
  double sum = 0;
  for (const Vec3& v : state_.v) sum += v.norm();
  return sum / double(state_.size());
}

double System::kinetic_energy() const {
  double E = 0;
  for (std::size_t i = 0; i < state_.size(); ++i)
    E += 0.5 * state_.m[i] * state_.v[i].squaredNorm() +
         0.5 / state_.inv_I[i] * state_.w[i].squaredNorm();
  return E;
}

}  // namespace cohpack
