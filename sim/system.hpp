#pragma once
// The solver: state, neighbour list, walls, the chosen contact models and one time step.
#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <optional>
#include <vector>

#include "sim/contact_model.hpp"
#include "sim/neighbour_list.hpp"
#include "sim/state.hpp"

namespace cohpack {

// Physics settings of a run, independent of how the scene file spells them.
struct SolverParams {
  double dt = 1e-8;           // time step [s]
  Vec3 gravity{0, 0, -9.81};  // [m/s^2]
  Box box;                    // walls at the faces of the box
  Material material;          // particles and walls (paper: same material)
  NormalModel normal = NormalModel::Hertz;
  double v_ch = 1.0;  // Hooke characteristic velocity [m/s]
  bool sjkr = false;  // SJKR cohesion between particles
  double k_coh = 0;   // SJKR cohesion energy density [J/m^3]
  bool vdw = false;   // van der Waals between particles
  VdwParams vdw_params;
  bool rolling = false;        // CDT rolling friction
  bool wall_sjkr = false;      // SJKR with the walls
  bool wall_vdw = false;       // sphere-plane vdW with the walls
  std::optional<double> skin;  // Verlet skin [m]; default default_skin
  std::optional<double>
      near_skin;    // skin of the per-step near lists [m]; default default_near_skin
  int threads = 1;  // OpenMP threads (results bit-identical for a given count)
};

// The skin defaults, from the bed's mean radius R [m] (the one place they are set). Verlet: half
// a radius. Near lists: small, so a near list holds little more than the touching pairs, and it
// is rebuilt (a pass over the list) only after a particle moves 0.45 x near skin, ~700 steps at
// 0.1 m/s here; never wider than the Verlet skin.
inline double default_skin(double R) {
  return 0.5 * R;
}
inline double default_near_skin(double R, double skin) {
  return std::min(0.02 * R, skin);
}

// Energy account of the bed [J]. dissipated and cohesion_work are accumulated step by step from
// the contact powers, so total() is conserved up to the integrator's error.
struct Energies {
  double kinetic = 0;             // sum 1/2 m v^2
  double rotational = 0;          // sum 1/2 I w^2
  double potential = 0;           // sum -m g . x
  double elastic_normal = 0;      // Hertz 2/5 k_n d^2, Hooke 1/2 k_n d^2
  double elastic_tangential = 0;  // sum 1/2 k_t |xi|^2
  double dissipated = 0;          // damping + sliding + rolling, integrated
  double cohesion_work = 0;       // work done by SJKR + vdW, integrated
  double total() const {
    return kinetic + rotational + potential + elastic_normal + elastic_tangential + dissipated -
           cohesion_work;
  }
};

// One wall: the plane x[axis] = position, its normal pointing into the box.
struct Wall {
  int axis;         // 0, 1, 2
  double position;  // [m]
  double sign;      // +1: normal along +axis (the low face), -1 (the high face)
  // Distance of a point from the plane, positive inside the box [m].
  double height(const Vec3& x) const { return sign * (x[axis] - position); }
  // Unit normal into the box.
  Vec3 normal() const {
    Vec3 n = Vec3::Zero();
    n[axis] = sign;
    return n;
  }
};
std::array<Wall, 6> box_walls(const Box& box);

// One contact (or vdW-only interaction) as seen at an output step.
struct ContactRecord {
  std::uint32_t i;
  std::int32_t j;  // partner index, or -1 - wall_index for a wall
  Vec3 point;      // contact point (on the wall for a wall contact) [m]
  Vec3 n;          // unit normal from j to i
  double F_n;      // normal-law force, elastic + damping [N]
  Vec3 F_t;        // tangential force on i [N]
  double F_coh;    // SJKR + vdW attraction [N]
  double d;        // overlap [m] (negative: vdW across a gap)
};

// Wall-clock seconds spent in each part of the step, summed since construction (thread 0's view).
struct StepTimers {
  double integrate = 0, neighbours = 0, pairs = 0, reduce_walls = 0;
  double total() const { return integrate + neighbours + pairs + reduce_walls; }
};

// The near lists of the last build (bench_step reports them).
struct NearStats {
  std::size_t pairs = 0, walls = 0;  // entries, without the padding
  std::int64_t builds = 0;           // near builds since construction
};

// Everything the next step depends on, beyond the parameters: what a checkpoint stores.
struct SystemSnapshot {
  State state;  // with the forces and torques of the last evaluation
  std::vector<std::uint32_t> list_start, list_j;
  std::vector<PairHistory> list_history;  // tangential history per list entry
  Vec3Array x_at_build;                   // positions at the last list build [m]
  std::int64_t list_builds = 0;
  std::vector<Vec3> wall_xi;        // 6 per particle [m]
  std::vector<double> wall_energy;  // 6 per particle [J]
  double E_diss = 0, W_coh = 0;     // accumulated dissipation and cohesion work [J]
  std::int64_t steps = 0;
  std::uint64_t touching = 0;
  double max_overlap_ratio = 0;
};

class System {
 public:
  System(SolverParams params, State state);

  // The state a checkpoint saves, and its restoration: a System made from the same parameters
  // and snapshot.state, then restore(snapshot), steps on bit-identically to the original.
  SystemSnapshot snapshot() const;
  void restore(const SystemSnapshot& snap);

  // One velocity-Verlet step: half kick, drift, rebuild if needed, forces, half kick.
  void step();
  // Recompute forces from the current positions (also records contacts if asked).
  void compute_forces();

  const State& state() const { return state_; }
  const SolverParams& params() const { return params_; }
  // The skins in use [m]: params().skin / near_skin, or their defaults for this bed.
  double skin() const { return skin_; }
  double near_skin() const { return near_skin_; }
  const NeighbourList& neighbours() const { return nlist_; }
  // Simulated time = steps x dt (no accumulated round-off) [s].
  double time() const { return double(steps_) * params_.dt; }
  std::int64_t steps() const { return steps_; }

  // When on, each force evaluation refreshes contacts() (for output and analysis steps).
  void set_record_contacts(bool on) { record_ = on; }
  const std::vector<ContactRecord>& contacts() const { return contacts_; }

  // Pair constants from the named mixing functions.
  PairParams pair_params(std::size_t i, std::size_t j) const;
  PairParams wall_params(std::size_t i) const;

  std::size_t touching_count() const { return touching_; }  // pair + wall contacts, last eval
  double max_overlap_ratio() const { return max_overlap_ratio_; }  // max d / R_i, last eval
  double mean_speed() const;
  double kinetic_energy() const;  // translational + rotational [J]
  Energies energies() const;
  const StepTimers& timers() const { return timers_; }
  NearStats near_stats() const;
  // Bytes held by the solver's own data: state, neighbour list, contact history, thread buffers.
  std::size_t memory_bytes() const;
  int threads() const { return threads_; }

  // Wall history, per particle per wall (6 per particle).
  std::vector<Vec3>& wall_history() { return wall_xi_; }
  const std::vector<Vec3>& wall_history() const { return wall_xi_; }

 private:
  // A thread's list entries that can come within reach before the next near build (those within
  // reach + near_skin at it) and those holding a history (the loop erases it in order), in list
  // order, padded to whole batches of kLanes. The neighbour list keeps the histories; `live`
  // marks the entries that may hold one.
  struct NearPairList {
    std::vector<std::uint32_t> k, i, j;  // list entry, particles
    std::vector<double> reach2;          // (R_i + R_j + reach)^2 [m^2]; padding: -1
    std::vector<std::uint8_t> live;
    std::size_t used = 0;  // entries before the padding
    void clear();
    void pad();
    std::size_t bytes() const;  // capacity of all arrays
  };
  // A thread's (particle, wall) pairs within R + reach + near_skin at the near build or holding
  // a history, likewise.
  struct NearWallList {
    std::vector<std::uint32_t> i, hist, coord;  // particle, 6 i + wall, 3 i + axis
    std::vector<double> nx, ny, nz, sign, position;
    std::vector<double> reach;  // R_i + reach [m]; padding: -inf
    std::vector<std::uint8_t> live;
    std::size_t used = 0;
    void clear();
    void pad();
    std::size_t bytes() const;
  };
  // Where a pair loop finds the j side of its entries (index j) and sums its forces: the state
  // for the thread's own rows; for its far rows (in later threads' ranges) the thread's ghost
  // copies (index g), whose forces are added in after the pair phase. The ghosts are filled
  // after each drift: reading the far rows' own lines, which the other core writes twice a step,
  // made every line cross between the cores twice a step (measured in bench/README.md).
  struct Partners {
    const Vec3 *x, *v, *w;
    const double* R;
  };
  struct PairSinks {
    Vec3 *f, *t;      // the i side: the state
    Vec3 *f_j, *t_j;  // the j side: the state, or the ghosts' forces
  };
  // Per-thread accumulators, reduced in a fixed order so results do not depend on timing.
  struct ThreadWorkspace {
    std::vector<std::uint32_t> far_rows;          // rows of later threads' ranges its entries reach
    std::vector<Vec3> ghost_x, ghost_v, ghost_w;  // their positions and velocities, per step
    std::vector<double> ghost_R;
    std::vector<Vec3> f, t;  // pair forces and torques on them
    std::vector<ContactRecord> contacts;
    std::size_t touching = 0;
    double max_overlap_ratio = 0;
    double E_diss = 0, W_coh = 0;
    double travel2 = 0;       // largest squared travel of this thread's chunk since the list build
    double near_travel2 = 0;  // the same since the near build
    NearPairList near, near_far;  // entries with j in its own rows / in its far rows (j = ghost)
    NearWallList near_walls;
    // The number of the last force phase whose pairs this thread has finished, on a cache line
    // of its own (later threads wait on it). Copies take the value (a copy's phase count is the
    // original's).
    struct alignas(64) PhaseCounter {
      std::atomic<std::uint64_t> done{0};
      PhaseCounter() = default;
      PhaseCounter(const PhaseCounter& o) : done(o.done.load(std::memory_order_relaxed)) {}
      PhaseCounter& operator=(const PhaseCounter& o) {
        done.store(o.done.load(std::memory_order_relaxed), std::memory_order_relaxed);
        return *this;
      }
    } pairs_done;
  };
  // The per-pair part of PairParams, computed when the list is rebuilt (radii never change).
  struct PairConst {
    double R_star, m_star, k_hooke, g_hooke, c_gn, c_gt;
  };
  // Overwrite the per-pair part of p (the hot loops reuse one PairParams across pairs).
  static void load_pair_part(PairParams& p, const PairConst& c) {
    p.R_star = c.R_star;
    p.m_star = c.m_star;
    p.k_hooke = c.k_hooke;
    p.g_hooke = c.g_hooke;
    p.c_gn = c.c_gn;
    p.c_gt = c.c_gt;
  }
  PairParams params_with(const PairConst& c) const {
    PairParams p = base_;
    load_pair_part(p, c);
    return p;
  }
  static PairConst constants_of(const PairParams& p) {
    return {p.R_star, p.m_star, p.k_hooke, p.g_hooke, p.c_gn, p.c_gt};
  }
  void cache_pair_constants();
  struct WallPair {
    std::uint32_t i;
    int wall;
  };
  // Recording steps: one contact at a time over the whole list, with a ContactRecord each.
  // Rows [i_begin, i_end)'s entries with j below `first_far_row` (far_pass false) or from it on
  // (true).
  template <class Model>
  void pair_forces_recording(std::size_t i_begin, std::size_t i_end, std::size_t first_far_row,
                             bool far_pass, const PairSinks& out, ThreadWorkspace& ws);
  template <class Model>
  void wall_forces_recording(std::size_t k_begin, std::size_t k_end, ThreadWorkspace& ws);
  // Other steps: the near lists, kLanes contacts at a time (the same values and sums).
  void build_near(int me);
  template <class Model>
  void pair_forces_near(NearPairList& list, const Partners& pj, const PairSinks& out,
                        ThreadWorkspace& ws);
  // Copy the far rows in [b, e) into the ghosts of the threads that read them.
  void fill_ghosts(std::size_t b, std::size_t e);
  // The ghost index of far row j in ws's far rows (or of the first one from j on).
  static std::uint32_t ghost_of(const ThreadWorkspace& ws, std::uint32_t j);
  // visit(ws, g, row) for every far row of every thread (in thread order) in [b, e).
  template <class Visit>
  void for_far_rows_in(std::size_t b, std::size_t e, Visit visit);
  template <class Model>
  void wall_forces_near(ThreadWorkspace& ws);
  void find_near_walls();
  template <class Model>
  void add_elastic_energy(Energies& e) const;
  template <class Model>
  void add_wall_elastic_energy(Energies& e) const;
  void split_pairs();
  void prepare_for_list();
  void rebuild_list();
  void sort_particles();
  // The forces and torques must be zero when it starts.
  void force_phase(int me, bool rebuild_near);
  void gather_tallies();
  // Thread k integrates, reduces and handles the walls of particles [chunk_begin(k),
  // chunk_begin(k + 1)): its pair range, so that the rows it sums are the rows it integrates
  // (with equal counts, the rows between the two boundaries had their lines cross between the
  // cores every step).
  std::size_t chunk_begin(int k) const { return pair_split_[std::size_t(k)]; }

  SolverParams params_;
  State state_;
  NeighbourList nlist_;
  std::array<Wall, 6> walls_;
  AnyContactModel pair_model_, wall_model_;
  PairParams base_;  // run-wide constants; R*, m* filled per pair
  std::vector<Vec3> wall_xi_;
  std::vector<double> wall_energy_;  // tangential spring energy per particle per wall [J]
  std::vector<WallPair> near_wall_;
  std::vector<PairConst> pair_const_;  // aligned with the neighbour-list entries
  std::vector<PairConst> wall_const_;  // per particle; recomputed with the list-derived data
  std::vector<Vec3> x_at_near_;        // positions at the near build [m]
  bool near_stale_ = true;             // the near lists must be rebuilt before they are used
  std::int64_t near_builds_ = 0;
  std::vector<ContactRecord> contacts_;
  bool record_ = false;
  std::size_t touching_ = 0;
  double max_overlap_ratio_ = 0;
  double E_diss_ = 0, W_coh_ = 0;  // accumulated dissipation and cohesion work [J]
  std::int64_t steps_ = 0;
  int threads_ = 1;
  double skin_ = 0, near_skin_ = 0;  // resolved from params_ in the constructor [m]
  StepTimers timers_;
  std::vector<ThreadWorkspace> workspace_;
  std::vector<std::size_t> pair_split_;  // thread k takes i in [split[k], split[k+1])
  std::int64_t split_build_ = -1;        // list build the split was made for
  std::uint64_t force_phases_ = 0;       // force evaluations begun (ThreadWorkspace::pairs_done)
};

}  // namespace cohpack
