#include "sim/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "sim/convert.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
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
  skin_ = params_.skin.value_or(default_skin(state_.mean_radius()));
  near_skin_ = params_.near_skin ? std::min(*params_.near_skin, skin_)
                                 : default_near_skin(state_.mean_radius(), skin_);
  threads_ = std::max(1, params_.threads);
  nlist_.configure(params_.vdw ? params_.vdw_params.cutoff : 0.0, skin_);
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
  snap.list_history = nlist_.history;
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
  nlist_.history = snap.list_history;
  nlist_.restore(snap.x_at_build, snap.list_builds);
  wall_xi_ = snap.wall_xi;
  wall_energy_ = snap.wall_energy;
  E_diss_ = snap.E_diss;
  W_coh_ = snap.W_coh;
  steps_ = snap.steps;
  touching_ = std::size_t(snap.touching);
  max_overlap_ratio_ = snap.max_overlap_ratio;
  // Thread split, near-wall list, pair constants and near lists follow from the restored list.
  split_build_ = -1;
  pair_split_.clear();
  near_stale_ = true;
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
  // Particles, list entries and wall histories (6 i + wall) are indexed with 32 bits, and a
  // queued near entry (at most one per list entry) carries an erase flag in its top bit.
  constexpr std::size_t kMaxEntries = std::size_t(1) << 31;
  constexpr std::size_t kMaxParticles = (std::size_t(1) << 32) / 6;
  if (nlist_.pair_count() >= kMaxEntries || state_.size() >= kMaxParticles)
    throw RangeError("the neighbour list has " + std::to_string(nlist_.pair_count()) +
                     " pairs and " + std::to_string(state_.size()) +
                     " particles: at most 2^31 - 1 pairs and 2^32/6 - 1 particles");
  pair_const_.resize(nlist_.pair_count());
  for (std::size_t i = 0; i < state_.size(); ++i)
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k)
      pair_const_[k] = constants_of(pair_params(i, nlist_.j[k]));
  // Always, not only when the size changes: a re-order or a restored snapshot permutes particles.
  wall_const_.resize(state_.size());
  for (std::size_t i = 0; i < state_.size(); ++i) wall_const_[i] = constants_of(wall_params(i));
}

// Flattened (COHPACK_FLATTEN: GCC leaves tangential_history and the cross products as calls,
// a large share of the pair time otherwise).
template <class Model>
COHPACK_FLATTEN void System::pair_forces_recording(std::size_t i_begin, std::size_t i_end,
                                                   std::size_t first_far_row, bool far_pass,
                                                   const PairSinks& out, ThreadWorkspace& ws) {
  const State& s = state_;
  const double dt = params_.dt;
  const double list_reach = nlist_.reach();
  const std::uint32_t* const start = nlist_.start.data();
  const std::uint32_t* const jj = nlist_.j.data();
  PairHistory* const hist = nlist_.history.data();
  const PairConst* const pc = pair_const_.data();
  const Vec3* const x = s.x.data();
  const Vec3* const v = s.v.data();
  const Vec3* const w = s.w.data();
  const double* const R = s.R.data();
  PairParams p = base_;
  Vec3* const f = out.f;
  Vec3* const t = out.t;
  double E_diss = 0, W_coh = 0, max_ratio = ws.max_overlap_ratio;
  std::size_t touching = 0;
  for (std::size_t i = i_begin; i < i_end; ++i) {
    const Vec3 x_i = x[i], v_i = v[i], w_i = w[i];
    const double R_i = R[i];
    for (std::uint32_t k = start[i]; k < start[i + 1]; ++k) {
      const std::uint32_t j = jj[k];
      if ((j >= first_far_row) != far_pass) continue;
      const Vec3 delta = x_i - x[j];
      const double r2 = delta.squaredNorm();
      const double reach = R_i + R[j] + list_reach;
      if (r2 >= reach * reach) {
        // Apart: the history is erased (stores only when there is one, most pairs have none).
        if (has_history(hist[k].E_t, hist[k].xi)) {
          E_diss += hist[k].E_t;
          hist[k] = {};
        }
        continue;
      }
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      const SphereSphere g{delta * inv_r, r, R_i, R[j], inv_r};
      const Kinematics kin{v_i - v[j], w_i, w[j]};
      load_pair_part(p, pc[k]);
      const ContactResult c = Model::evaluate(g, kin, p, hist[k].xi, dt, hist[k].E_t);
      hist[k] = {c.xi, c.E_t};
      const std::size_t jd = far_pass ? ghost_of(ws, j) : j;
      f[i] += c.F_i;
      out.f_j[jd] -= c.F_i;
      t[i] += c.T_i;
      out.t_j[jd] += c.T_j;
      E_diss += c.P_diss * dt;
      W_coh += c.P_coh * dt;
      if (c.touching) {
        ++touching;
        // The division only when it can raise the maximum (the margin keeps the result exact).
        const double R_min = std::min(R_i, R[j]);
        if (c.d > max_ratio * R_min * (1.0 - 1e-12)) max_ratio = std::max(max_ratio, c.d / R_min);
      }
      if (c.touching || c.F_coh != 0.0)
        ws.contacts.push_back({std::uint32_t(i), std::int32_t(j), x[j] + (R[j] - 0.5 * c.d) * g.n,
                               g.n, c.F_n, c.F_t, c.F_coh, c.d});
    }
  }
  ws.E_diss += E_diss;
  ws.W_coh += W_coh;
  ws.touching += touching;
  ws.max_overlap_ratio = max_ratio;
}

template <class Model>
COHPACK_FLATTEN void System::wall_forces_recording(std::size_t k_begin, std::size_t k_end,
                                                   ThreadWorkspace& ws) {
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
    const double h = wall.height(s.x[i]);
    if (h >= s.R[i] + reach) {
      if (has_history(E_t, xi)) {
        ws.E_diss += E_t;
        xi.setZero();
        E_t = 0;
      }
      continue;
    }
    const Vec3 n = wall.normal();
    const SpherePlane g{n, h, s.R[i]};
    const Kinematics kin{s.v[i], s.w[i], Vec3::Zero()};
    load_pair_part(p, wall_const_[i]);
    const ContactResult c = Model::evaluate(g, kin, p, xi, dt, E_t);
    xi = c.xi;
    E_t = c.E_t;
    s.f[i] += c.F_i;
    s.t[i] += c.T_i;
    ws.E_diss += c.P_diss * dt;
    ws.W_coh += c.P_coh * dt;
    if (c.touching) {
      ++ws.touching;
      if (c.d > ws.max_overlap_ratio * s.R[i] * (1.0 - 1e-12))
        ws.max_overlap_ratio = std::max(ws.max_overlap_ratio, c.d / s.R[i]);
    }
    if (c.touching || c.F_coh != 0.0)
      ws.contacts.push_back({i, -1 - w, s.x[i] - h * n, n, c.F_n, c.F_t, c.F_coh, c.d});
  }
}

void System::NearPairList::clear() {
  k.clear();
  i.clear();
  j.clear();
  reach2.clear();
  live.clear();
}

void System::NearPairList::pad() {
  used = k.size();
  while (k.size() % kLanes != 0) {
    k.push_back(0);
    i.push_back(0);
    j.push_back(0);
    reach2.push_back(-1.0);  // never within reach
    live.push_back(0);
  }
}

void System::NearWallList::clear() {
  for (auto* a : {&i, &hist, &coord}) a->clear();
  for (auto* a : {&nx, &ny, &nz, &sign, &position, &reach}) a->clear();
  live.clear();
}

void System::NearWallList::pad() {
  used = i.size();
  while (i.size() % kLanes != 0) {
    for (auto* a : {&i, &hist, &coord}) a->push_back(0);
    for (auto* a : {&nx, &ny, &nz, &sign, &position}) a->push_back(0.0);
    reach.push_back(-HUGE_VAL);  // never within reach
    live.push_back(0);
  }
}

// Thread me's near lists, from the current positions: its pair range's list entries within
// reach + near_skin (those with j in its far rows apart, j = ghost index, in list order too),
// and its chunk's near-wall pairs within R + reach + near_skin. Any other entry
// is out of reach now and stays so while no particle moves 0.45 near_skin (checked in step()).
// Entries holding a history are kept too: their erasure, in list order, is the loops' job (so the
// dissipation sums are the same whatever the near skin). The chunk's positions are kept for the
// travel check.
void System::build_near(int me) {
  const State& s = state_;
  ThreadWorkspace& ws = workspace_[std::size_t(me)];
  const double list_reach = nlist_.reach();
  ws.near.clear();
  ws.near_far.clear();
  const std::size_t pb = pair_split_[std::size_t(me)], pe = pair_split_[std::size_t(me) + 1];
  for (std::size_t i = pb; i < pe; ++i)
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k) {
      const std::uint32_t j = nlist_.j[k];
      const double r2 = (s.x[i] - s.x[j]).squaredNorm();
      const double reach = s.R[i] + s.R[j] + list_reach;
      const bool history = has_history(nlist_.history[k].E_t, nlist_.history[k].xi);
      if (history || r2 < (reach + near_skin_) * (reach + near_skin_)) {
        const bool far_row = j >= pe;
        NearPairList& np = far_row ? ws.near_far : ws.near;
        np.k.push_back(k);
        np.i.push_back(std::uint32_t(i));
        np.j.push_back(far_row ? ghost_of(ws, j) : j);
        np.reach2.push_back(reach * reach);
        np.live.push_back(history);
      }
    }
  ws.near.pad();
  ws.near_far.pad();

  const std::size_t b = chunk_begin(me), e = chunk_begin(me + 1);
  const double wall_reach = (params_.vdw && params_.wall_vdw) ? params_.vdw_params.cutoff : 0.0;
  NearWallList& nw = ws.near_walls;
  nw.clear();
  for (const WallPair& nwall : near_wall_) {
    const std::uint32_t i = nwall.i;
    if (i < b || i >= e) continue;
    const Wall& wall = walls_[nwall.wall];
    const std::uint32_t hk = 6 * i + std::uint32_t(nwall.wall);
    const double h = wall.height(s.x[i]);
    const double reach = s.R[i] + wall_reach;
    const bool history = has_history(wall_energy_[hk], wall_xi_[hk]);
    if (history || h < reach + near_skin_) {
      const Vec3 n = wall.normal();
      nw.i.push_back(i);
      nw.hist.push_back(hk);
      nw.coord.push_back(3 * i + std::uint32_t(wall.axis));
      nw.nx.push_back(n.x());
      nw.ny.push_back(n.y());
      nw.nz.push_back(n.z());
      nw.sign.push_back(wall.sign);
      nw.position.push_back(wall.position);
      nw.reach.push_back(reach);
      nw.live.push_back(history);
    }
  }
  nw.pad();
  for (std::size_t i = b; i < e; ++i) x_at_near_[i] = s.x[i];
}

namespace {
inline Pack load(const double* a) {
  Pack v;
  std::memcpy(&v, a, sizeof v);
  return v;
}
// The per-pair part of PairParams for kLanes pairs: the PairConst records rec[idx[l]].
// wide_base: run_wide of the run-wide part.
template <class Const>
PairParamsT<Pack> wide_params(const PairParamsT<Pack>& wide_base, const Const* rec,
                              const std::uint32_t* idx) {
  static_assert(sizeof(Const) == 6 * sizeof(double));
  const double* c = &rec->R_star;
  PairParamsT<Pack> p = wide_base;
  Pack f[6];
  gather_fields<6, 4>(c, idx, f);
  gather_fields<6, 2>(c + 4, idx, f + 4);
  p.R_star = f[0];
  p.m_star = f[1];
  p.k_hooke = f[2];
  p.g_hooke = f[3];
  p.c_gn = f[4];
  p.c_gt = f[5];
  return p;
}
// The near entries waiting to be evaluated, in list order: their entry (with kErase set when out
// of reach: the history is to be erased), particles, list entry and the separation x_i - x_j the
// reach test computed (the law gets the same numbers without gathering the positions again).
struct PairQueue {
  static constexpr std::uint32_t kErase = 0x80000000u;
  static constexpr int kSize = 2 * kLanes;
  alignas(64) std::uint32_t e[kSize], i[kSize], j[kSize], k[kSize];
  alignas(64) double dx[kSize], dy[kSize], dz[kSize];
  int n = 0;
  // Append entries e0 + l for the lanes l set in `take` (n + kLanes <= kSize), with kErase for
  // those not set in `in`.
  void push(unsigned take, unsigned in, std::uint32_t e0, const std::uint32_t* ni,
            const std::uint32_t* nj, const std::uint32_t* nk, const PackVec3& d) {
#ifdef __AVX512VL__
    const __mmask8 m = __mmask8(take);
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    const __m256i erase = _mm256_maskz_mov_epi32(__mmask8(~in), _mm256_set1_epi32(int(kErase)));
    const __m256i ev = _mm256_or_si256(_mm256_add_epi32(_mm256_set1_epi32(int(e0)), lane), erase);
    const auto put32 = [&](std::uint32_t* to, __m256i v) {
      _mm256_storeu_si256(reinterpret_cast<__m256i*>(to + n), _mm256_maskz_compress_epi32(m, v));
    };
    const auto get32 = [](const std::uint32_t* a) {
      return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(a));
    };
    put32(e, ev);
    put32(i, get32(ni));
    put32(j, get32(nj));
    put32(k, get32(nk));
    const auto put64 = [&](double* to, const Pack& v) {
      __m512d r;
      std::memcpy(&r, &v, sizeof r);
      _mm512_storeu_pd(to + n, _mm512_maskz_compress_pd(m, r));
    };
    put64(dx, d.x);
    put64(dy, d.y);
    put64(dz, d.z);
    n += __builtin_popcount(take);
#else
    for (int l = 0; l < kLanes; ++l) {  // branch-free compaction
      e[n] = (e0 + std::uint32_t(l)) | (((in >> l) & 1u) != 0 ? 0u : kErase);
      i[n] = ni[l];
      j[n] = nj[l];
      k[n] = nk[l];
      dx[n] = d.x[l];
      dy[n] = d.y[l];
      dz[n] = d.z[l];
      n += int((take >> l) & 1u);
    }
#endif
  }
  // Drop the first kLanes entries (n >= kLanes).
  void pop_batch() {
    n -= kLanes;
    std::memcpy(e, e + kLanes, sizeof(std::uint32_t) * kLanes);
    std::memcpy(i, i + kLanes, sizeof(std::uint32_t) * kLanes);
    std::memcpy(j, j + kLanes, sizeof(std::uint32_t) * kLanes);
    std::memcpy(k, k + kLanes, sizeof(std::uint32_t) * kLanes);
    std::memcpy(dx, dx + kLanes, sizeof(double) * kLanes);
    std::memcpy(dy, dy + kLanes, sizeof(double) * kLanes);
    std::memcpy(dz, dz + kLanes, sizeof(double) * kLanes);
  }
  // Lanes n.. of the first batch repeat entry 0 (valid indices for a last, partial batch).
  void fill_batch() {
    for (int l = n; l < kLanes; ++l) {
      e[l] = e[0];
      i[l] = i[0];
      j[l] = j[0];
      k[l] = k[0];
      dx[l] = dx[0];
      dy[l] = dy[0];
      dz[l] = dz[0];
    }
  }
};
// Bit l set for each lane l with a[l] < b[l] / for each live flag that is set (8 flags). With
// AVX-512 one compare into a mask register each (GCC turns the portable loops into a compare, a
// mask-to-vector move and a test per lane).
inline unsigned less_bits(const Pack& a, const Pack& b) {
#ifdef __AVX512F__
  __m512d va, vb;
  std::memcpy(&va, &a, sizeof va);
  std::memcpy(&vb, &b, sizeof vb);
  return _mm512_cmp_pd_mask(va, vb, _CMP_LT_OQ);  // ordered: false for NaN, as a < b
#else
  const PackMask m = a < b;
  unsigned bits = 0;
  for (int l = 0; l < kLanes; ++l) bits |= unsigned(m[l] != 0) << l;
  return bits;
#endif
}
inline unsigned held_bits(const std::uint8_t* live) {
  std::uint64_t v;
  std::memcpy(&v, live, sizeof v);
#if defined(__AVX512BW__) && defined(__AVX512VL__)
  const __m128i bytes = _mm_cvtsi64_si128(std::int64_t(v));
  return _mm_test_epi8_mask(bytes, bytes) & 0xffu;
#else
  unsigned b = 0;
  for (int l = 0; l < kLanes; ++l) b |= unsigned(((v >> (8 * l)) & 0xffu) != 0) << l;
  return b;
#endif
}
// The contact count (d > 0) and the deepest overlap ratio d / R_ref over a batch's `applied`
// lanes, all at once: a lane that fails the test against the ratio before the batch fails it
// against every later value, so only the (rare) lanes that pass are taken one by one, in lane
// order, which gives the per-lane loop's result exactly.
inline void count_and_deepest(const Pack& d, const Pack& R_ref, unsigned applied,
                              std::size_t& touching, double& max_ratio) {
  touching += std::size_t(__builtin_popcount(less_bits(Pack{}, d) & applied));
  for (unsigned deeper = less_bits(max_ratio * R_ref * (1.0 - 1e-12), d) & applied; deeper != 0;
       deeper &= deeper - 1) {
    const int l = __builtin_ctz(deeper);
    if (d[l] > max_ratio * R_ref[l] * (1.0 - 1e-12))
      max_ratio = std::max(max_ratio, d[l] / R_ref[l]);
  }
}
}  // namespace

// The pair loop of a step without recording, over the thread's near list. Its entries are tested
// kLanes at a time; those within reach (or holding a history to erase) are queued in list order
// and evaluated kLanes at a time, every lane through the same composition as one contact
// (evaluate_any, which evaluate() is for one pair), the results applied in list order, so the
// sums are those of pair_forces_recording, bit for bit. (Evaluating every near entry instead would
// spend many lanes on pairs a few nanometres apart.)
template <class Model>
COHPACK_FLATTEN void System::pair_forces_near(NearPairList& list, const Partners& pj,
                                              const PairSinks& out, ThreadWorkspace& ws) {
  const State& s = state_;
  const double dt = params_.dt;
  // Raw pointers in locals: the live flags are bytes, which may alias anything, so through the
  // vectors every flag written made the compiler reload every array's address.
  const std::uint32_t* const ni = list.i.data();
  const std::uint32_t* const nj = list.j.data();
  const std::uint32_t* const nk = list.k.data();
  const double* const reach2 = list.reach2.data();
  std::uint8_t* const live = list.live.data();
  const std::size_t n_near = list.k.size();
  const PairConst* const pair_const = pair_const_.data();
  const PairParamsT<Pack> base = run_wide<Pack>(base_);
  PairHistory* const hist = nlist_.history.data();
  const Vec3* const x = s.x.data();
  const Vec3* const v = s.v.data();
  const Vec3* const w = s.w.data();
  const double* const R = s.R.data();
  const Vec3 *const x_j = pj.x, *const v_j = pj.v, *const w_j = pj.w;
  const double* const R_of_j = pj.R;
  Vec3 *const f = out.f, *const t = out.t, *const f_j = out.f_j, *const t_j = out.t_j;
  double E_diss = 0, W_coh = 0, max_ratio = ws.max_overlap_ratio;
  std::size_t touching = 0;
  PairQueue q{};
  // The first `count` queued entries (count <= kLanes; the other lanes repeat the first).
  const auto evaluate = [&](int count) {
    const std::uint32_t *const ii = q.i, *const jj = q.j, *const kk = q.k;
    const PackVec3 delta{load(q.dx), load(q.dy), load(q.dz)};
    const Pack r = root(dot(delta, delta));
    const Pack inv_r = 1.0 / r;
    const Pack R_i = gather<1>(R, ii), R_j = gather<1>(R_of_j, jj);
    const SphereSphereT<Pack> g{delta * inv_r, r, R_i, R_j, inv_r};
    const KinematicsT<Pack> kin{gather3(v, ii) - gather3(v_j, jj), gather3(w, ii),
                                gather3(w_j, jj)};
    Pack h[4];  // xi (3 fields) and E_t
    gather_fields<4, 4>(hist->xi.data(), kk, h);
    const ContactForces<Pack> c = Model::evaluate_any(g, kin, wide_params(base, pair_const, kk),
                                                      {h[0], h[1], h[2]}, dt, h[3]);
    for (int l = 0; l < count; ++l) {
      const std::uint32_t i = ii[l], j = jj[l], k = kk[l];
      const std::uint32_t e = q.e[l] & ~PairQueue::kErase;
      if (q.e[l] & PairQueue::kErase) {  // apart: the history is erased
        E_diss += hist[k].E_t;
        hist[k] = {};
        live[e] = 0;
        continue;
      }
      const Vec3 F(c.F_i.x[l], c.F_i.y[l], c.F_i.z[l]);
      hist[k] = {Vec3(c.xi.x[l], c.xi.y[l], c.xi.z[l]), c.E_t[l]};
      f[i] += F;
      f_j[j] -= F;
      t[i] += Vec3(c.T_i.x[l], c.T_i.y[l], c.T_i.z[l]);
      t_j[j] += Vec3(c.T_j.x[l], c.T_j.y[l], c.T_j.z[l]);
      E_diss += c.P_diss[l] * dt;
      W_coh += c.P_coh[l] * dt;
      live[e] = c.d[l] > 0.0;
    }
    unsigned held = 0;
    for (int l = 0; l < count; ++l) held |= unsigned((q.e[l] & PairQueue::kErase) == 0) << l;
    count_and_deepest(c.d, choose(R_j < R_i, R_j, R_i), held, touching, max_ratio);  // std::min
  };
  for (std::size_t e0 = 0; e0 < n_near; e0 += kLanes) {
    const PackVec3 delta = gather3(x, ni + e0) - gather3(x_j, nj + e0);
    const unsigned in = less_bits(dot(delta, delta), load(reach2 + e0));
    q.push(in | held_bits(live + e0), in, std::uint32_t(e0), ni + e0, nj + e0, nk + e0, delta);
    if (q.n >= kLanes) {
      evaluate(kLanes);
      q.pop_batch();
    }
  }
  if (q.n > 0) {
    const int count = q.n;
    q.fill_batch();
    evaluate(count);
  }
  ws.E_diss += E_diss;
  ws.W_coh += W_coh;
  ws.touching += touching;
  ws.max_overlap_ratio = max_ratio;
}
// The wall contacts of the thread's chunk, kLanes at a time, as wall_forces_recording does them.
template <class Model>
COHPACK_FLATTEN void System::wall_forces_near(ThreadWorkspace& ws) {
  State& s = state_;
  const double dt = params_.dt;
  const NearWallList& nw = ws.near_walls;
  // Raw pointers and sums in locals, as in pair_forces_near.
  const std::uint32_t *const n_i = nw.i.data(), *const n_hist = nw.hist.data();
  const std::uint32_t* const n_coord = nw.coord.data();
  const double *const n_x = nw.nx.data(), *const n_y = nw.ny.data(), *const n_z = nw.nz.data();
  const double *const sign = nw.sign.data(), *const position = nw.position.data();
  const double* const reach = nw.reach.data();
  std::uint8_t* const live = ws.near_walls.live.data();
  const std::size_t n_near = nw.i.size();
  const double* const x = s.x.data()->data();
  const double* const R = s.R.data();
  const Vec3 *const v = s.v.data(), *const w = s.w.data();
  Vec3 *const f = s.f.data(), *const t = s.t.data();
  Vec3* const xi = wall_xi_.data();
  double* const spring = wall_energy_.data();
  const PairConst* const wall_const = wall_const_.data();
  const PairParamsT<Pack> base = run_wide<Pack>(base_);
  const PackVec3 zero3 = Lanes<Pack>::zero3();
  double E_diss = ws.E_diss, W_coh = ws.W_coh, max_ratio = ws.max_overlap_ratio;
  std::size_t touching = 0;
  for (std::size_t e0 = 0; e0 < n_near; e0 += kLanes) {
    const std::uint32_t* const ii = n_i + e0;
    const std::uint32_t* const hh = n_hist + e0;
    const Pack h = load(sign + e0) * (gather<1>(x, n_coord + e0) - load(position + e0));
    const unsigned in = less_bits(h, load(reach + e0));
    unsigned todo = in | held_bits(live + e0);  // within reach, or a history to erase
    if (todo == 0) continue;
    const Pack R_i = gather<1>(R, ii);
    const SpherePlaneT<Pack> g{{load(n_x + e0), load(n_y + e0), load(n_z + e0)}, h, R_i};
    const KinematicsT<Pack> kin{gather3(v, ii), gather3(w, ii), zero3};
    const ContactForces<Pack> c = Model::evaluate_any(g, kin, wide_params(base, wall_const, ii),
                                                      gather3(xi, hh), dt, gather<1>(spring, hh));
    while (todo != 0) {
      const int l = __builtin_ctz(todo);
      todo &= todo - 1;
      const std::uint32_t i = ii[l], hk = hh[l];
      if (((in >> l) & 1u) == 0) {
        E_diss += spring[hk];
        xi[hk].setZero();
        spring[hk] = 0;
        live[e0 + std::size_t(l)] = 0;
        continue;
      }
      xi[hk] = Vec3(c.xi.x[l], c.xi.y[l], c.xi.z[l]);
      spring[hk] = c.E_t[l];
      f[i] += Vec3(c.F_i.x[l], c.F_i.y[l], c.F_i.z[l]);
      t[i] += Vec3(c.T_i.x[l], c.T_i.y[l], c.T_i.z[l]);
      E_diss += c.P_diss[l] * dt;
      W_coh += c.P_coh[l] * dt;
      live[e0 + std::size_t(l)] = c.d[l] > 0.0;
    }
    count_and_deepest(c.d, R_i, in, touching, max_ratio);
  }
  ws.E_diss = E_diss;
  ws.W_coh = W_coh;
  ws.touching += touching;
  ws.max_overlap_ratio = max_ratio;
}
namespace {
// The integrator's loops, kLanes particles at a time in the arrays' own layout: the Vec3 fields of
// 8 particles are 3 consecutive Packs (x0 y0 z0 x1 ...), the per-particle factors are spread to
// that layout by shuffles, so every element sees the operations the per-particle code performs
// (and the same bits); the Eigen loops had reloaded every array pointer per particle and done
// one component pair and one scalar at a time.
struct Spread {
  Pack a[3];
};
inline Spread spread(const Pack& p) {
  return {{__builtin_shuffle(p, PackMask{0, 0, 0, 1, 1, 1, 2, 2}),
           __builtin_shuffle(p, PackMask{2, 3, 3, 3, 4, 4, 4, 5}),
           __builtin_shuffle(p, PackMask{5, 5, 6, 6, 6, 7, 7, 7})}};
}
inline Spread spread(const Vec3& g) {
  return {{Pack{g.x(), g.y(), g.z(), g.x(), g.y(), g.z(), g.x(), g.y()},
           Pack{g.z(), g.x(), g.y(), g.z(), g.x(), g.y(), g.z(), g.x()},
           Pack{g.y(), g.z(), g.x(), g.y(), g.z(), g.x(), g.y(), g.z()}}};
}
inline void store(double* a, const Pack& v) {
  std::memcpy(a, &v, sizeof v);
}
// Per particle of 8, (s_x + s_y) + s_z of the interleaved squares in q (Eigen's squaredNorm).
inline Pack sum_components(const Pack* q) {
  const Pack t0 = __builtin_shuffle(q[0], q[1], PackMask{0, 3, 6, 9, 12, 15, 0, 0});
  const Pack t1 = __builtin_shuffle(q[0], q[1], PackMask{1, 4, 7, 10, 13, 0, 0, 0});
  const Pack t2 = __builtin_shuffle(q[0], q[1], PackMask{2, 5, 8, 11, 14, 0, 0, 0});
  const Pack sx = __builtin_shuffle(t0, q[2], PackMask{0, 1, 2, 3, 4, 5, 10, 13});
  const Pack sy = __builtin_shuffle(t1, q[2], PackMask{0, 1, 2, 3, 4, 8, 11, 14});
  const Pack sz = __builtin_shuffle(t2, q[2], PackMask{0, 1, 2, 3, 4, 9, 12, 15});
  return (sx + sy) + sz;
}
// std::max per lane.
inline Pack lane_max(const Pack& a, const Pack& b) {
  return a < b ? b : a;
}
inline double max_of(const Pack& a, double m) {
  for (int l = 0; l < kLanes; ++l) m = std::max(m, a[l]);
  return m;
}
// v += (f / m + g) dt/2, w += t / I dt/2: for particle i, and for the 8 particles from i (with
// G = spread(g)), which returns their new velocities.
void kick_one(State& s, std::size_t i, const Vec3& g, double half) {
  s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
  s.w[i] += s.t[i] * (s.inv_I[i] * half);
}
Spread kick_eight(State& s, std::size_t i, const Spread& G, double half) {
  const double* const f = s.f.data()->data();
  const double* const t = s.t.data()->data();
  double* const v = s.v.data()->data();
  double* const w = s.w.data()->data();
  const Spread M = spread(load(&s.inv_m[i])), J = spread(load(&s.inv_I[i]) * half);
  Spread v_new;
  for (int q = 0; q < 3; ++q) {
    const std::size_t o = 3 * i + std::size_t(q) * kLanes;
    v_new.a[q] = load(v + o) + (load(f + o) * M.a[q] + G.a[q]) * half;
    store(v + o, v_new.a[q]);
    store(w + o, load(w + o) + load(t + o) * J.a[q]);
  }
  return v_new;
}
// The half kick of particles [b, e).
void half_kick(State& s, std::size_t b, std::size_t e, const Vec3& g, double half) {
  const Spread G = spread(g);
  std::size_t i = b;
  for (; i + kLanes <= e; i += kLanes) kick_eight(s, i, G, half);
  for (; i < e; ++i) kick_one(s, i, g, half);
}
// The step's first half: half_kick, forces and torques cleared, x += v dt for particles [b, e).
// Returns the largest squared travel since x0 and since x_near (x0 may be null: not tracked).
std::pair<double, double> kick_drift(State& s, std::size_t b, std::size_t e, const Vec3& g,
                                     double half, double dt, const Vec3* x0_v,
                                     const Vec3* x_near_v) {
  double* const f = s.f.data()->data();
  double* const t = s.t.data()->data();
  double* const x = s.x.data()->data();
  const double* const x0 = x0_v != nullptr ? x0_v->data() : x;
  const double* const x_near = x_near_v->data();
  const Spread G = spread(g);
  Pack travel{}, near_travel{};
  std::size_t i = b;
  for (; i + kLanes <= e; i += kLanes) {
    const Spread v_new = kick_eight(s, i, G, half);
    Pack d0[3], dn[3];
    for (int q = 0; q < 3; ++q) {
      const std::size_t o = 3 * i + std::size_t(q) * kLanes;
      store(f + o, Pack{});
      store(t + o, Pack{});
      const Pack xq = load(x + o) + v_new.a[q] * dt;
      store(x + o, xq);
      d0[q] = xq - load(x0 + o);
      d0[q] *= d0[q];
      dn[q] = xq - load(x_near + o);
      dn[q] *= dn[q];
    }
    travel = lane_max(travel, sum_components(d0));
    near_travel = lane_max(near_travel, sum_components(dn));
  }
  double travel2 = max_of(travel, 0.0), near_travel2 = max_of(near_travel, 0.0);
  for (; i < e; ++i) {
    kick_one(s, i, g, half);
    s.f[i].setZero();
    s.t[i].setZero();
    s.x[i] += s.v[i] * dt;
    if (x0_v != nullptr) travel2 = std::max(travel2, (s.x[i] - x0_v[i]).squaredNorm());
    near_travel2 = std::max(near_travel2, (s.x[i] - x_near_v[i]).squaredNorm());
  }
  return {x0_v != nullptr ? travel2 : 0.0, near_travel2};
}
}  // namespace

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
  const Vec3Array& x = nlist_.positions_at_build();
  const double reach = (params_.vdw && params_.wall_vdw) ? params_.vdw_params.cutoff : 0.0;
  near_wall_.clear();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (int w = 0; w < 6; ++w) {
      const Wall& wall = walls_[w];
      const double h = wall.height(x[i]);
      if (h < s.R[i] + reach + skin_) near_wall_.push_back({std::uint32_t(i), w});
    }
}

// Split particles into one contiguous range per thread with about equal pair work: a step's
// cost is mostly the contacts, so an entry within reach at the list build weighs kTouchWeight,
// any other entry 1, a particle 1 (not the near skin: the near lists must not change a result). The
// weights are those of the positions at the build, so the partition depends only on the list (a
// restored System makes the same one). Equal entry counts leave one thread many more contacts
// in a dense bed.
void System::split_pairs() {
  constexpr double kTouchWeight = 4;
  const State& s = state_;
  const std::size_t N = s.size();
  const std::size_t T = std::size_t(threads_);
  pair_split_.assign(T + 1, N);
  pair_split_[0] = 0;
  if (T == 1) return;
  const Vec3Array& x = nlist_.positions_at_build();
  const double list_reach = nlist_.reach();
  std::vector<double> done(N);  // weight of rows 0..i
  double total = 0;
  for (std::size_t i = 0; i < N; ++i) {
    total += 1;
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k) {
      const std::uint32_t j = nlist_.j[k];
      const double reach = s.R[i] + s.R[j] + list_reach;
      total += (x[i] - x[j]).squaredNorm() < reach * reach ? kTouchWeight : 1.0;
    }
    done[i] = total;
  }
  std::size_t k = 1;
  for (std::size_t i = 0; i < N && k < T; ++i)
    if (done[i] >= total * double(k) / double(T)) pair_split_[k++] = i + 1;
  // On a multiple of 8 rows: with the state's Vec3 arrays (the ones both threads write) on
  // cache-line boundaries, no line of them holds rows of two threads (8 rows are 3 lines).
  for (std::size_t m = 1; m < T; ++m)
    pair_split_[m] = std::min(N, std::max(pair_split_[m - 1], (pair_split_[m] + 4) / 8 * 8));
  // Each thread's list rows from the next thread's range on (its buffered rows).
  for (std::size_t m = 0; m < T; ++m) {
    std::vector<std::uint32_t>& rows = workspace_[m].far_rows;
    rows.clear();
    const std::size_t first_far_row = pair_split_[m + 1];
    for (std::size_t i = pair_split_[m]; i < first_far_row; ++i)
      for (std::uint32_t e = nlist_.start[i]; e < nlist_.start[i + 1]; ++e)
        if (nlist_.j[e] >= first_far_row) rows.push_back(nlist_.j[e]);
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    ThreadWorkspace& ws = workspace_[m];
    ws.ghost_x.resize(rows.size());
    ws.ghost_v.resize(rows.size());
    ws.ghost_w.resize(rows.size());
    ws.ghost_R.resize(rows.size());
    ws.f.resize(rows.size());
    ws.t.resize(rows.size());
    for (std::size_t g = 0; g < rows.size(); ++g) ws.ghost_R[g] = s.R[rows[g]];
  }
}

std::uint32_t System::ghost_of(const ThreadWorkspace& ws, std::uint32_t j) {
  const std::vector<std::uint32_t>& rows = ws.far_rows;
  return std::uint32_t(std::lower_bound(rows.begin(), rows.end(), j) - rows.begin());
}

template <class Visit>
void System::for_far_rows_in(std::size_t b, std::size_t e, Visit visit) {
  for (int m = 0; m + 1 < threads_; ++m) {
    ThreadWorkspace& ws = workspace_[std::size_t(m)];
    const std::vector<std::uint32_t>& rows = ws.far_rows;
    for (std::size_t g = ghost_of(ws, std::uint32_t(b)); g < rows.size() && rows[g] < e; ++g)
      visit(ws, g, rows[g]);
  }
}

void System::fill_ghosts(std::size_t b, std::size_t e) {
  const State& s = state_;
  for_far_rows_in(b, e, [&](ThreadWorkspace& ws, std::size_t g, std::uint32_t r) {
    ws.ghost_x[g] = s.x[r];
    ws.ghost_v[g] = s.v[r];
    ws.ghost_w[g] = s.w[r];
  });
}

// The list-derived data (thread split, near-wall list, pair constants) for the current list.
void System::prepare_for_list() {
  if (workspace_.size() != std::size_t(threads_)) workspace_.resize(std::size_t(threads_));
  if (pair_split_.size() != std::size_t(threads_) + 1 || nlist_.builds() != split_build_) {
    split_pairs();
    find_near_walls();
    cache_pair_constants();
    split_build_ = nlist_.builds();
    near_stale_ = true;
  }
  if (x_at_near_.size() != state_.size()) {
    x_at_near_.assign(state_.size(), Vec3::Zero());
    near_stale_ = true;
  }
}

namespace {
// Spin until counter >= value (acquire: what its thread wrote before storing it is visible), with
// a pause per test and a yield now and then (a thread waited for may have lost its vCPU).
void wait_until_reached(const std::atomic<std::uint64_t>& counter, std::uint64_t value) {
  for (unsigned spins = 1; counter.load(std::memory_order_acquire) < value; ++spins) {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
    if (spins % 4096 == 0) std::this_thread::yield();
  }
}
}  // namespace

// Thread me's part of a force evaluation, called inside a parallel region of threads_ threads:
// its share of the pairs (its own rows straight into the state; then the entries reaching later
// threads' rows, through its ghosts, their j side into its buffer), a wait for the earlier
// threads' pairs, then for its chunk of particles their buffers in thread order and the wall
// contacts. After it, the forces of chunk(me) are complete (the others' chunks may not be yet).
// The ghosts must hold the current positions and velocities (fill_ghosts).
void System::force_phase(int me, bool rebuild_near) {
  State& s = state_;
  const std::size_t N = s.size();
  const int T = threads_;
  ThreadWorkspace& ws = workspace_[std::size_t(me)];
  const std::size_t first_far_row = pair_split_[std::size_t(me) + 1];
  std::fill(ws.f.begin(), ws.f.end(), Vec3::Zero());
  std::fill(ws.t.begin(), ws.t.end(), Vec3::Zero());
  const PairSinks own{s.f.data(), s.t.data(), s.f.data(), s.t.data()};
  const PairSinks ghost{s.f.data(), s.t.data(), ws.f.data(), ws.t.data()};
  const Partners state_j{s.x.data(), s.v.data(), s.w.data(), s.R.data()};
  const Partners ghost_j{ws.ghost_x.data(), ws.ghost_v.data(), ws.ghost_w.data(),
                         ws.ghost_R.data()};
  ws.contacts.clear();
  ws.touching = 0;
  ws.max_overlap_ratio = 0;
  ws.E_diss = ws.W_coh = 0;
  const bool record = record_;
  const auto p0 = clock::now();
  const std::size_t pb = pair_split_[std::size_t(me)], pe = pair_split_[std::size_t(me) + 1];
  if (!record && rebuild_near) build_near(me);
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        // The far rows' entries after the others: the same order on recording steps.
        if (record) {
          pair_forces_recording<M>(pb, pe, first_far_row, false, own, ws);
          if (first_far_row < N) pair_forces_recording<M>(pb, pe, first_far_row, true, ghost, ws);
        } else {
          pair_forces_near<M>(ws.near, state_j, own, ws);
          if (first_far_row < N) pair_forces_near<M>(ws.near_far, ghost_j, ghost, ws);
        }
      },
      pair_model_);
  if (T > 1) {
    // Only the earlier threads' buffers are read next (a thread's pairs reach its own and later
    // rows only), so a thread waits for those, not for all: thread 0 goes straight on to its
    // walls and kick (a barrier here had made it wait out the other thread's pairs too).
    const std::uint64_t phase = force_phases_;
    ws.pairs_done.done.store(phase, std::memory_order_release);
    for (int k = 0; k < me; ++k)
      wait_until_reached(workspace_[std::size_t(k)].pairs_done.done, phase);
  }
  const auto p1 = clock::now();
  if (me == 0) timers_.pairs += seconds(p1 - p0);
  const std::size_t b = chunk_begin(me), e = chunk_begin(me + 1);
  // The earlier threads' buffers in thread order.
  for_far_rows_in(b, e, [&](const ThreadWorkspace& other, std::size_t g, std::uint32_t r) {
    s.f[r] += other.f[g];
    s.t[r] += other.t[g];
  });
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        if (record) {
          const auto by_particle = [](const WallPair& a, std::size_t i) { return a.i < i; };
          const auto first = near_wall_.begin(), last = near_wall_.end();
          const auto wb = std::size_t(std::lower_bound(first, last, b, by_particle) - first);
          const auto we = std::size_t(std::lower_bound(first, last, e, by_particle) - first);
          wall_forces_recording<M>(wb, we, ws);
        } else {
          wall_forces_near<M>(ws);
        }
      },
      wall_model_);
  if (me == 0) timers_.reduce_walls += seconds(clock::now() - p1);
}

// The run-wide sums of the threads' tallies, in thread order.
void System::gather_tallies() {
  touching_ = 0;
  max_overlap_ratio_ = 0;
  contacts_.clear();
  for (const ThreadWorkspace& ws : workspace_) {
    touching_ += ws.touching;
    max_overlap_ratio_ = std::max(max_overlap_ratio_, ws.max_overlap_ratio);
    E_diss_ += ws.E_diss;
    W_coh_ += ws.W_coh;
    if (record_) contacts_.insert(contacts_.end(), ws.contacts.begin(), ws.contacts.end());
  }
}

void System::compute_forces() {
  prepare_for_list();
  std::fill(state_.f.begin(), state_.f.end(), Vec3::Zero());
  std::fill(state_.t.begin(), state_.t.end(), Vec3::Zero());
  fill_ghosts(0, state_.size());
  const int T = threads_;
  ++force_phases_;
#pragma omp parallel num_threads(T) if (T > 1)
  {
#ifdef _OPENMP
    const int me = omp_get_thread_num();
#else
    const int me = 0;
#endif
    force_phase(me, true);
  }
  gather_tallies();
  if (!record_) ++near_builds_;
  // A recording evaluation changes histories the near lists' live flags do not follow.
  near_stale_ = record_;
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
  bool rebuilt_near = false;
  ++force_phases_;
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
    const Vec3Array& x0 = nlist_.positions_at_build();
    const bool have_x0 = x0.size() == s.size();
    const Vec3* const x_near = x_at_near_.data();
    // The forces are cleared here, each thread its own chunk: when thread 0 cleared them all,
    // the other chunks' cache lines crossed between the cores twice a step.
    const auto [travel2, near_travel2] =
        kick_drift(s, b, e, g, half, dt, have_x0 ? x0.data() : nullptr, x_near);
    fill_ghosts(b, e);
    workspace_[std::size_t(me)].travel2 = travel2;
    workspace_[std::size_t(me)].near_travel2 = near_travel2;
    if (T > 1) {
#pragma omp barrier
    }
    const auto t1 = clock::now();
    double travel_all = 0, near_travel_all = 0;
    for (const ThreadWorkspace& ws : workspace_) {
      travel_all = std::max(travel_all, ws.travel2);
      near_travel_all = std::max(near_travel_all, ws.near_travel2);
    }
    if (!have_x0 || nlist_.travel_needs_rebuild(travel_all)) {  // the same answer in all threads
#pragma omp single
      {
        rebuild_list();
        prepare_for_list();
        fill_ghosts(0, s.size());
      }
    }
    const double near_limit = 0.45 * near_skin_;
    const bool rebuild_near = near_stale_ || near_travel_all > near_limit * near_limit;
    if (me == 0) rebuilt_near = rebuild_near && !record_;
    const auto t2 = clock::now();
    if (me == 0) {
      t_drift = seconds(t1 - t0);
      t_list = seconds(t2 - t1);
    }
    force_phase(me, rebuild_near);
    const auto t3 = clock::now();
    half_kick(s, chunk_begin(me), chunk_begin(me + 1), g, half);
    if (me == 0) t_drift += seconds(clock::now() - t3);
  }
  gather_tallies();
  if (rebuilt_near) ++near_builds_;
  near_stale_ = record_;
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
      const double d = s.R[i] - wall.height(s.x[i]);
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
  for (const PairHistory& h : nlist_.history) e.elastic_tangential += h.E_t;
  for (double E_t : wall_energy_) e.elastic_tangential += E_t;
  e.dissipated = E_diss_;
  e.cohesion_work = W_coh_;
  return e;
}

template <class T, class A>
static std::size_t bytes(const std::vector<T, A>& v) {
  return v.capacity() * sizeof(T);
}

NearStats System::near_stats() const {
  NearStats n;
  for (const ThreadWorkspace& t : workspace_) {
    n.pairs += t.near.used + t.near_far.used;
    n.walls += t.near_walls.used;
  }
  n.builds = near_builds_;
  return n;
}

std::size_t System::NearPairList::bytes() const {
  return cohpack::bytes(k) + cohpack::bytes(i) + cohpack::bytes(j) + cohpack::bytes(reach2) +
         cohpack::bytes(live);
}

std::size_t System::NearWallList::bytes() const {
  std::size_t b = 0;
  for (const auto* a : {&i, &hist, &coord}) b += cohpack::bytes(*a);
  for (const auto* a : {&nx, &ny, &nz, &sign, &position, &reach}) b += cohpack::bytes(*a);
  return b + cohpack::bytes(live);
}

std::size_t System::memory_bytes() const {
  const State& s = state_;
  std::size_t b = bytes(s.id) + bytes(s.R) + bytes(s.m) + bytes(s.inv_m) + bytes(s.inv_I) +
                  bytes(s.x) + bytes(s.v) + bytes(s.w) + bytes(s.f) + bytes(s.t);
  b += nlist_.memory_bytes();
  b += bytes(pair_const_) + bytes(wall_const_) + bytes(x_at_near_);
  b += bytes(wall_xi_) + bytes(wall_energy_) + bytes(near_wall_) + bytes(contacts_) +
       bytes(pair_split_);
  for (const ThreadWorkspace& t : workspace_) {
    b += bytes(t.f) + bytes(t.t) + bytes(t.far_rows) + bytes(t.contacts);
    b += bytes(t.ghost_x) + bytes(t.ghost_v) + bytes(t.ghost_w) + bytes(t.ghost_R);
    b += t.near.bytes() + t.near_far.bytes() + t.near_walls.bytes();
  }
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
