#include "sim/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace cohpack {

namespace {
using clock = std::chrono::steady_clock;
double seconds(clock::duration d) {
  return std::chrono::duration<double>(d).count();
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
  nlist_.build(state_, params_.box);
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
  pair_const_.resize(nlist_.pair_count());
  for (std::size_t i = 0; i < state_.size(); ++i)
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k)
      pair_const_[k] = constants_of(pair_params(i, nlist_.j[k]));
  if (wall_const_.size() != state_.size()) {
    wall_const_.resize(state_.size());
    for (std::size_t i = 0; i < state_.size(); ++i) wall_const_[i] = constants_of(wall_params(i));
  }
}

template <class Model, bool Record>
void System::pair_forces(std::size_t i_begin, std::size_t i_end, Vec3* f, Vec3* t,
                         ThreadTally& tally) {
  State& s = state_;
  const double dt = params_.dt;
  for (std::size_t i = i_begin; i < i_end; ++i) {
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k) {
      const std::uint32_t j = nlist_.j[k];
      const Vec3 delta = s.x[i] - s.x[j];
      const double r2 = delta.squaredNorm();
      const double reach = s.R[i] + s.R[j] + nlist_.reach();
      if (r2 >= reach * reach) {
        tally.E_diss += nlist_.spring_energy[k];
        nlist_.xi[k].setZero();
        nlist_.spring_energy[k] = 0;
        continue;
      }
      const double r = std::sqrt(r2);
      const SphereSphere g{delta * (1.0 / r), r, s.R[i], s.R[j]};
      const Kinematics kin{s.v[i] - s.v[j], s.w[i], s.w[j]};
      const ContactResult c = Model::evaluate(g, kin, params_with(pair_const_[k]), nlist_.xi[k], dt,
                                              nlist_.spring_energy[k]);
      nlist_.xi[k] = c.xi;
      nlist_.spring_energy[k] = c.E_t;
      f[i] += c.F_i;
      f[j] -= c.F_i;
      t[i] += c.T_i;
      t[j] += c.T_j;
      tally.E_diss += c.P_diss * dt;
      tally.W_coh += c.P_coh * dt;
      if (c.touching) {
        ++tally.touching;
        tally.max_overlap_ratio = std::max(tally.max_overlap_ratio, c.d / std::min(s.R[i], s.R[j]));
      }
      if constexpr (Record) {
        if (c.touching || c.F_coh != 0.0)
          tally.contacts.push_back({std::uint32_t(i), std::int32_t(j),
                                    s.x[j] + (s.R[j] - 0.5 * c.d) * g.n, g.n, c.F_n, c.F_t, c.F_coh,
                                    c.d});
      }
    }
  }
}

template <class Model, bool Record>
void System::wall_forces(std::size_t k_begin, std::size_t k_end, ThreadTally& tally) {
  State& s = state_;
  const double dt = params_.dt;
  const double reach = Model::vdw ? params_.vdw_params.cutoff : 0.0;
  for (std::size_t k = k_begin; k < k_end; ++k) {
    const std::uint32_t i = near_wall_[k].i;
    const int w = near_wall_[k].wall;
    const Wall& wall = walls_[w];
    Vec3& xi = wall_xi_[6 * i + w];
    double& E_t = wall_energy_[6 * i + w];
    const double h = wall.sign * (s.x[i][wall.axis] - wall.position);
    if (h >= s.R[i] + reach) {
      tally.E_diss += E_t;
      xi.setZero();
      E_t = 0;
      continue;
    }
    Vec3 n = Vec3::Zero();
    n[wall.axis] = wall.sign;
    const SpherePlane g{n, h, s.R[i]};
    const Kinematics kin{s.v[i], s.w[i], Vec3::Zero()};
    const ContactResult c = Model::evaluate(g, kin, params_with(wall_const_[i]), xi, dt, E_t);
    xi = c.xi;
    E_t = c.E_t;
    s.f[i] += c.F_i;
    s.t[i] += c.T_i;
    tally.E_diss += c.P_diss * dt;
    tally.W_coh += c.P_coh * dt;
    if (c.touching) {
      ++tally.touching;
      tally.max_overlap_ratio = std::max(tally.max_overlap_ratio, c.d / s.R[i]);
    }
    if constexpr (Record) {
      if (c.touching || c.F_coh != 0.0)
        tally.contacts.push_back({i, -1 - w, s.x[i] - h * n, n, c.F_n, c.F_t, c.F_coh, c.d});
    }
  }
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

void System::compute_forces() {
  State& s = state_;
  const std::size_t N = s.size();
  const int T = threads_;
  if (tally_.size() != std::size_t(T)) tally_.resize(std::size_t(T));
  if (pair_split_.size() != std::size_t(T) + 1 || nlist_.builds() != split_build_) {
    split_pairs();
    find_near_walls();
    cache_pair_constants();
    split_build_ = nlist_.builds();
  }
  const bool record = record_;
  const auto chunk = [N, T](int k) { return N * std::size_t(k) / std::size_t(T); };

#pragma omp parallel num_threads(T) if (T > 1)
  {
#ifdef _OPENMP
    const int me = omp_get_thread_num();
#else
    const int me = 0;
#endif
    ThreadTally& tally = tally_[std::size_t(me)];
    // Thread 0 accumulates straight into the state; the others into their own buffers.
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
#pragma omp barrier
    const auto p1 = clock::now();
    if (me == 0) timers_.pairs += seconds(p1 - p0);
    // Add the other threads' pair forces in thread order, then this range's wall contacts.
    const std::size_t b = chunk(me), e = chunk(me + 1);
    for (int k = 1; k < T; ++k) {
      const ThreadTally& other = tally_[std::size_t(k)];
      for (std::size_t i = b; i < e; ++i) {
        s.f[i] += other.f[i];
        s.t[i] += other.t[i];
      }
    }
    const auto by_particle = [](const NearWall& a, std::size_t i) { return a.i < i; };
    const std::size_t wb =
        std::size_t(std::lower_bound(near_wall_.begin(), near_wall_.end(), b, by_particle) -
                    near_wall_.begin());
    const std::size_t we =
        std::size_t(std::lower_bound(near_wall_.begin(), near_wall_.end(), e, by_particle) -
                    near_wall_.begin());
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

  touching_ = 0;
  max_overlap_ratio_ = 0;
  contacts_.clear();
  for (const ThreadTally& tally : tally_) {
    touching_ += tally.touching;
    max_overlap_ratio_ = std::max(max_overlap_ratio_, tally.max_overlap_ratio);
    E_diss_ += tally.E_diss;
    W_coh_ += tally.W_coh;
    if (record) contacts_.insert(contacts_.end(), tally.contacts.begin(), tally.contacts.end());
  }
}

void System::step() {
  State& s = state_;
  const double dt = params_.dt;
  const double half = 0.5 * dt;
  const Vec3 g = params_.gravity;
  const std::ptrdiff_t N = std::ptrdiff_t(s.size());
  const int T = threads_;
  const auto t0 = clock::now();
#pragma omp parallel for num_threads(T) if (T > 1) schedule(static)
  for (std::ptrdiff_t i = 0; i < N; ++i) {
    s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
    s.w[i] += s.t[i] * (s.inv_I[i] * half);
    s.x[i] += s.v[i] * dt;
  }
  const auto t1 = clock::now();
  if (nlist_.needs_rebuild(s)) nlist_.build(s, params_.box);
  const auto t2 = clock::now();
  compute_forces();
  const auto t3 = clock::now();
#pragma omp parallel for num_threads(T) if (T > 1) schedule(static)
  for (std::ptrdiff_t i = 0; i < N; ++i) {
    s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
    s.w[i] += s.t[i] * (s.inv_I[i] * half);
  }
  timers_.integrate += seconds(t1 - t0) + seconds(clock::now() - t3);
  timers_.neighbours += seconds(t2 - t1);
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
