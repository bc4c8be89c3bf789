#include "sim/system.hpp"

#include <algorithm>
#include <cmath>

namespace cohpack {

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
  nlist_.configure(params_.vdw ? params_.vdw_params.cutoff : 0.0, params_.skin);
  wall_xi_.assign(6 * state_.size(), Vec3::Zero());
  nlist_.build(state_, params_.box);
  compute_forces();
}

PairParams System::pair_params(std::size_t i, std::size_t j) const {
  PairParams p = base_;
  p.R_star = effective_radius(state_.R[i], state_.R[j]);
  p.m_star = effective_mass(state_.m[i], state_.m[j]);
  return p;
}

PairParams System::wall_params(std::size_t i) const {
  PairParams p = base_;
  p.R_star = state_.R[i];
  p.m_star = state_.m[i];
  return p;
}

template <class Model, bool Record>
void System::pair_forces() {
  State& s = state_;
  const double dt = params_.dt;
  const std::size_t N = s.size();
  for (std::size_t i = 0; i < N; ++i) {
    for (std::uint32_t k = nlist_.start[i]; k < nlist_.start[i + 1]; ++k) {
      const std::uint32_t j = nlist_.j[k];
      const Vec3 delta = s.x[i] - s.x[j];
      const double r2 = delta.squaredNorm();
      const double reach = s.R[i] + s.R[j] + nlist_.reach();
      if (r2 >= reach * reach) {
        nlist_.xi[k].setZero();
        continue;
      }
      const double r = std::sqrt(r2);
      const SphereSphere g{delta / r, r, s.R[i], s.R[j]};
      const Kinematics kin{s.v[i] - s.v[j], s.w[i], s.w[j]};
      const ContactResult c = Model::evaluate(g, kin, pair_params(i, j), nlist_.xi[k], dt);
      nlist_.xi[k] = c.xi;
      s.f[i] += c.F_i;
      s.f[j] -= c.F_i;
      s.t[i] += c.T_i;
      s.t[j] += c.T_j;
      if (c.touching) {
        ++touching_;
        max_overlap_ratio_ = std::max(max_overlap_ratio_, c.d / std::min(s.R[i], s.R[j]));
      }
      if constexpr (Record) {
        if (c.touching || c.F_coh != 0.0)
          contacts_.push_back({std::uint32_t(i), std::int32_t(j),
                               s.x[j] + (s.R[j] - 0.5 * c.d) * g.n, g.n, c.F_n, c.F_t, c.F_coh,
                               c.d});
      }
    }
  }
}

template <class Model, bool Record>
void System::wall_forces() {
  State& s = state_;
  const double dt = params_.dt;
  const double reach = Model::vdw ? params_.vdw_params.cutoff : 0.0;
  const std::size_t N = s.size();
  for (std::size_t i = 0; i < N; ++i) {
    for (int w = 0; w < 6; ++w) {
      const Wall& wall = walls_[w];
      Vec3& xi = wall_xi_[6 * i + w];
      const double h = wall.sign * (s.x[i][wall.axis] - wall.position);
      if (h >= s.R[i] + reach) {
        xi.setZero();
        continue;
      }
      Vec3 n = Vec3::Zero();
      n[wall.axis] = wall.sign;
      const SpherePlane g{n, h, s.R[i]};
      const Kinematics kin{s.v[i], s.w[i], Vec3::Zero()};
      const ContactResult c = Model::evaluate(g, kin, wall_params(i), xi, dt);
      xi = c.xi;
      s.f[i] += c.F_i;
      s.t[i] += c.T_i;
      if (c.touching) {
        ++touching_;
        max_overlap_ratio_ = std::max(max_overlap_ratio_, c.d / s.R[i]);
      }
      if constexpr (Record) {
        if (c.touching || c.F_coh != 0.0)
          contacts_.push_back(
              {std::uint32_t(i), -1 - w, s.x[i] - h * n, n, c.F_n, c.F_t, c.F_coh, c.d});
      }
    }
  }
}

void System::compute_forces() {
  State& s = state_;
  std::fill(s.f.begin(), s.f.end(), Vec3::Zero());
  std::fill(s.t.begin(), s.t.end(), Vec3::Zero());
  touching_ = 0;
  max_overlap_ratio_ = 0;
  contacts_.clear();
  const bool record = record_;
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        if (record)
          pair_forces<M, true>();
        else
          pair_forces<M, false>();
      },
      pair_model_);
  std::visit(
      [&](auto model) {
        using M = decltype(model);
        if (record)
          wall_forces<M, true>();
        else
          wall_forces<M, false>();
      },
      wall_model_);
}

void System::step() {
  State& s = state_;
  const double dt = params_.dt;
  const double half = 0.5 * dt;
  const Vec3 g = params_.gravity;
  const std::size_t N = s.size();
  for (std::size_t i = 0; i < N; ++i) {
    s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
    s.w[i] += s.t[i] * (s.inv_I[i] * half);
    s.x[i] += s.v[i] * dt;
  }
  if (nlist_.needs_rebuild(s)) nlist_.build(s, params_.box);
  compute_forces();
  for (std::size_t i = 0; i < N; ++i) {
    s.v[i] += (s.f[i] * s.inv_m[i] + g) * half;
    s.w[i] += s.t[i] * (s.inv_I[i] * half);
  }
  ++steps_;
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
