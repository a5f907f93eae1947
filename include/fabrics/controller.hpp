/// \file
/// FabricController<N>: the thesis's geometric fabric (section 3.3) assembled — end-effector
/// attractor on three points, joint-space attractor, distance-space repulsion from obstacles,
/// self-collision and joint limits — energized once, forced and damped (eq. 3.1–3.3); accelerations
/// limited with the (Mₑ + αI) rule (eq. 3.9–3.10) and the integrated state kept inside the model's
/// position and velocity limits; integrated with eq. 3.13–3.14.
/// Frames: robot base. Units: SI.
#pragma once

#include <fabrics/components/components.hpp>
#include <fabrics/core/core.hpp>
#include <fabrics/robot/ik.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/clearance.hpp>
#include <fabrics/world/world.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <memory>
#include <vector>

namespace fabrics {

/// Joint state of the fabric (the behavioural dynamics the robot tracks).
template <int N>
struct FabricState {
  Vec<N> q = Vec<N>::Zero();    ///< position (rad or m)
  Vec<N> qd = Vec<N>::Zero();   ///< velocity
  Vec<N> qdd = Vec<N>::Zero();  ///< acceleration of the last step
};

/// Every gain, mass, sharpness and offset of the controller. Defaults are tuned on the bundled
/// Panda at 60 Hz; the reason for each is given beside it.
struct FabricParams {
  // --- end-effector attractor (thesis 3.3.1) ---
  /// Distance (m) of the 2nd and 3rd attractor points from the frame origin along its x and y axes:
  /// 0.3 m turns a 15° orientation error into an 8 cm point error, so orientation pulls about as
  /// hard as position (with 0.1 m many goals ended at the right position with the wrong
  /// orientation). Chosen with an out-of-tree sweep on seeded random Panda goals; the in-tree check
  /// is the free-space reach test of test/test_controller.cpp.
  double ee_point_offset = 0.3;
  /// Geometry potential k log cosh(α‖x_d − x‖): gain k and sharpness α (1/m). The geometry acts
  /// with ‖ẋ‖²: it bends the path toward the goal while moving, without setting the speed.
  double ee_geometry_gain = 2.0, ee_geometry_sharpness = 10.0;
  /// Energy mass m(d): m̲ far away to m̄ at the goal, rising over ~1/α around d₀ (NVIDIA/UW use
  /// 1 → 15 within 0.2 m): the goal term dominates the priority as the hand arrives.
  TanhMassParams ee_mass{1.0, 3.0, 10.0, 0.1, 1e-3};
  /// Forcing potential (the copy that makes the fabric converge): gain k and sharpness α (1/m); the
  /// force per point saturates at kα = 100 N far away and is a spring kα² = 500 N/m near the goal.
  /// The explicit 60 Hz integration (eq. 3.13–3.14) is stable while the damping b exceeds about
  /// ½·stiffness·Δt in every joint direction, which bounds kα² for a given b.
  double ee_forcing_gain = 20.0, ee_forcing_sharpness = 5.0;

  // --- joint-space attractor (thesis 3.3.2) ---
  /// Geometry potential toward the joint target (null-space posture), gain and sharpness (1/rad).
  double joint_geometry_gain = 0.5, joint_geometry_sharpness = 1.0;
  /// Isotropic joint-space mass (kg·m²): keeps the combined metric full rank. It regularises the
  /// metric like the damping of a damped-least-squares step: smaller lets the attractor points steer
  /// more directly; 0.1 did best in the same out-of-tree sweep (0.05 no better, 0.3 worse).
  double joint_mass = 0.1;
  /// Optional forcing toward the joint target; 0 (thesis: the joint attractor is a geometry only, so
  /// it never pulls the hand away from its goal at rest).
  double joint_forcing_gain = 0.0, joint_forcing_sharpness = 1.0;
  /// Forcing gain toward the posture that set_goal_with_posture solves for (sharpness:
  /// joint_forcing_sharpness). The posture has the goal pose, so this potential and the
  /// end-effector forcing share their minimum; it pulls the arm along a joint-space path that a
  /// joint-limit corner or a wrist flip cannot trap (the free-space reach test measures the gain).
  /// 50 N·m (saturation kα = 50 N·m at sharpness 1/rad): 484 of the 500 free-space reach goals
  /// with it, 398 without; 70 reached 494 but let the arm brush itself on 2 rollouts (out-of-tree
  /// sweep, 5–100).
  double posture_forcing_gain = 50.0;
  /// Inverse kinematics of set_goal_with_posture (seeded at the current configuration, then random
  /// restarts; solutions in self-collision or inside an obstacle are rejected).
  IkOptions posture_ik;
  /// Clearance (m) the posture must keep from the world's obstacles (self-collision sphere pairs
  /// must merely not overlap: many goal poses need the hand close to the arm). 0: grasp-like goals
  /// lie millimetres from an object (MotionBenchMaker box: median 3.5 mm), and 2 cm rejected every
  /// posture there; with 0 the box set's keypoint successes rose 85 → 92 of 100.
  double posture_clearance = 0.0;

  // --- distance-space repulsion (thesis 3.3.3) ---
  /// Obstacle barrier geometry ψ = k_b/x + (k_r/α)log(1 + e^{−α(x − x₀)}): the values NVIDIA/UW use
  /// for the Franka (franka_fabric_config.yaml: k_b 10, k_r 800, α 20, x₀ 0.25). The geometry acts
  /// with ẋ², so it is strong while approaching and vanishes at rest.
  BarrierParams obstacle_barrier{10.0, 800.0, 20.0, 0.25, 1e-3};
  /// Obstacle barrier energy gain k in Lₑ = (k/2x)s(ẋ)ẋ² (franka_fabric_config: 1).
  double obstacle_metric = 1.0;
  /// Forcing copy of the obstacle barrier (thesis 3.3.3: much weaker, for numerical stability): a
  /// soft ramp of at most k_r = 2 N per sphere pair that fades within ~5 cm (α 50, x₀ 0.05). A 1/x
  /// term here would add up over the ~60 sphere pairs in range and hold the hand centimetres off
  /// its goal at rest.
  BarrierParams obstacle_forcing{0.0, 2.0, 50.0, 0.05, 1e-3};
  /// Self-collision barrier, energy gain and forcing (as for obstacles, weaker and shorter range).
  BarrierParams self_barrier{1.0, 100.0, 30.0, 0.05, 1e-3};
  double self_metric = 0.5;
  BarrierParams self_forcing{0.0, 1.0, 50.0, 0.02, 1e-3};
  /// Joint-limit barrier on q − q_min and q_max − q (rad), energy gain and forcing
  /// (franka_fabric_config uses k_b 1, k_r 1200, α 20, x₀ 1.0, k 1.5; a ramp reaching 1 rad into
  /// the range cost many reachable goals here, so it starts at 0.2 rad).
  BarrierParams limit_barrier{1.0, 100.0, 20.0, 0.2, 1e-3};
  double limit_metric = 1.5;
  BarrierParams limit_forcing{0.0, 1.0, 50.0, 0.05, 1e-3};
  /// Activation distances of the repulsion terms.
  ActivationParams activation;

  // --- damping, limits ---
  /// Joint-space damping B = b I (N·m·s/rad): keeps the 60 Hz integration stable for the forcing
  /// stiffness above (see ee_forcing_gain); NVIDIA's FABRICS uses 10–20 with unit masses.
  double damping = 1.0;
  /// Metric-proportional damping β (1/s) in B = b I + β Mₑ: damps each task in its own metric, so
  /// the arm descends the attractor along a well-conditioned direction instead of creeping down a
  /// narrow valley of the plain gradient (with b I alone, most far goals took > 10 s). 5/s did best
  /// in the same out-of-tree sweep (2–40 tried; both larger and smaller reached fewer goals).
  double metric_damping = 5.0;
  /// Fraction of the model's velocity limits the fabric may use (1 = the full limits).
  double velocity_scale = 0.9;
  /// Acceleration/jerk limiting with (Mₑ + αI) (thesis 3.3.4). Position and velocity limits are
  /// always enforced.
  bool limit_acceleration = true;
  /// Keep the integrated state inside the model's position and velocity limits (per-joint clamp
  /// with braking room). Only switch it off to study the raw fabric (e.g. its stability theorem).
  bool enforce_state_limits = true;
  /// Clearance guard: the acceleration is corrected (least change, joint space) so that every
  /// sphere–obstacle and self pair near contact can still stop clear of it braking at 0.3 of the
  /// deceleration its joints can give; then the per-joint limits are applied again (they win). The
  /// barrier metric alone lets a slow, steady forcing creep into an obstacle (its metric is floored
  /// near contact), which the 10⁶-step soak found. Off only to study the raw fabric.
  bool guard_clearance = true;
  /// Distance (m) the clearance guard keeps between a sphere and an obstacle or another sphere.
  double clearance_margin = 0.01;
};

/// Per-step diagnostics.
struct FabricDiagnostics {
  double energy = 0.0;          ///< Lₑ of the combined fabric
  double potential = 0.0;       ///< ψ of the forcing terms
  double alpha_energize = 0.0;  ///< energization coefficient
  double alpha_limit = 0.0;     ///< α of the (Mₑ + αI) limiter (0 when not limiting)
  int clamped_joints = 0;       ///< joints whose acceleration the position/velocity guard clamped
  int guarded_pairs = 0;        ///< pairs whose acceleration the clearance guard corrected
  ComponentStats components;    ///< active barriers and minimum clearances
};

namespace internal {
/// The leaves of the controller's tree: task maps (ComponentKinematics), terms and potentials.
template <int N>
struct FabricLeaves {
  using PointTerm = Term<AttractorGeometry<3>, TanhMassEnergy<3>>;
  using JointTerm = Term<AttractorGeometry<N>, IsotropicEnergy<N>>;
  using BarrierTerm = Term<BarrierGeometry, BarrierEnergy>;

  const RobotModel<N>& model;
  FabricParams params;
  ComponentKinematics<N> comp;
  std::array<PointTerm, 3> point_terms;
  std::array<LogCoshPotential<3>, 3> point_forcing;
  JointTerm joint_term;
  LogCoshPotential<N> joint_forcing;
  BarrierTerm obstacle_term, self_term, limit_term;
  BarrierPotential obstacle_forcing, self_forcing, limit_forcing;
  MetricDamping damping;

  FabricLeaves(const RobotModel<N>& m, const FabricParams& p)
      : model(m),
        params(p),
        comp(m, m.tip_frame, p.ee_point_offset),
        point_terms{make_point_term(p), make_point_term(p), make_point_term(p)},
        point_forcing{LogCoshPotential<3>(p.ee_forcing_gain, p.ee_forcing_sharpness),
                      LogCoshPotential<3>(p.ee_forcing_gain, p.ee_forcing_sharpness),
                      LogCoshPotential<3>(p.ee_forcing_gain, p.ee_forcing_sharpness)},
        joint_term(AttractorGeometry<N>(LogCoshPotential<N>(p.joint_geometry_gain, p.joint_geometry_sharpness, m.q_neutral)),
                   IsotropicEnergy<N>(p.joint_mass)),
        joint_forcing(p.joint_forcing_gain, p.joint_forcing_sharpness, m.q_neutral),
        obstacle_term(BarrierGeometry(BarrierPotential(p.obstacle_barrier)),
                      BarrierEnergy(p.obstacle_metric, p.obstacle_barrier.floor, p.activation.obstacle)),
        self_term(BarrierGeometry(BarrierPotential(p.self_barrier)), BarrierEnergy(p.self_metric, p.self_barrier.floor, p.activation.self)),
        limit_term(BarrierGeometry(BarrierPotential(p.limit_barrier)),
                   BarrierEnergy(p.limit_metric, p.limit_barrier.floor, p.activation.joint_limit)),
        obstacle_forcing(with_cutoff(p.obstacle_forcing, p.activation.forcing)),
        self_forcing(with_cutoff(p.self_forcing, p.activation.forcing)),
        limit_forcing(with_cutoff(p.limit_forcing, p.activation.forcing)) {
    damping.b = p.damping;
    damping.beta = p.metric_damping;
  }
  FabricLeaves(const FabricLeaves&) = delete;
  FabricLeaves& operator=(const FabricLeaves&) = delete;

  /// The barrier energies and forcing potentials are cut off where their terms leave the active
  /// sets, so Hₑ + ψ stays continuous when a barrier switches on or off.
  static BarrierParams with_cutoff(BarrierParams b, double cutoff) {
    b.cutoff = std::min(b.cutoff, cutoff);
    return b;
  }
  static PointTerm make_point_term(const FabricParams& p) {
    return PointTerm(AttractorGeometry<3>(LogCoshPotential<3>(p.ee_geometry_gain, p.ee_geometry_sharpness)),
                     TanhMassEnergy<3>(p.ee_mass));
  }
};

/// The thesis's fabric (eq. 3.1) over the leaves \p s, which it references.
template <int N>
auto make_fabric_tree(const FabricLeaves<N>& s) {
  const auto& c = s.comp;
  const auto geometry = pull(c.ee_points[0], s.point_terms[0]) + pull(c.ee_points[1], s.point_terms[1]) +
                        pull(c.ee_points[2], s.point_terms[2]) + pull(IdentityMap<N>{}, s.joint_term) +
                        pull(c.obstacle_pairs, s.obstacle_term) + pull(c.self_pairs, s.self_term) +
                        pull(c.joint_limits, s.limit_term);
  const auto potential = pull(c.ee_points[0], s.point_forcing[0]) + pull(c.ee_points[1], s.point_forcing[1]) +
                         pull(c.ee_points[2], s.point_forcing[2]) + pull(IdentityMap<N>{}, s.joint_forcing) +
                         pull(c.obstacle_close, s.obstacle_forcing) + pull(c.self_close, s.self_forcing) +
                         pull(c.limits_close, s.limit_forcing);
  return damp(force(energize(geometry), potential), s.damping);
}

/// Leaves plus the tree built over them; never moves (the tree references the leaves).
template <int N>
struct FabricImpl : FabricLeaves<N> {
  using Tree = decltype(make_fabric_tree(std::declval<const FabricLeaves<N>&>()));
  FabricImpl(const RobotModel<N>& m, const FabricParams& p) : FabricLeaves<N>(m, p), tree(make_fabric_tree<N>(*this)) {}
  Tree tree;
  Workspace<N> ws;
};
}  // namespace internal

/// The assembled fabric controller for a RobotModel<N>. Build it once, then call step() every
/// control tick: it never allocates there (for worlds no larger than at the last set_world).
/// Copying is disabled (the model is referenced and must outlive the controller); moving is cheap.
template <int N>
class FabricController {
 public:
  /// Controller for \p model (referenced, must outlive the controller) with \p params.
  /// The goal starts at the tip pose of model.q_neutral, the joint target at model.q_neutral.
  /// \throws Error if a parameter is out of range.
  explicit FabricController(const RobotModel<N>& model, const FabricParams& params = {})
      : impl_(std::make_unique<internal::FabricImpl<N>>(model, checked(model, params))) {
    KinematicsData<N> kin;
    forward_kinematics(model, kin, model.q_neutral);
    set_goal(frame_pose(model, kin, model.tip_frame));
    reserve_guard();
  }

  /// Goal pose X_BG of the tip frame (base frame). \throws Error if not finite or not a rigid pose.
  void set_goal(const Eigen::Isometry3d& X_BG) { set_goal(X_BG, impl_->model.tip_frame); }
  /// Goal pose for the frame called \p frame_name (e.g. "panda_hand_tcp"). \throws Error on an unknown frame.
  void set_goal(const Eigen::Isometry3d& X_BG, const std::string& frame_name) {
    set_goal(X_BG, impl_->model.frame_index(frame_name));
  }
  /// Goal pose for frame index \p frame.
  void set_goal(const Eigen::Isometry3d& X_BG, int frame) {
    if (!X_BG.matrix().allFinite()) throw Error("FabricController::set_goal: goal pose is not finite");
    if (!(X_BG.linear().transpose() * X_BG.linear()).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
      throw Error("FabricController::set_goal: goal rotation is not orthonormal");
    if (frame < 0 || frame >= static_cast<int>(impl_->model.frames.size()))
      throw Error("FabricController::set_goal: no frame " + std::to_string(frame));
    impl_->comp.set_frame(frame, impl_->params.ee_point_offset);
    goal_ = X_BG;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d target = X_BG * impl_->comp.point_offsets()[k];
      impl_->point_terms[k].geometry().potential().set_target(target);
      impl_->point_terms[k].energy().set_target(target);
      impl_->point_forcing[k].set_target(target);
    }
  }
  /// The current goal pose.
  [[nodiscard]] const Eigen::Isometry3d& goal() const { return goal_; }

  /// Goal pose X_BG of the tip frame plus a posture: solves inverse kinematics for the goal
  /// (solve_ik, FabricParams::posture_ik, seeded at \p q_current, usually the robot's present
  /// configuration), rejecting configurations whose self-collision spheres overlap or that come closer than
  /// FabricParams::posture_clearance to the world's obstacles; on success the solution becomes the
  /// joint target and the joint attractor's forcing gain FabricParams::posture_forcing_gain. With
  /// no solution only the goal is set (the joint target and gains stay as they were). Costs about
  /// 0.05–2 ms: call it when the goal changes, not every tick.
  /// \throws Error as set_goal, or if q_current is not finite.
  IkResult<N> set_goal_with_posture(const Eigen::Isometry3d& X_BG, const Vec<N>& q_current) {
    return set_goal_with_posture(X_BG, q_current, impl_->model.tip_frame);
  }
  /// As set_goal_with_posture for frame index \p frame.
  IkResult<N> set_goal_with_posture(const Eigen::Isometry3d& X_BG, const Vec<N>& q_current, int frame) {
    set_goal(X_BG, frame);
    const RobotModel<N>& m = impl_->model;
    const double margin = impl_->params.posture_clearance;
    KinematicsData<N> kin(m);
    auto clear = [&](const Vec<N>& q) {
      forward_kinematics(m, kin, q);
      sphere_kinematics(m, kin);
      return !self_spheres_overlap(m, kin) && !(world_ && sphere_clearance(m, kin, *world_) < margin);
    };
    const IkResult<N> r = solve_ik(m, frame, X_BG, q_current, impl_->params.posture_ik, clear);
    if (r.success) {
      set_joint_target(r.q);
      set_joint_attractor_gains(impl_->joint_term.geometry().potential().gain(), impl_->params.posture_forcing_gain);
    }
    return r;
  }

  /// Joint-space target q_d of the posture attractor. \throws Error if not finite.
  void set_joint_target(const Vec<N>& q_target) {
    if (!q_target.allFinite()) throw Error("FabricController::set_joint_target: target is not finite");
    impl_->joint_term.geometry().potential().set_target(q_target);
    impl_->joint_forcing.set_target(q_target);
  }

  /// Gains of the joint-space attractor: \p geometry (its geometry term, FabricParams::joint_geometry_gain)
  /// and \p forcing (its forcing potential, FabricParams::joint_forcing_gain); 0 and 0 switch it off.
  /// \throws Error if either is negative or not finite.
  void set_joint_attractor_gains(double geometry, double forcing) {
    impl_->joint_term.geometry().potential().set_gain(geometry);
    impl_->joint_forcing.set_gain(forcing);
  }

  /// The world whose obstacles repel the arm. It is referenced (keep it alive; moving obstacles and
  /// added obstacles are seen by later steps; call set_world again after adding obstacles so the
  /// buffers grow outside the control loop). nullptr removes it.
  void set_world(const World* world) {
    world_ = world;
    if (world) impl_->comp.reserve_obstacles(world->size());
    reserve_guard();
  }
  /// As set_world(const World*).
  void set_world(const World& world) { set_world(&world); }

  /// One control tick of length \p dt (s) from \p state: evaluates the fabric, limits and integrates.
  /// \throws Error if the state or dt is not finite or dt ≤ 0, or the world has a non-finite obstacle.
  [[nodiscard]] FabricState<N> step(const FabricState<N>& state, double dt) {
    if (!(dt > 0 && std::isfinite(dt))) throw Error("FabricController::step: dt must be positive and finite");
    if (!state.q.allFinite() || !state.qd.allFinite()) throw Error("FabricController::step: state q or qd is not finite");
    internal::FabricImpl<N>& s = *impl_;
    s.comp.update(state.q, state.qd, world_, s.params.activation);
    const Workspace<N>& ws = s.tree.evaluate(JointState<N>{state.q, state.qd}, s.ws);
    if (!ws.f.allFinite() || !ws.M.allFinite())
      throw Error("FabricController::step: the fabric is not finite (check the world's obstacles and the goal)");
    diag_.energy = ws.L;
    diag_.potential = ws.psi;
    diag_.alpha_energize = ws.alpha;
    diag_.components = s.comp.stats;
    const Vec<N> qdd = limited_acceleration(state, dt, ws.M, ws.f);
    FabricState<N> next;
    next.q = state.q + dt * state.qd + 0.5 * dt * dt * qdd;
    next.qd = state.qd + dt * qdd;
    next.qdd = qdd;
    return next;
  }

  /// Diagnostics of the last step.
  [[nodiscard]] const FabricDiagnostics& diagnostics() const { return diag_; }
  /// The workspace of the last step (Mₑ, forces, energies).
  [[nodiscard]] const Workspace<N>& workspace() const { return impl_->ws; }
  /// The kinematics and task maps of the last step.
  [[nodiscard]] const ComponentKinematics<N>& components() const { return impl_->comp; }
  /// The parameters.
  [[nodiscard]] const FabricParams& params() const { return impl_->params; }
  /// The model.
  [[nodiscard]] const RobotModel<N>& model() const { return impl_->model; }

  /// Per-joint acceleration bound q̈′ = min(q̈_max, Δt q⃛_max / 2) (thesis eq. 3.8).
  [[nodiscard]] Vec<N> acceleration_bound(double dt) const {
    return impl_->model.qdd_max.cwiseMin(0.5 * dt * impl_->model.qddd_max);
  }

 private:
  static const FabricParams& checked(const RobotModel<N>& model, const FabricParams& p) {
    model.validate();
    check_params(p);
    return p;
  }
  static void check_params(const FabricParams& p) {
    auto pos = [](double v, const char* name) {
      if (!(v > 0 && std::isfinite(v))) throw Error(std::string("FabricParams::") + name + " must be positive");
    };
    pos(p.ee_point_offset, "ee_point_offset");
    if (!(p.posture_forcing_gain >= 0 && std::isfinite(p.posture_forcing_gain)))
      throw Error("FabricParams::posture_forcing_gain must be >= 0");
    if (!(p.posture_clearance >= 0 && std::isfinite(p.posture_clearance))) throw Error("FabricParams::posture_clearance must be >= 0");
    pos(p.damping, "damping");
    if (!(p.metric_damping >= 0 && std::isfinite(p.metric_damping))) throw Error("FabricParams::metric_damping must be >= 0");
    pos(p.velocity_scale, "velocity_scale");
    if (p.velocity_scale > 1) throw Error("FabricParams::velocity_scale must be <= 1");
    pos(p.activation.obstacle, "activation.obstacle");
    pos(p.activation.self, "activation.self");
    pos(p.activation.joint_limit, "activation.joint_limit");
    pos(p.activation.forcing, "activation.forcing");
  }

  /// q̈ = −(Mₑ + αI)⁻¹f with the smallest α (bisection) keeping |q̈ⱼ| ≤ q̈′ⱼ, then clamped per joint
  /// so the next velocity stays within its limit and the next position inside its limits with room
  /// to brake at 0.98 q̈′ (so the limits hold at every later step too).
  Vec<N> limited_acceleration(const FabricState<N>& st, double dt, const Mat<N, N>& M, const Vec<N>& f) {
    const RobotModel<N>& m = impl_->model;
    const Vec<N> abound = acceleration_bound(dt);
    const Vec<N> vmax = impl_->params.velocity_scale * m.qd_max;
    Vec<N> lo, hi;  // box containing 0 for a feasible state: acceleration/jerk and velocity
    for (int j = 0; j < N; ++j) {
      lo[j] = std::max(-abound[j], (-vmax[j] - st.qd[j]) / dt);
      hi[j] = std::min(abound[j], (vmax[j] - st.qd[j]) / dt);
      if (lo[j] > hi[j]) lo[j] = hi[j] = std::clamp(-st.qd[j] / dt, -abound[j], abound[j]);  // over speed: brake
    }
    // The α rule (thesis eq. 3.9) enforces the symmetric acceleration/jerk bound |q̈ⱼ| ≤ q̈′ⱼ only.
    // Velocity and position bounds are left to the per-joint clamp below: folding them into α would
    // let one joint at its velocity limit shrink every joint's acceleration to ~0, and the arm would
    // coast, unable to brake, into an obstacle.
    auto inside = [&](const Vec<N>& a) { return (a.cwiseAbs() - abound).maxCoeff() <= 0; };
    Eigen::LLT<Mat<N, N>> llt(M);
    Vec<N> a = -llt.solve(f);
    diag_.alpha_limit = 0.0;
    if (!impl_->params.limit_acceleration) {
      // no (Mₑ + αI) rule: only the velocity/position guard below
    } else if (llt.info() != Eigen::Success || !a.allFinite() || !inside(a)) {
      const Eigen::SelfAdjointEigenSolver<Mat<N, N>> es(M);
      const Vec<N> lambda = es.eigenvalues().cwiseMax(0.0);
      const Vec<N> ftil = es.eigenvectors().transpose() * f;
      auto accel = [&](double alpha) -> Vec<N> {
        return -(es.eigenvectors() * (ftil.array() / (lambda.array() + alpha)).matrix());
      };
      double a_lo = 0.0, a_hi = std::max(1e-6, lambda.maxCoeff());
      int guard = 0;
      while (!inside(accel(a_hi)) && guard++ < 200) a_hi *= 4.0;
      for (int it = 0; it < 40 && a_hi - a_lo > 1e-9 * a_hi; ++it) {
        const double mid = 0.5 * (a_lo + a_hi);
        (inside(accel(mid)) ? a_hi : a_lo) = mid;
      }
      a = accel(a_hi);
      diag_.alpha_limit = a_hi;
    }
    // Position guard with braking room, then the hard box.
    diag_.clamped_joints = 0;
    diag_.guarded_pairs = 0;
    if (!impl_->params.enforce_state_limits) return a;
    Vec<N> alo, ahi;
    joint_box(st, dt, abound, lo, hi, alo, ahi);
    if (impl_->params.guard_clearance) guard_clearance(dt, abound, alo, ahi, a);
    for (int j = 0; j < N; ++j) {
      const double c = std::clamp(a[j], alo[j], ahi[j]);
      if (c != a[j]) ++diag_.clamped_joints;
      a[j] = c;
    }
    return a;
  }

  /// Per-joint acceleration box [alo, ahi]: acceleration/jerk bound, velocity bound and the position
  /// guard with braking room.
  void joint_box(const FabricState<N>& st, double dt, const Vec<N>& abound, const Vec<N>& lo, const Vec<N>& hi, Vec<N>& alo_out,
                 Vec<N>& ahi_out) const {
    const RobotModel<N>& m = impl_->model;
    for (int j = 0; j < N; ++j) {
      double alo = -abound[j], ahi = abound[j];
      alo = std::max(alo, lo[j]);
      ahi = std::min(ahi, hi[j]);
      if (m.joint_types[j] != JointType::Continuous) {
        const double brake = 0.98 * abound[j];
        ahi = std::min(ahi, brake_limit(m.q_max[j] - st.q[j], st.qd[j], dt, brake));
        alo = std::max(alo, -brake_limit(st.q[j] - m.q_min[j], -st.qd[j], dt, brake));
      }
      if (alo > ahi) alo = ahi = std::clamp(0.5 * (alo + ahi), -abound[j], abound[j]);
      alo_out[j] = alo;
      ahi_out[j] = ahi;
    }
  }

  /// The clearance guard: pairs whose distance x (approaching at ẋ) could not stop by
  /// FabricParams::clearance_margin braking at 0.3 of their deceleration capacity Σⱼ|Jⱼ|q̈′ⱼ get the
  /// constraint ẍ = J q̈ + J̇q̇ ≥ −brake_limit(x − margin, −ẋ); q̈ is moved onto the violated
  /// half-spaces by alternating projections (Euclidean, joint space) and clamps into the joint box,
  /// up to six sweeps (0.5 of the capacity and four sweeps left −4.6 cm in the 10⁶-step soak, 0.3
  /// and six −1.5 to −2 cm, ten sweeps little better). Constraints that cannot all be met (an obstacle driven into the arm) are met as
  /// far as the box allows: the arm retreats as hard as it may.
  void guard_clearance(double dt, const Vec<N>& abound, const Vec<N>& alo, const Vec<N>& ahi, Vec<N>& a) {
    const ComponentKinematics<N>& c = impl_->comp;
    const double margin = impl_->params.clearance_margin;
    // The pairs close enough to need braking, with their bound (neither depends on q̈): gathered once.
    guard_.clear();
    auto gather = [&](const PrecomputedBatch<N>& batch, bool only_receding) {
      for (const TaskState<1, N>& ts : batch.states) {
        const double x = ts.x[0], xd = ts.xd[0];
        if (only_receding && xd < 0) continue;  // already seen in the approaching batch
        const double capacity = (ts.J.cwiseAbs().transpose().cwiseProduct(abound)).sum();
        if (!(capacity > 1e-9) || !(ts.J.squaredNorm() > 1e-12)) continue;  // a pair no joint can move
        const double brake = 0.3 * capacity;
        // cheap rejection: far enough to stop from this speed with room for one more step
        const double v_in = std::max(0.0, -xd);
        if (x - margin > v_in * dt + 0.5 * v_in * v_in / brake + 0.5 * brake * dt * dt) continue;
        guard_.push_back(GuardPair{&ts, -brake_limit(x - margin, -xd, dt, brake) - ts.Jdot_qdot[0]});  // J q̈ ≥ need
      }
    };
    gather(c.obstacle_pairs, false);
    gather(c.obstacle_close, true);
    gather(c.self_pairs, false);
    gather(c.self_close, true);
    for (int it = 0; it < 6 && !guard_.empty(); ++it) {
      bool changed = false;
      for (const GuardPair& g : guard_) {
        const double have = (g.ts->J * a)(0, 0);
        if (have >= g.need) continue;
        a += g.ts->J.transpose() * ((g.need - have) / g.ts->J.squaredNorm());
        changed = true;
        if (it == 0) ++diag_.guarded_pairs;
      }
      if (!changed) break;
      a = a.cwiseMax(alo).cwiseMin(ahi);
    }
  }

  /// Room for every pair the guard may gather, so steps do not allocate.
  void reserve_guard() {
    const ComponentKinematics<N>& c = impl_->comp;
    guard_.reserve(c.obstacle_pairs.states.capacity() + c.obstacle_close.states.capacity() + c.self_pairs.states.capacity() +
                   c.self_close.states.capacity());
  }

  /// Largest acceleration toward a limit at distance \p s (moving at \p v toward it) such that after
  /// one step the joint can still stop before the limit braking at \p brake.
  static double brake_limit(double s, double v, double dt, double brake) {
    const double s0 = s - dt * v;                       // distance left after coasting one step
    const double disc = brake * brake * dt * dt + 8.0 * brake * (s0 + 0.5 * dt * v);
    const double u = disc > 0 ? 0.5 * (-brake * dt + std::sqrt(disc)) : -brake * dt;  // allowed next velocity
    return (u - v) / dt;
  }

  /// A pair the clearance guard constrains: J q̈ ≥ need.
  struct GuardPair {
    const TaskState<1, N>* ts;
    double need;
  };

  std::unique_ptr<internal::FabricImpl<N>> impl_;
  std::vector<GuardPair> guard_;  // this step's guarded pairs (reserved by reserve_guard)
  const World* world_ = nullptr;
  Eigen::Isometry3d goal_ = Eigen::Isometry3d::Identity();
  FabricDiagnostics diag_;
};

}  // namespace fabrics
