/// \file
/// The thesis's distance-space repulsion (section 3.3.3) as three components: every robot sphere ×
/// nearby obstacle, every self-collision sphere pair, and the joint limits. Each fills one PairBatch
/// per tick straight from the sphere kinematics (distances, rates, J̇q̇ and the Jacobian rows), and
/// pulls back a barrier term and its weaker forcing copy over the whole batch at once (both read the
/// same distances). Pairs moving away outside the forcing range are not in the batch. Units: SI.
#pragma once

#include <fabrics/components/component.hpp>

#include <algorithm>
#include <array>
#include <string>
#include <vector>

namespace fabrics {

namespace internal {
/// Slots per link of the self pairs' padded sphere columns (SelfRepulsion): a link's spheres start
/// at a multiple of it and its block rows are padded to it, so every instruction set's packets (1,
/// 2, 4 or 8 doubles) tile them exactly; the layout is the same on every ISA (no ISA-dependent constant).
constexpr int kSelfSlots = 8;
/// By-sphere columns of the self pairs' kernel: centres, velocities and J̇q̇ (x, y, z each).
constexpr int kSelfColumns = 9;

/// The self pairs' outputs, by lane of a link pair's block: unit normals (nearer − farther sphere),
/// distances, rates, J̇q̇.
struct SelfPairOutputs {
  double *nx, *ny, *nz, *x, *xd, *jdq;
};

/// The inputs of box_pair_scalars, by sphere: centres, radii, velocities relative to the box's
/// surface and J̇q̇ of the sphere centres (world), each an array over the model's spheres.
struct BoxPairInputs {
  const double *cx, *cy, *cz, *r, *vx, *vy, *vz, *ax, *ay, *az;
};
/// The outputs of box_pair_scalars, by sphere: distances, world normals, rates and J̇q̇.
struct BoxPairOutputs {
  double *x, *nx, *ny, *nz, *xd, *jdq;
};
}  // namespace internal
}  // namespace fabrics

// The repulsion kernels (internal::simd_<set>::box_pair_scalars, self_block_scalars, …), once per set.
#define FABRICS_SIMD_KERNELS <fabrics/components/kernels/repulsion_kernels.inc>
#include <fabrics/core/simd_foreach.hpp>

namespace fabrics {

/// Parameters of one repulsion component: barrier geometry and energy, forcing copy, ranges.
struct RepulsionParams {
  /// Barrier geometry ψ = k_b/x + (k_r/α)log(1 + e^{−α(x − x₀)}); acts with ẋ², so it is strong while
  /// approaching and vanishes at rest.
  BarrierParams barrier;
  /// Barrier energy gain k in Lₑ = (k/2)(1/x − 1/x_a)s(ẋ)ẋ² (x_a: the activation distance).
  double metric = 1.0;
  /// Forcing copy of the barrier: much weaker than the geometry and short-ranged, so the pairs in
  /// range do not hold the arm off its goal at rest.
  BarrierParams forcing;
  /// Pairs closer than this (m or rad) and approaching carry the barrier term.
  double activation = 0.5;
  /// Pairs closer than this carry the forcing copy (approaching or not); it is also the forcing
  /// potential's cutoff, so ψ is continuous where a pair enters or leaves the batch.
  double forcing_range = 0.25;
  /// List the approaching pairs first in the batch (the built-in repulsions; see BarrierPairs): the
  /// barrier term's kernel and pullback then skip the pairs moving away. Off, the batch keeps the
  /// order in which the pairs were found (the same terms; only sums are taken in another order).
  bool approaching_first = true;

  RepulsionParams() = default;
  /// All five values at once (the defaults of the three built-in repulsions below).
  RepulsionParams(const BarrierParams& b, double k, const BarrierParams& f, double act, double range)
      : barrier(b), metric(k), forcing(f), activation(act), forcing_range(range) {}

  /// \throws Error naming the field (prefixed by \p who) that is out of range.
  void validate(const char* who) const {
    auto pos = [&](double v, const char* name) {
      if (!(v > 0 && std::isfinite(v))) throw Error(std::string(who) + "::" + name + " must be positive");
    };
    pos(metric, "metric");
    pos(activation, "activation");
    pos(forcing_range, "forcing_range");
  }
};

/// The goal-aware final approach of ObstacleRepulsion (README "Reaching goals near obstacles").
///
/// A goal whose configuration lies a few millimetres from an object (a grasp, a tool at a fixture)
/// cannot be reached through barriers that see that object as a wall, nor past a guard that keeps
/// every pair GuardParams::margin clear. Each sphere with a known goal position c_g (the goal
/// frame's link's spheres from the goal pose; every sphere once the goal configuration is known:
/// FabricController::set_approach_configuration, set_goal_with_posture) is relieved, pair by pair,
/// as it arrives: with g = the sphere's clearance at c_g from that obstacle (its pose now) and
/// λ = 1 within inner_radius of c_g falling smoothly to 0 at outer_radius (times a factor that
/// falls from 1 to 0 as g goes from +contact_band to −contact_band: a goal that touches the
/// obstacle cannot be reached, and its pairs keep the barrier),
///   - the barrier and its forcing copy read x̃ = goal_approach_map(x): x moved out by
///     λ·max(0, reference − knee) beyond knee = max(g, min_clearance), unchanged at contact, C¹ in
///     between: at the goal the pair looks `reference` clear, so the barriers neither hold the
///     hand off nor make it creep, while the wall stays at contact;
///   - the clearance guard keeps the pair min(margin, max(g − tolerance, min_clearance) + (1 − λ)·
///     reference) clear: g − tolerance at the goal, the full margin away from it.
/// Pairs the goal does not bring within `reference`, and spheres away from their goal positions,
/// keep the full barrier and margin; no pair is ever let closer than min_clearance. λ is frozen
/// within a tick (its dependence on q is not differentiated).
struct GoalApproachParams {
  /// Relieve the pairs the goal brings close (off: every pair keeps the barrier and the margin).
  bool enabled = true;
  /// Clearance (m) the barrier treats a relieved pair as having at the goal (beyond the forcing
  /// copy's 5 cm ramp, where the barrier metric is small).
  double reference = 0.3;
  /// How far (m) below its goal clearance the guard lets a relieved pair come (the arm reaches
  /// the goal from slightly off it).
  double tolerance = 0.003;
  /// Smallest clearance (m) the guard keeps for any pair, the goal's own included (sphere
  /// tracking error of the simulated robot stays below it).
  double min_clearance = 0.002;
  /// Full relief within this distance (m) of the sphere's goal position.
  double inner_radius = 0.03;
  /// No relief beyond this distance (m) of the sphere's goal position.
  double outer_radius = 0.3;
  /// Pairs whose goal clearance g is below this (m) are relieved less, and not at all at g ≤
  /// −contact_band: a goal that touches the obstacle itself cannot be reached without contact.
  double contact_band = 0.001;

  /// \throws Error naming the field (prefixed by \p who) that is out of range.
  void validate(const std::string& who) const {
    auto nonneg = [&](double v, const char* name) {
      if (!(v >= 0 && std::isfinite(v))) throw Error(who + "::approach." + name + " must be >= 0");
    };
    nonneg(reference, "reference");
    nonneg(tolerance, "tolerance");
    if (!(min_clearance > 0 && std::isfinite(min_clearance))) throw Error(who + "::approach.min_clearance must be positive");
    nonneg(inner_radius, "inner_radius");
    if (!(contact_band > 0 && std::isfinite(contact_band))) throw Error(who + "::approach.contact_band must be positive");
    if (!(outer_radius > inner_radius && std::isfinite(outer_radius)))
      throw Error(who + "::approach.outer_radius must be finite and > inner_radius");
  }
};

/// The goal approach's distance map x̃ = f(d) of one pair at geometric distance \p d (rate \p dd):
/// f(d) = d + offset·S(d/knee) with S(u) = u²(3 − 2u) the smoothstep on [0, 1], so f(d) = d + offset
/// beyond \p knee (the goal's own clearance: the goal looks `offset` farther), f(d) = d at and below
/// contact (the barrier's wall stays where it was), C¹ in between. Returns f as the PairRelief of
/// the pair (offset = f(d) − slope·d, slope = f′(d), bend = f″(d)·ḋ²; keep left at +∞).
inline PairRelief goal_approach_map(double d, double dd, double knee, double offset) {
  PairRelief rel;
  if (d >= knee) {
    rel.offset = offset;
  } else if (d > 0) {
    const double u = d / knee;
    rel.slope = 1.0 + offset * 6.0 * u * (1.0 - u) / knee;
    rel.bend = offset * (6.0 - 12.0 * u) / (knee * knee) * dd * dd;
    rel.offset = d + offset * u * u * (3.0 - 2.0 * u) - rel.slope * d;
  }
  return rel;
}

/// Obstacle repulsion defaults: NVIDIA/UW's Franka values for the barrier (franka_fabric_config.yaml:
/// k_b 10, k_r 800, α 20, x₀ 0.25, energy gain 1); a ramp of at most 2 N per pair fading within ~5 cm
/// for the forcing; 0.5 m activation (NVIDIA's FABRICS: beyond it the barrier is small next to the
/// attractors).
struct ObstacleRepulsionParams : RepulsionParams {
  ObstacleRepulsionParams() : RepulsionParams({10.0, 800.0, 20.0, 0.25, 1e-3}, 1.0, {0.0, 2.0, 50.0, 0.05, 1e-3}, 0.5, 0.25) {}
  /// The goal-aware final approach.
  GoalApproachParams approach;
  /// Repel the spheres no joint moves (the base's, link −1) too. Off by default: nothing the
  /// controller does moves them (their Jacobian rows are zero), so their pairs only cost time.
  bool base_spheres = false;
};
/// Self-collision defaults: as for obstacles, weaker and shorter-ranged; 0.3 m activation leaves
/// enough ticks to brake when the hand sweeps past the shoulder at 1–2 m/s.
struct SelfRepulsionParams : RepulsionParams {
  SelfRepulsionParams() : RepulsionParams({1.0, 100.0, 30.0, 0.05, 1e-3}, 0.5, {0.0, 1.0, 50.0, 0.02, 1e-3}, 0.3, 0.25) {}
};
/// Joint-limit defaults on q − q_min and q_max − q (rad): the ramp starts 0.2 rad into the range
/// (franka_fabric_config's 1 rad cost many reachable goals), energy gain 1.5, 0.5 rad activation.
struct LimitRepulsionParams : RepulsionParams {
  LimitRepulsionParams() : RepulsionParams({1.0, 100.0, 20.0, 0.2, 1e-3}, 1.5, {0.0, 1.0, 50.0, 0.05, 1e-3}, 0.5, 0.25) {}
};

/// The building block of a repulsion component: one PairBatch of distances, the barrier term and its
/// forcing copy pulled back over it (batched), and the rule of which pairs carry a term. The three
/// built-in repulsions derive from it, and so can a user's (examples/custom_term/plane_barrier.hpp):
/// clear() at the start of update(), add() each candidate pair, fill the returned row with ∂x/∂q.
/// A component that also calls finish() at the end of update() may list its approaching pairs
/// first (partition_approaching_first() in its constructor; the built-ins do unless
/// RepulsionParams::approaching_first is off): pairs moving away are
/// staged and appended behind them, so the barrier term's kernel and pullback skip them
/// (PairBatch::approach_end) and the guard still visits approaching pairs first, each group in the
/// order it was added.
template <int N>
class BarrierPairs {
 public:
  /// Term and forcing from \p p (validated; errors are prefixed by \p who), room for \p capacity pairs.
  BarrierPairs(const RepulsionParams& p, const char* who, int capacity = 0)
      : term_((p.validate(who), BarrierGeometry(BarrierPotential(p.barrier))), BarrierEnergy(p.metric, p.barrier.floor, p.activation)),
        forcing_(with_cutoff(p.forcing, p.forcing_range)),
        batch_(capacity),
        sel_(2 * static_cast<size_t>(std::max(capacity, 0))),
        activation_(p.activation),
        forcing_range_(p.forcing_range) {}
  BarrierPairs(const BarrierPairs&) = delete;  // the controller's tree references it
  BarrierPairs& operator=(const BarrierPairs&) = delete;

  /// Drops the last tick's pairs.
  void clear() {
    batch_.clear();
    away_.clear();
    approaching_ = 0;
  }
  /// Offers a pair at distance \p x with rate \p xd and curvature term \p jdot_qdot. It is kept when
  /// inside the activation range and approaching, or inside the forcing range; returns the index of
  /// its Jacobian row (to be filled by the caller through row()), or −1 when it carries no term.
  /// With a \p relief (the goal approach), x, ẋ and J̇q̇ are already mapped (PairRelief: x = slope·d
  /// + offset), the ranges apply to x, and the caller scales the row by the slope.
  int add(double x, double xd, double jdot_qdot, const PairRelief& relief = {}) {
    if (!(x < activation_)) return -1;
    if (!(xd < 0) && !(x < forcing_range_)) return -1;  // moving away outside the forcing range: off
    if (xd < 0) ++approaching_;
    if (partition_ && !(xd < 0)) return kStaged + away_.push(x, xd, jdot_qdot, relief);
    return batch_.push(x, xd, jdot_qdot, relief);
  }
  /// Offers \p n candidate pairs at once, in structure-of-arrays form: distances \p x, rates \p xd,
  /// curvature terms \p jdq and, where given, their reliefs (as add()'s arguments). The rule of add()
  /// is decided for all of them before any is stored, as masks (no branch per pair on the rule),
  /// and the kept pairs are stored in candidate order. `fill(idx, m, rows)` then writes the
  /// Jacobian rows of the m candidates idx[0..m) into the (m × PairBatch<N>::padded) block \p rows
  /// (row-major, each row contiguous; lanes N… are 0 on entry and must stay 0: write whole
  /// PaddedRow values with zero padding, e.g. TickKinematics::project_padded, or only the first N
  /// columns; scaled by the slope where a relief maps x), once for the approaching
  /// pairs and once for the others. The same pairs, values and order as add() once per candidate.
  /// The reliefs may also come as arrays (ReliefArrays: entry i of each is candidate i's).
  template <class FillRows, class Relief = PairRelief>
  void add_all(int n, const double* x, const double* xd, const double* jdq, FillRows&& fill, const Relief* relief = nullptr) {
    if (n <= 0) return;
    if (static_cast<int>(sel_.size()) < 2 * n) sel_.resize(2 * static_cast<size_t>(n));  // beyond the reserved room: grows
    int* first = sel_.data();
    int* second = first + n;
    int n1 = 0, n2 = 0;  // partitioned: approaching → the batch, moving away → staged; else one list in candidate order
    approaching_ += FABRICS_SIMD_CALL(select_pairs, n, x, xd, activation_, forcing_range_, partition_, first, second, n1, n2);
    auto store = [&](PairBatch<N>& b, const int* idx, int m) {
      if (m == 0) return;
      const int begin = b.push_gathered(m, idx, x, xd, jdq, relief);
      fill(idx, m, b.padded_rows(begin, m));
    };
    store(batch_, first, n1);
    if (partition_) store(away_, second, n2);
  }
  /// Ends an update: the staged pairs moving away follow the approaching ones (see the class comment;
  /// nothing to do without partition_approaching_first()).
  void finish() {
    batch_.append(away_);
    away_.clear();
  }
  /// Jacobian row \p k (an index add() returned in this update), writable.
  [[nodiscard]] auto row(int k) { return k >= kStaged ? away_.row(k - kStaged) : batch_.row(k); }
  /// Room for \p capacity pairs, so updates do not allocate.
  void reserve_pairs(int capacity) {
    batch_.reserve(capacity);
    if (partition_) away_.reserve(capacity);
    if (sel_.size() < 2 * static_cast<size_t>(capacity)) sel_.resize(2 * static_cast<size_t>(capacity));
  }

  /// The batch of the last update.
  [[nodiscard]] const PairBatch<N>& pairs() const { return batch_; }
  /// Pairs of the last update that are approaching (they carry the barrier term).
  [[nodiscard]] int approaching() const { return approaching_; }
  /// pull(batch, barrier term).
  [[nodiscard]] auto geometry() const { return pull(batch_, term_); }
  /// pull(batch, forcing copy).
  [[nodiscard]] auto forcing() const { return pull(batch_, forcing_); }
  /// The barrier term.
  [[nodiscard]] const BarrierTerm& term() const { return term_; }
  /// The forcing potential.
  [[nodiscard]] const BarrierPotential& forcing_potential() const { return forcing_; }
  /// The activation range.
  [[nodiscard]] double activation() const { return activation_; }

 protected:
  /// From now on add() stages the pairs moving away until finish() (see the class comment).
  void partition_approaching_first() {
    partition_ = true;
    away_.reserve(batch_.capacity());
  }

 private:
  static constexpr int kStaged = 1 << 30;  // add()'s indices of staged rows start here
  static BarrierParams with_cutoff(BarrierParams b, double cutoff) {
    b.cutoff = std::min(b.cutoff, cutoff);
    return b;
  }

  BarrierTerm term_;
  BarrierPotential forcing_;
  PairBatch<N> batch_;
  PairBatch<N> away_;  // this update's pairs moving away, until finish()
  std::vector<int> sel_;  // add_all's kept candidates: approaching ones, then (partitioned) the others
  double activation_, forcing_range_;
  int approaching_ = 0;
  bool partition_ = false;
};

/// Repulsion from the world's obstacles: every collision sphere × obstacle pair whose signed
/// distance x = d(c) − r is within the activation range. The links' bounding spheres screen the
/// pairs first; a box then evaluates the spheres of the links that pass in one packet pass over
/// the tick's by-sphere arrays (distance, normal, rate and curvature of every sphere in the span,
/// no gather), other shapes query each sphere their bounding box lets through. Moving obstacles: ẋ
/// is the rate relative to the obstacle's surface velocity.
template <int N>
class ObstacleRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = ObstacleRepulsionParams;  ///< its parameters
  static constexpr bool tick_only = true;  ///< update() reads only the tick and its own members

  /// \throws Error on a bad parameter.
  ObstacleRepulsion(const RobotModel<N>& model, const Params& p)
      : Base(p, "ObstacleRepulsionParams", static_cast<int>(model.spheres.size()) * 16),
        model_(&model),
        approach_((p.approach.validate("ObstacleRepulsionParams"), p.approach)),
        first_link_(p.base_spheres ? -1 : 0) {
    const int S = static_cast<int>(model.spheres.size());
    radius_.resize(S);
    for (int s = 0; s < S; ++s) radius_[s] = model.spheres[s].radius;
    for (Eigen::ArrayXd* a : {&x_, &lambda_, &nx_, &ny_, &nz_, &xd_, &jdq_}) a->setZero(S);
    rel_v_.setZero(S, 3);  // the box pass's packets read entries beyond a span: always finite
    for (Eigen::ArrayXd* a : {&rel_offset_, &rel_slope_, &rel_bend_, &rel_keep_}) a->resize(S);
    clear_reliefs(0, S);  // none but where a box pass relieves, until its add_all
    weighted_.reserve(static_cast<size_t>(S));
    lambda_.setZero();
    goal_centers_.setZero(S, 3);
    has_goal_.assign(static_cast<size_t>(S), 0);
    goal_list_.reserve(static_cast<size_t>(S));
    if (p.approaching_first) this->partition_approaching_first();
  }

  /// The goal approach from a goal pose: the spheres on the link of frame \p frame get their goal
  /// positions from \p X_BG (the pose of that frame at the goal); the others get none. Called by
  /// FabricController::set_goal.
  void set_goal_pose(const Eigen::Isometry3d& X_BG, int frame) {
    const RobotModel<N>& m = *model_;
    std::fill(has_goal_.begin(), has_goal_.end(), 0);
    if (frame < 0 || frame >= static_cast<int>(m.frames.size())) throw Error("ObstacleRepulsion::set_goal_pose: no frame " + std::to_string(frame));
    const Frame& f = m.frames[frame];
    const Eigen::Isometry3d X_BL = X_BG * f.X_link_frame.inverse();  // the link's pose at the goal
    for (size_t s = 0; s < m.spheres.size(); ++s) {
      if (m.spheres[s].link != f.link || f.link < 0) continue;
      goal_centers_.row(static_cast<Eigen::Index>(s)) = (X_BL * m.spheres[s].center).transpose();
      has_goal_[s] = 1;
    }
    goal_changed();
  }
  /// The goal approach from the configuration \p q_goal the arm will have at the goal: every
  /// sphere gets its goal position. \throws Error if \p q_goal is not finite.
  void set_goal_configuration(const Vec<N>& q_goal) {
    if (!q_goal.allFinite()) throw Error("ObstacleRepulsion::set_goal_configuration: q_goal is not finite");
    KinematicsData<N> kin(*model_);
    forward_kinematics(*model_, kin, q_goal);
    sphere_kinematics(*model_, kin);
    goal_centers_ = kin.sphere_centers;
    for (size_t s = 0; s < has_goal_.size(); ++s) has_goal_[s] = model_->spheres[s].link >= 0;
    goal_changed();
  }
  /// No goal positions: every pair keeps the full barrier and margin.
  void clear_goal() {
    std::fill(has_goal_.begin(), has_goal_.end(), 0);
    goal_changed();
  }
  /// Spheres with a goal position.
  [[nodiscard]] int goal_spheres() const { return static_cast<int>(std::count(has_goal_.begin(), has_goal_.end(), 1)); }
  /// The goal approach's relief weight λ of sphere \p s in the last update (0: none, 1: full).
  [[nodiscard]] double approach_weight(int s) const { return lambda_[s]; }
  /// Room for every pair of \p world, so updates do not allocate.
  void reserve(const World& world) {
    this->reserve_pairs(static_cast<int>(model_->spheres.size()) * std::max<int>(1, static_cast<int>(world.size())));
    reserve_goal_clearances(static_cast<int>(world.size()));
  }

  /// This tick's sphere–obstacle pairs.
  void update(const TickKinematics<N>& tick) {
    this->clear();
    min_clearance_ = std::numeric_limits<double>::infinity();
    const World* world = tick.world();
    if (!world) return;
    update_approach(tick);
    const double act = this->activation();
    int o = -1;  // the obstacle's index in the world
    for (const Obstacle& ob : world->obstacles()) {
      ++o;
      const Aabb box = ob.aabb();
      const bool is_box = ob.type == ShapeType::kBox;
      // a box's candidates: each run of consecutive links that pass the screen, one span of spheres
      // (a link's spheres are contiguous)
      int begin = 0, end = 0;  // the open run
      for (int k = first_link_; k < N; ++k) {
        const int s_begin = tick.kin.link_begin[k + 1], s_end = tick.kin.link_begin[k + 2];
        const double reach = tick.link_radius(k) + act;
        const bool pass = tick.link_radius(k) >= 0 && !ob.allows_contact(k) &&
                          box.squared_distance(tick.link_center(k)) <= reach * reach;  // broad phase: link
        if (!pass) continue;
        if (!is_box) {
          add_pairs(tick, ob, box, s_begin, s_end);
        } else if (s_begin == end) {
          end = s_end;  // extends the run
        } else {
          if (end > begin) add_box_pairs(tick, ob, o, begin, end);
          begin = s_begin;
          end = s_end;
        }
      }
      if (end > begin) add_box_pairs(tick, ob, o, begin, end);
    }
    this->finish();
  }
  /// The clearance guard watches every pair of the batch.
  [[nodiscard]] const PairBatch<N>& guard_pairs() const { return this->pairs(); }
  /// Approaching pairs and the smallest clearance seen.
  void report(ComponentStats& s) const {
    s.obstacle_pairs = this->approaching();
    s.min_clearance = min_clearance_;
  }
  /// Smallest sphere–obstacle distance seen in the last update (m; +∞ without obstacles in range).
  [[nodiscard]] double min_clearance() const { return min_clearance_; }

 private:
  /// Offers the pair of sphere \p s and \p ob whose surface query is \p sq.
  void offer(const TickKinematics<N>& tick, const Obstacle& ob, int s, const SurfaceQuery& sq, const Eigen::Vector3d& rel) {
    const double r = model_->spheres[s].radius;
    const double x = sq.distance - r;
    const double xd = sq.normal.dot(rel), jdq = sq.normal.dot(tick.sphere_accel(s)) + sq.curvature;
    if (lambda_[s] > 0) {  // the goal approach (GoalApproachParams)
      double xt = x, xdt = xd, jdqt = jdq;
      const PairRelief rel = relieve(s, ob.signed_distance(Eigen::Vector3d(goal_centers_.row(s).transpose())) - r, xt, xdt, jdqt);
      const int row = this->add(xt, xdt, jdqt, rel);
      if (row >= 0) {
        tick.project(sq.normal, s, this->row(row));
        if (rel.slope != 1.0) this->row(row) *= rel.slope;
      }
      return;
    }
    const int row = this->add(x, xd, jdq);
    if (row >= 0) tick.project(sq.normal, s, this->row(row));
  }
  /// The relief weights λ of this tick: smoothstep of the spheres' distances to their goal positions.
  void update_approach(const TickKinematics<N>& tick) {
    weighted_.clear();
    if (!approach_.enabled) return;
    const double in = approach_.inner_radius, out = approach_.outer_radius;
    const auto& C = tick.kin.sphere_centers;
    for (const int s : goal_list_) {  // the others' weights stay 0 (goal_changed)
      const double d = (C.row(s) - goal_centers_.row(s)).norm();
      const double u = std::clamp((out - d) / (out - in), 0.0, 1.0);
      lambda_[s] = u * u * (3.0 - 2.0 * u);
      if (lambda_[s] > 0) weighted_.push_back(s);
    }
  }
  /// After a new goal (or none): the list of spheres with a goal position, every weight 0 until the
  /// next update, and the goal clearances cached per box stale.
  void goal_changed() {
    goal_list_.clear();
    for (size_t s = 0; s < has_goal_.size(); ++s)
      if (has_goal_[s]) goal_list_.push_back(static_cast<int>(s));
    lambda_.setZero();
    ++goal_stamp_;
  }
  /// Any shape: each sphere screened by the obstacle's bounding box, then queried.
  void add_pairs(const TickKinematics<N>& tick, const Obstacle& ob, const Aabb& box, int s_begin, int s_end) {
    const double act = this->activation();
    for (int s = s_begin; s < s_end; ++s) {
      const Eigen::Vector3d c = tick.sphere_center(s);
      const double r = model_->spheres[s].radius;
      if (box.squared_distance(c) > (r + act) * (r + act)) continue;  // broad phase: sphere
      const Eigen::Vector3d rel = tick.sphere_velocity(s) - ob.velocity_at(c);
      const SurfaceQuery sq = ob.surface(c, rel, r + act);  // normal and curvature only in range
      min_clearance_ = std::min(min_clearance_, sq.distance - r);
      if (sq.full) offer(tick, ob, s, sq, rel);
    }
  }
  /// Boxes: every scalar of the spheres [\p begin, \p end) (a run of links that passed the screen)
  /// in one branch-free pass straight from the tick's by-sphere columns (internal::box_pair_scalars,
  /// over the build's packets; no gather), then the batch rule over the span (BarrierPairs::add_all)
  /// and the rows nᵀJ_s of the kept pairs.
  void add_box_pairs(const TickKinematics<N>& tick, const Obstacle& ob, int o, int begin, int end) {
    const double act = this->activation();
    const int S = static_cast<int>(radius_.size());
    const Eigen::Matrix3d& R = ob.X_WO.linear();
    const Eigen::Vector3d& t = ob.X_WO.translation();
    const Eigen::Vector3d h = 0.5 * ob.size;
    const auto& C = tick.kin.sphere_centers;
    const auto& V = tick.sphere_velocities();
    const auto& Acc = tick.kin.sphere_jdot_qdot;
    internal::BoxPairInputs in{C.col(0).data(), C.col(1).data(), C.col(2).data(), radius_.data(), V.col(0).data(), V.col(1).data(),
                               V.col(2).data(),  Acc.col(0).data(), Acc.col(1).data(), Acc.col(2).data()};
    if (ob.is_moving()) {  // velocities relative to the obstacle's surface
      for (int s = begin; s < end; ++s) {
        const Eigen::Vector3d v = tick.sphere_velocity(s) - ob.velocity_at(tick.sphere_center(s));
        for (int a = 0; a < 3; ++a) rel_v_(s, a) = v[a];
      }
      in.vx = rel_v_.col(0).data();
      in.vy = rel_v_.col(1).data();
      in.vz = rel_v_.col(2).data();
    }
    double *x = x_.data(), *xd = xd_.data(), *jdq = jdq_.data();
    min_clearance_ = std::min(min_clearance_, FABRICS_SIMD_CALL(box_pair_scalars, begin, end, S, R, t, h, in, {x, nx_.data(), ny_.data(), nz_.data(), xd, jdq}));
    // the goal approach (GoalApproachParams) on the spheres of the span with a relief weight that
    // are in range, pair by pair (relieve: the same arithmetic as every other shape's pairs), with
    // the goal positions' clearances from this box (cached per box and goal)
    // (the clearances are fetched at the first sphere in range: none in range, none fetched)
    const auto first = std::lower_bound(weighted_.begin(), weighted_.end(), begin);
    const auto last = std::lower_bound(first, weighted_.end(), end);
    const double* g = nullptr;
    for (auto it = first; it != last; ++it) {
      const int s = *it;
      if (!(x[s] < act)) continue;
      if (!g) g = goal_clearances(ob, o, R, t, h);
      const PairRelief r = relieve(s, g[s], x[s], xd[s], jdq[s]);
      rel_offset_[s] = r.offset;
      rel_slope_[s] = r.slope;
      rel_bend_[s] = r.bend;
      rel_keep_[s] = r.keep;
    }
    const bool relieved = g != nullptr;
    // rows nᵀ J_s (J_s is 0 beyond its link's joints; times the slope where relieved: J = slope·∂d/∂q)
    const double *nx = nx_.data(), *ny = ny_.data(), *nz = nz_.data(), *J = tick.sphere_jacobian_by_sphere(0);
    const double* slope = relieved ? rel_slope_.data() : nullptr;
    const ReliefArrays reliefs{rel_offset_.data() + begin, rel_slope_.data() + begin, rel_bend_.data() + begin, rel_keep_.data() + begin};
    this->add_all(
        end - begin, x + begin, xd + begin, jdq + begin,
        [&](const int* idx, int count, auto&& rows) {
          FABRICS_SIMD_CALL(project_rows<N>, count, idx, begin, nullptr, J, nx, ny, nz, nullptr, rows.data(), slope);
        },
        relieved ? &reliefs : nullptr);
    if (relieved) clear_reliefs(*first, *(last - 1) + 1 - *first);  // the rest stays none
  }
  /// No relief for the spheres [\p begin, \p begin + \p n) of the by-sphere relief columns.
  void clear_reliefs(int begin, int n) {
    rel_offset_.segment(begin, n).setZero();
    rel_slope_.segment(begin, n).setOnes();
    rel_bend_.segment(begin, n).setZero();
    rel_keep_.segment(begin, n).setConstant(std::numeric_limits<double>::infinity());
  }
  /// Room for the goal clearances of \p obstacles boxes (beyond it goal_clearances grows: allocates).
  void reserve_goal_clearances(int obstacles) {
    if (obstacles <= static_cast<int>(goal_x_for_.size())) return;
    goal_x_.conservativeResize(lambda_.size(), obstacles);
    goal_x_for_.resize(static_cast<size_t>(obstacles));
    goal_x_stamp_.resize(static_cast<size_t>(obstacles), 0);
  }
  /// The clearances (m) of every sphere's goal position from box \p ob, the world's obstacle \p o
  /// (rotation \p R, centre \p t, half sizes \p h), by sphere: computed once per goal and box pose
  /// (so every tick for a moving box) and kept in column o of goal_x_.
  const double* goal_clearances(const Obstacle& ob, int o, const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& h) {
    reserve_goal_clearances(o + 1);
    double* g = goal_x_.col(o).data();
    const size_t k = static_cast<size_t>(o);
    if (goal_x_stamp_[k] != goal_stamp_ || goal_x_for_[k] != ob) {
      const int S = static_cast<int>(lambda_.size());
      FABRICS_SIMD_CALL(box_distances, 0, S, S, R, t, h, goal_centers_.col(0).data(), goal_centers_.col(1).data(), goal_centers_.col(2).data(),
                              radius_.data(), g);
      goal_x_for_[k] = ob;
      goal_x_stamp_[k] = goal_stamp_;
    }
    return g;
  }
  /// The goal approach's relief of a pair of sphere \p s whose goal position is \p g clear of the
  /// obstacle: maps its distance \p x, rate \p xd and J̇q̇ \p jdq in place and returns the relief
  /// (none, and nothing mapped, where the sphere has no relief weight).
  PairRelief relieve(int s, double g, double& x, double& xd, double& jdq) const {
    if (!(lambda_[s] > 0)) return PairRelief{};
    const GoalApproachParams& a = approach_;
    // a goal that itself touches the obstacle (g ≤ −contact_band) cannot be reached: no relief
    const double lam = lambda_[s] * std::clamp((g + a.contact_band) / (2.0 * a.contact_band), 0.0, 1.0);
    const double knee = std::max(g, a.min_clearance);
    const double offset = lam * std::max(0.0, a.reference - knee);
    PairRelief rel = goal_approach_map(x, xd, knee, offset);
    rel.keep = std::max(g - a.tolerance, a.min_clearance) + (1.0 - lam) * a.reference;
    x = rel.slope * x + rel.offset;
    xd = rel.slope * xd;
    jdq = rel.slope * jdq + rel.bend;
    return rel;
  }

  const RobotModel<N>* model_;
  GoalApproachParams approach_;
  int first_link_;               // −1: the base's spheres are repelled too
  Eigen::ArrayXd radius_;        // sphere radii, model order
  Eigen::ArrayXd lambda_;        // this tick's relief weights of the goal approach
  // the box pass's scalars by sphere (one box at a time): distances, world normals, rates, J̇q̇
  // and the goal approach's reliefs (none but within a box's add_box_pairs)
  Eigen::ArrayXd x_, nx_, ny_, nz_, xd_, jdq_, rel_offset_, rel_slope_, rel_bend_, rel_keep_;
  Eigen::ArrayXXd goal_x_;             // column o: the goal positions' clearances from the world's box o, by sphere
  std::vector<Obstacle> goal_x_for_;   // the box (as it was) each column was computed for
  std::vector<unsigned> goal_x_stamp_;  // the goal (goal_stamp_) each column was computed for
  unsigned goal_stamp_ = 1;            // bumped by every new goal
  Eigen::Matrix<double, Eigen::Dynamic, 3> rel_v_;  // sphere velocities relative to a moving box's surface
  Eigen::Matrix<double, Eigen::Dynamic, 3> goal_centers_;  // spheres' goal positions (base frame)
  std::vector<char> has_goal_;   // sphere s has a goal position
  std::vector<int> goal_list_;   // the spheres with a goal position, ascending
  std::vector<int> weighted_;    // this tick's spheres with a relief weight > 0, ascending
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

/// Repulsion between the model's self-collision sphere pairs (RobotModel::self_pairs): x = ‖c_a − c_b‖
/// − r_a − r_b. The pairs are grouped by link pair; a link pair whose bounding spheres are within
/// reach is evaluated as one dense block (every sphere of the nearer link against every sphere of
/// the farther one, the unlisted combinations masked), straight from the sphere columns: no
/// per-pair screen, gather or branch. The batch lists a link pair's pairs by nearer-link sphere,
/// then farther-link sphere (a pair listed twice counts once).
template <int N>
class SelfRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = SelfRepulsionParams;  ///< its parameters
  static constexpr bool tick_only = true;  ///< update() reads only the tick and its own members

  /// \throws Error on a bad parameter or a self pair naming no sphere of the model.
  SelfRepulsion(const RobotModel<N>& model, const Params& p)
      : Base(p, "SelfRepulsionParams", static_cast<int>(model.self_pairs.size())) {
    constexpr int K = internal::kSelfSlots;
    const int S = static_cast<int>(model.spheres.size());
    std::array<int, N + 2> begin{};  // spheres of link k (−1 = base) are [begin[k + 1], begin[k + 2]), as the tick's
    for (const CollisionSphere& sp : model.spheres)
      for (int k = sp.link + 2; k < N + 2; ++k) ++begin[static_cast<size_t>(k)];
    int slots = 0;  // each link's padded slots
    for (int l = -1; l < N; ++l) {
      slot_[static_cast<size_t>(l + 1)] = slots;
      const int n = begin[static_cast<size_t>(l + 2)] - begin[static_cast<size_t>(l + 1)];
      slots += (n + K - 1) / K * K;
    }
    stride_ = std::max(slots, K);
    pad_.setZero(internal::kSelfColumns * stride_);  // padding stays 0: finite in every lane the kernel reads
    // the listed pairs by link pair (nearer, farther), as (nearer-link sphere, farther-link sphere)
    std::vector<std::array<int, 4>> listed;  // nearer link, farther link, nearer sphere, farther sphere
    for (const auto& [s, t] : model.self_pairs) {
      if (s < 0 || t < 0 || s >= S || t >= S || s == t)
        throw Error("SelfRepulsion: self pair (" + std::to_string(s) + ", " + std::to_string(t) + ") names no pair of the model's " +
                    std::to_string(S) + " spheres");
      const int ls = model.spheres[s].link, lt = model.spheres[t].link;
      const bool swap = ls > lt || (ls == lt && s > t);
      listed.push_back(swap ? std::array<int, 4>{lt, ls, t, s} : std::array<int, 4>{ls, lt, s, t});
    }
    std::sort(listed.begin(), listed.end());
    listed.erase(std::unique(listed.begin(), listed.end()), listed.end());
    // a block per link pair: the nearer link's spheres that have a pair (rows), against the slots of
    // the farther link from the first listed one's to the last's (whole kSelfSlots)
    for (size_t i = 0; i < listed.size(); ++i) {
      const auto& [lo, hi, a, c] = listed[i];
      if (i == 0 || lo != groups_.back().link_a || hi != groups_.back().link_b) {
        Group g;
        g.link_a = lo;
        g.link_b = hi;
        g.row0 = static_cast<int>(rows_.size());
        g.j0 = std::numeric_limits<int>::max();
        groups_.push_back(g);
      }
      Group& g = groups_.back();
      if (g.na == 0 || rows_.back() != a) {
        rows_.push_back(a);
        ++g.na;
      }
      const int j = c - begin[static_cast<size_t>(hi + 1)];  // slot within the farther link's
      g.j0 = std::min(g.j0, j / K * K);
      g.nb = std::max(g.nb, j + 1);  // the span's end, for now
    }
    int lanes = 0, widest = K;
    for (Group& g : groups_) {
      g.nb = (g.nb - g.j0 + K - 1) / K * K;
      g.lane0 = lanes;
      lanes += g.na * g.nb;
      widest = std::max(widest, g.na * g.nb);
    }
    rr_.assign(static_cast<size_t>(lanes), -std::numeric_limits<double>::infinity());  // no pair
    far_.assign(static_cast<size_t>(lanes), 0);
    for (const Group& g : groups_)
      for (int k = 0; k < g.na * g.nb; ++k)
        far_[static_cast<size_t>(g.lane0 + k)] = std::min(begin[static_cast<size_t>(g.link_b + 1)] + g.j0 + k % g.nb, S - 1);
    for (size_t i = 0, gi = 0, r = 0; i < listed.size(); ++i) {  // listed and groups_ / rows_ run in the same order
      const auto& [lo, hi, a, c] = listed[i];
      while (groups_[gi].link_a != lo || groups_[gi].link_b != hi) ++gi;
      const Group& g = groups_[gi];
      r = std::max(r, static_cast<size_t>(g.row0));
      while (rows_[r] != a) ++r;
      const int j = c - begin[static_cast<size_t>(hi + 1)] - g.j0;
      rr_[static_cast<size_t>(g.lane0 + (static_cast<int>(r) - g.row0) * g.nb + j)] = model.spheres[a].radius + model.spheres[c].radius;
    }
    for (Eigen::ArrayXd* v : {&nx_, &ny_, &nz_, &x_, &xd_, &jdq_}) v->setZero(widest);
    this->reserve_pairs(std::max(widest, static_cast<int>(listed.size())));  // add_all's selection over a whole block
    for (int l = 0; l <= N; ++l)
      for (int j = 0; j < PairBatch<N>::padded; ++j) from_joint_[l][j] = j >= l && j < N ? -1.0 : -0.0;
    if (p.approaching_first) this->partition_approaching_first();
  }

  /// This tick's self pairs: per link pair that passes the bounding-sphere screen, one dense block
  /// pass (distance, normal, rate, J̇q̇ of every sphere pair; internal::self_block_scalars) and
  /// add_all over its lanes.
  void update(const TickKinematics<N>& tick) {
    this->clear();
    double best = std::numeric_limits<double>::infinity();
    const double act = this->activation();
    const auto& C = tick.kin.sphere_centers;
    const auto& V = tick.sphere_velocities();
    const auto& Acc = tick.kin.sphere_jdot_qdot;
    const double* cols[internal::kSelfColumns] = {C.col(0).data(),   C.col(1).data(),   C.col(2).data(),
                                                  V.col(0).data(),   V.col(1).data(),   V.col(2).data(),
                                                  Acc.col(0).data(), Acc.col(1).data(), Acc.col(2).data()};
    bool packed = false;
    double *nx = nx_.data(), *ny = ny_.data(), *nz = nz_.data(), *x = x_.data(), *xd = xd_.data(), *jdq = jdq_.data();
    for (const Group& g : groups_) {
      const double reach = tick.link_radius(g.link_a) + tick.link_radius(g.link_b) + act;
      if ((tick.link_center(g.link_a) - tick.link_center(g.link_b)).squaredNorm() > reach * reach) continue;
      if (!packed) {  // the farther links' spheres in their padded slots, once a tick
        pack(tick, cols);
        packed = true;
      }
      const double* b = pad_.data() + slot_[static_cast<size_t>(g.link_b + 1)] + g.j0;
      best = std::min(best, FABRICS_SIMD_CALL(self_block_scalars, g.na, rows_.data() + g.row0, g.nb, cols, b, stride_, rr_.data() + g.lane0, act,
                                                         {nx, ny, nz, x, xd, jdq}));
      // rows nᵀ(J_b − J_a) with n = (c_b − c_a)/ρ: the joints both links share move them rigidly
      // (that column is 0); the others move only the farther link's sphere b
      const int* far = far_.data() + g.lane0;
      const typename PairBatch<N>::PaddedRow& mask = from_joint_[static_cast<size_t>(g.link_a + 1)];
      this->add_all(g.na * g.nb, x, xd, jdq, [&](const int* idx, int count, auto&& rows) {
        // J_b is 0 beyond its link's joints; the mask −1/0 clears the shared ones and flips the sign
        FABRICS_SIMD_CALL(project_rows<N>, count, idx, 0, far, tick.sphere_jacobian_by_sphere(0), nx, ny, nz, mask.data(), rows.data());
      });
    }
    this->finish();
    min_clearance_ = best;
  }
  /// The clearance guard watches every pair of the batch.
  [[nodiscard]] const PairBatch<N>& guard_pairs() const { return this->pairs(); }
  /// Approaching pairs and the smallest clearance seen.
  void report(ComponentStats& s) const {
    s.self_pairs = this->approaching();
    s.min_self_clearance = min_clearance_;
  }
  /// Smallest self-pair distance of the link pairs within reach in the last update (m; +∞ when no
  /// link pair was near).
  [[nodiscard]] double min_clearance() const { return min_clearance_; }

 private:
  /// A link pair's block: nearer and farther link, its na rows (the nearer link's spheres
  /// rows_[row0…row0 + na) that have a pair), the farther link's slots [j0, j0 + nb) (from its first
  /// slot), the block's first lane in rr_ / far_.
  struct Group {
    int link_a = 0, link_b = 0, row0 = 0, na = 0, j0 = 0, nb = 0, lane0 = 0;
  };
  /// Copies the tick's sphere columns \p cols into each link's padded slots.
  void pack(const TickKinematics<N>& tick, const double* const* cols) {
    for (int l = -1; l < N; ++l) {
      const int s0 = tick.kin.link_begin[static_cast<size_t>(l + 1)], n = tick.kin.link_begin[static_cast<size_t>(l + 2)] - s0;
      double* dst = pad_.data() + slot_[static_cast<size_t>(l + 1)];
      for (int c = 0; c < internal::kSelfColumns; ++c) std::copy(cols[c] + s0, cols[c] + s0 + n, dst + c * stride_);
    }
  }

  std::vector<Group> groups_;
  std::vector<int> rows_;   // the blocks' rows: nearer-link spheres
  std::vector<double> rr_;  // per block lane: the pair's radius sum, −∞ where no pair is listed
  std::vector<int> far_;    // per block lane: the farther link's sphere
  std::array<int, N + 1> slot_{};  // link l's first slot in pad_ (l = −1…N−1 at l + 1)
  int stride_ = 0;                 // slots per column of pad_
  Eigen::ArrayXd pad_;             // kSelfColumns columns of stride_ slots: each link's spheres, padded with 0
  std::array<typename PairBatch<N>::PaddedRow, N + 1> from_joint_;  // lanes j ≥ l are −1 (l = 0…N), the others −0: nᵀ(J_b − J_a) = −(nᵀJ_b) on the joints link b alone moves
  Eigen::ArrayXd nx_, ny_, nz_, x_, xd_, jdq_;  // one block's normals, distances, rates, J̇q̇ (by lane)
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

/// Joint-limit barriers on x = q − q_min and x = q_max − q of every joint with limits (rows ±eⱼ).
template <int N>
class LimitRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = LimitRepulsionParams;  ///< its parameters
  static constexpr bool tick_only = true;  ///< update() reads only the tick and its own members

  /// \throws Error on a bad parameter.
  LimitRepulsion(const RobotModel<N>& model, const Params& p) : Base(p, "LimitRepulsionParams", 2 * N), model_(&model) {
    if (p.approaching_first) this->partition_approaching_first();
  }
  /// This tick's limits in range.
  void update(const TickKinematics<N>& tick) {
    this->clear();
    const RobotModel<N>& m = *model_;
    const Vec<N>& q = tick.q();
    const Vec<N>& qd = tick.qd();
    for (int j = 0; j < N; ++j) {
      if (m.joint_types[j] == JointType::kContinuous) continue;
      for (int side = 0; side < 2; ++side) {
        const double sign = side == 0 ? 1.0 : -1.0;
        const double x = side == 0 ? q[j] - m.q_min[j] : m.q_max[j] - q[j];
        const int row = this->add(x, sign * qd[j], 0.0);
        if (row < 0) continue;
        this->row(row).setZero();
        this->row(row)[j] = sign;
      }
    }
    this->finish();
  }
  /// Approaching limits.
  void report(ComponentStats& s) const { s.limit_barriers = this->approaching(); }

 private:
  const RobotModel<N>* model_;
};

}  // namespace fabrics
