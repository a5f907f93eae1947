/// \file
/// The thesis's distance-space repulsion (section 3.3.3) as three components: every robot sphere ×
/// nearby obstacle, every self-collision sphere pair, and the joint limits. Each fills one PairBatch
/// per tick straight from the sphere kinematics (distances, rates, J̇q̇ and the Jacobian rows), and
/// pulls back a barrier term and its weaker forcing copy over the whole batch at once (both read the
/// same distances). Pairs moving away outside the forcing range are not in the batch. Units: SI.
#pragma once

#include <fabrics/components/component.hpp>

#include <algorithm>
#include <vector>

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
  double activation_, forcing_range_;
  int approaching_ = 0;
  bool partition_ = false;
};

/// Repulsion from the world's obstacles: every collision sphere × obstacle pair whose signed
/// distance x = d(c) − r is within the activation range (link and sphere bounding boxes screen the
/// pairs first; the normal and curvature are computed only in range). Moving obstacles: ẋ is the
/// rate relative to the obstacle's surface velocity.
template <int N>
class ObstacleRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = ObstacleRepulsionParams;  ///< its parameters

  /// \throws Error on a bad parameter.
  ObstacleRepulsion(const RobotModel<N>& model, const Params& p)
      : Base(p, "ObstacleRepulsionParams", static_cast<int>(model.spheres.size()) * 16),
        model_(&model),
        approach_((p.approach.validate("ObstacleRepulsionParams"), p.approach)),
        first_link_(p.base_spheres ? -1 : 0) {
    const int S = static_cast<int>(model.spheres.size());
    radius_.resize(S);
    for (int s = 0; s < S; ++s) radius_[s] = model.spheres[s].radius;
    for (Eigen::ArrayXd* a : {&px_, &py_, &pz_, &x_, &lambda_}) a->resize(S);
    lambda_.setZero();
    goal_centers_.setZero(S, 3);
    has_goal_.assign(static_cast<size_t>(S), 0);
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
  }
  /// No goal positions: every pair keeps the full barrier and margin.
  void clear_goal() { std::fill(has_goal_.begin(), has_goal_.end(), 0); }
  /// Spheres with a goal position.
  [[nodiscard]] int goal_spheres() const { return static_cast<int>(std::count(has_goal_.begin(), has_goal_.end(), 1)); }
  /// The goal approach's relief weight λ of sphere \p s in the last update (0: none, 1: full).
  [[nodiscard]] double approach_weight(int s) const { return lambda_[s]; }
  /// Room for every pair of \p world, so updates do not allocate.
  void reserve(const World& world) {
    this->reserve_pairs(static_cast<int>(model_->spheres.size()) * std::max<int>(1, static_cast<int>(world.size())));
  }

  /// This tick's sphere–obstacle pairs.
  void update(const TickKinematics<N>& tick) {
    this->clear();
    min_clearance_ = std::numeric_limits<double>::infinity();
    const World* world = tick.world();
    if (!world) return;
    update_approach(tick);
    const double act = this->activation();
    for (const Obstacle& ob : world->obstacles()) {
      const Aabb box = ob.aabb();
      for (int k = first_link_; k < N; ++k) {
        if (tick.link_radius(k) < 0 || ob.allows_contact(k)) continue;
        const double reach = tick.link_radius(k) + act;
        if (box.squared_distance(tick.link_center(k)) > reach * reach) continue;  // broad phase: link
        const int s_begin = tick.kin.link_begin[k + 1], s_end = tick.kin.link_begin[k + 2];
        if (ob.type == ShapeType::kBox)
          add_box_pairs(tick, ob, s_begin, s_end);
        else
          add_pairs(tick, ob, box, s_begin, s_end);
      }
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
      const GoalApproachParams& a = approach_;
      const double g = ob.signed_distance(Eigen::Vector3d(goal_centers_.row(s).transpose())) - r;
      // a goal that itself touches the obstacle (g ≤ −contact_band) cannot be reached: no relief
      const double lam = lambda_[s] * std::clamp((g + a.contact_band) / (2.0 * a.contact_band), 0.0, 1.0);
      const double knee = std::max(g, a.min_clearance);
      const double offset = lam * std::max(0.0, a.reference - knee);
      PairRelief rel = goal_approach_map(x, xd, knee, offset);
      rel.keep = std::max(g - a.tolerance, a.min_clearance) + (1.0 - lam) * a.reference;
      const double xt = rel.slope * x + rel.offset;
      const int row = this->add(xt, rel.slope * xd, rel.slope * jdq + rel.bend, rel);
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
    if (!approach_.enabled) return;
    const double in = approach_.inner_radius, out = approach_.outer_radius;
    for (Eigen::Index s = 0; s < lambda_.size(); ++s) {
      if (!has_goal_[static_cast<size_t>(s)]) {
        lambda_[s] = 0.0;
        continue;
      }
      const double d = (tick.kin.sphere_centers.row(s) - goal_centers_.row(s)).norm();
      const double u = std::clamp((out - d) / (out - in), 0.0, 1.0);
      lambda_[s] = u * u * (3.0 - 2.0 * u);
    }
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
  /// Boxes: the signed distances of a link's spheres in one pass in the box frame (q = |p| − h,
  /// d = ‖max(q, 0)‖ + min(max qₖ, 0); a plain loop the compiler vectorises), the normal and
  /// curvature only for the spheres in range, from the same box-frame points.
  void add_box_pairs(const TickKinematics<N>& tick, const Obstacle& ob, int s_begin, int s_end) {
    const int n = s_end - s_begin;
    const double act = this->activation();
    const Eigen::Matrix3d& R = ob.X_WO.linear();
    const Eigen::Vector3d& t = ob.X_WO.translation();
    const double r00 = R(0, 0), r10 = R(1, 0), r20 = R(2, 0), r01 = R(0, 1), r11 = R(1, 1), r21 = R(2, 1), r02 = R(0, 2),
                 r12 = R(1, 2), r22 = R(2, 2);
    const double tx = t.x(), ty = t.y(), tz = t.z(), hx = 0.5 * ob.size.x(), hy = 0.5 * ob.size.y(), hz = 0.5 * ob.size.z();
    const auto& C = tick.kin.sphere_centers;
    const double* cx = C.col(0).data() + s_begin;
    const double* cy = C.col(1).data() + s_begin;
    const double* cz = C.col(2).data() + s_begin;
    const double* rad = radius_.data() + s_begin;
    double* px = px_.data();
    double* py = py_.data();
    double* pz = pz_.data();
    double* x = x_.data();
    for (int i = 0; i < n; ++i) {
      const double dx = cx[i] - tx, dy = cy[i] - ty, dz = cz[i] - tz;
      const double lx = r00 * dx + r10 * dy + r20 * dz, ly = r01 * dx + r11 * dy + r21 * dz, lz = r02 * dx + r12 * dy + r22 * dz;
      const double qx = std::abs(lx) - hx, qy = std::abs(ly) - hy, qz = std::abs(lz) - hz;
      const double ox = qx > 0 ? qx : 0.0, oy = qy > 0 ? qy : 0.0, oz = qz > 0 ? qz : 0.0;
      const double qm = qx > qy ? (qx > qz ? qx : qz) : (qy > qz ? qy : qz);
      px[i] = lx;
      py[i] = ly;
      pz[i] = lz;
      x[i] = std::sqrt(ox * ox + oy * oy + oz * oz) + (qm < 0 ? qm : 0.0) - rad[i];
    }
    const bool moving = ob.is_moving();
    for (int i = 0; i < n; ++i) {
      if (x[i] < min_clearance_) min_clearance_ = x[i];
      if (!(x[i] < act)) continue;
      const int s = s_begin + i;
      Eigen::Vector3d rel = tick.sphere_velocity(s);
      if (moving) rel -= ob.velocity_at(tick.sphere_center(s));
      offer(tick, ob, s, ob.surface_local(Eigen::Vector3d(px[i], py[i], pz[i]), rel), rel);
    }
  }

  const RobotModel<N>* model_;
  GoalApproachParams approach_;
  int first_link_;               // −1: the base's spheres are repelled too
  Eigen::ArrayXd radius_;        // sphere radii, model order
  Eigen::ArrayXd px_, py_, pz_, x_;  // scratch of the box pass: box-frame centres, distances
  Eigen::ArrayXd lambda_;        // this tick's relief weights of the goal approach
  Eigen::Matrix<double, Eigen::Dynamic, 3> goal_centers_;  // spheres' goal positions (base frame)
  std::vector<char> has_goal_;   // sphere s has a goal position
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

/// Repulsion between the model's self-collision sphere pairs (RobotModel::self_pairs): x = ‖c_a − c_b‖
/// − r_a − r_b, screened by the links' bounding spheres, rejected before the square root.
template <int N>
class SelfRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = SelfRepulsionParams;  ///< its parameters

  /// \throws Error on a bad parameter.
  SelfRepulsion(const RobotModel<N>& model, const Params& p)
      : Base(p, "SelfRepulsionParams", static_cast<int>(model.self_pairs.size())) {
    std::vector<std::pair<int, int>> sorted = model.self_pairs;  // grouped by link pair
    auto key = [&](const std::pair<int, int>& q) {
      const int a = model.spheres[q.first].link, b = model.spheres[q.second].link;
      return std::make_pair(std::min(a, b), std::max(a, b));
    };
    std::stable_sort(sorted.begin(), sorted.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
    for (size_t i = 0; i < sorted.size(); ++i) {
      if (i == 0 || key(sorted[i]) != key(sorted[i - 1]))
        groups_.push_back(Group{key(sorted[i]).first, key(sorted[i]).second, static_cast<int>(i), static_cast<int>(i)});
      groups_.back().end = static_cast<int>(i) + 1;
    }
    const int P = static_cast<int>(sorted.size());
    a_.resize(P);
    b_.resize(P);
    in_.resize(P);
    rr_.resize(P);
    d2_.resize(P);
    for (int i = 0; i < P; ++i) {
      a_[i] = sorted[i].first;
      b_[i] = sorted[i].second;
      rr_[i] = model.spheres[a_[i]].radius + model.spheres[b_[i]].radius;
    }
    if (p.approaching_first) this->partition_approaching_first();
  }

  /// This tick's self pairs: per link pair that passes the bounding-sphere screen, the squared centre
  /// distances of all its pairs in one pass, then the pairs in range (indices gathered first, so
  /// the pass itself has no branch).
  void update(const TickKinematics<N>& tick) {
    this->clear();
    double best = std::numeric_limits<double>::infinity();
    const double act = this->activation();
    const auto& C = tick.kin.sphere_centers;
    const double* cx = C.col(0).data();
    const double* cy = C.col(1).data();
    const double* cz = C.col(2).data();
    for (const Group& g : groups_) {
      const double reach = tick.link_radius(g.link_a) + tick.link_radius(g.link_b) + act;
      if ((tick.link_center(g.link_a) - tick.link_center(g.link_b)).squaredNorm() > reach * reach) continue;
      int m = 0;
      for (int i = g.begin; i < g.end; ++i) {
        const int a = a_[i], c = b_[i];
        const double dx = cx[a] - cx[c], dy = cy[a] - cy[c], dz = cz[a] - cz[c];
        const double d2 = dx * dx + dy * dy + dz * dz, lim = rr_[i] + act;
        d2_[i] = d2;
        in_[g.begin + m] = i;
        m += d2 < lim * lim;
      }
      for (int i = g.begin; i < g.end; ++i) {  // the closest pair out of range (cheap rejection before the root)
        const double d2 = d2_[i], rr = rr_[i];
        if (d2 >= (rr + act) * (rr + act) && d2 < (rr + best) * (rr + best)) best = std::sqrt(d2) - rr;
      }
      for (int k = g.begin; k < g.begin + m; ++k) {
        const int i = in_[k];
        const int a = a_[i], c = b_[i];
        const Eigen::Vector3d delta = tick.sphere_center(a) - tick.sphere_center(c);
        const double rho = std::sqrt(d2_[i]);
        const double x = rho - rr_[i];
        best = std::min(best, x);
        if (rho < 1e-9) continue;  // coincident centres: no direction
        const Eigen::Vector3d n = delta / rho;
        const Eigen::Vector3d dv = tick.sphere_velocity(a) - tick.sphere_velocity(c);
        const double xd = n.dot(dv);
        const double jdq = n.dot(tick.sphere_accel(a) - tick.sphere_accel(c)) + (dv.squaredNorm() - xd * xd) / rho;
        const int row = this->add(x, xd, jdq);
        if (row >= 0) tick.project(n, a, c, this->row(row));
      }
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
  /// Smallest self-pair distance seen in the last update (m; +∞ when no pair was near).
  [[nodiscard]] double min_clearance() const { return min_clearance_; }

 private:
  struct Group {
    int link_a, link_b, begin, end;
  };
  std::vector<Group> groups_;
  std::vector<int> a_, b_, in_;   // the pairs' spheres grouped by link pair; this group's pairs in range
  std::vector<double> rr_, d2_;   // radius sums; this tick's squared centre distances
  double min_clearance_ = std::numeric_limits<double>::infinity();
};

/// Joint-limit barriers on x = q − q_min and x = q_max − q of every joint with limits (rows ±eⱼ).
template <int N>
class LimitRepulsion : public BarrierPairs<N> {
  using Base = BarrierPairs<N>;

 public:
  using Params = LimitRepulsionParams;  ///< its parameters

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
