/// \file
/// The thesis's attractor components (sections 3.3.1–3.3.2): the end-effector attractor on three
/// points of a frame, and the joint-space attractor (null-space posture, optional forcing, and the
/// posture that FabricController::set_goal_with_posture solves for). Units: SI, base frame.
#pragma once

#include <fabrics/components/component.hpp>

#include <array>

namespace fabrics {

/// A task map whose state was computed beforehand (one kinematics pass serves every term).
template <int D, int N>
struct PrecomputedMap {
  /// Dimension of the task space.
  static constexpr int dim = D;
  TaskState<D, N> state;  ///< the state evaluate() returns
  /// Copies the state.
  template <class Ctx>
  void evaluate(const Ctx& /*ctx*/, TaskState<D, N>& out) const {
    out = state;
  }
};

/// Parameters of the end-effector attractor (thesis 3.3.1).
struct EeAttractorParams {
  /// Distance (m) of the 2nd and 3rd attractor points from the frame origin along its x and y axes:
  /// at 0.3 m a 15° orientation error is an 8 cm point error, so orientation pulls about as hard as
  /// position.
  double point_offset = 0.3;
  /// Geometry potential k log cosh(α‖x_d − x‖): gain k and sharpness α (1/m). It acts with ‖ẋ‖², so
  /// it bends the path toward the goal while moving without setting the speed.
  double geometry_gain = 2.0, geometry_sharpness = 10.0;
  /// Energy mass m(d): m̲ far away to m̄ at the goal over ~1/α around d₀, so the goal term dominates
  /// the priority as the hand arrives.
  TanhMassParams mass{1.0, 3.0, 10.0, 0.1, 1e-3};
  /// Forcing potential (what makes the fabric converge): the force per point saturates at kα =
  /// 100 N far away and is a spring kα² = 500 N/m near the goal.
  double forcing_gain = 20.0, forcing_sharpness = 5.0;

  /// \throws Error naming the field that is out of range.
  void validate() const {
    if (!(point_offset > 0 && std::isfinite(point_offset))) throw Error("EeAttractorParams::point_offset must be positive");
    // the terms' own constructors check gains, sharpnesses and masses
  }
};

/// End-effector attractor: three points of one frame (its origin and two points point_offset along
/// its x and y axes) each pulled to the goal pose's corresponding point — a geometry, a
/// distance-modulated energy and a forcing potential per point, so position and orientation converge
/// together. Its frame is the model's tip frame until set_goal names another.
template <int N>
class EeAttractor {
 public:
  using Params = EeAttractorParams;                                 ///< its parameters
  static constexpr bool tick_only = true;  ///< update() reads only the tick and its own members
  using PointTerm = Term<AttractorGeometry<3>, TanhMassEnergy<3>>;  ///< one point's geometry + energy
  static constexpr int kPoints = 3;                                 ///< attractor points

  /// Attractor for \p model's tip frame, goal at the tip pose of model.q_neutral.
  /// \throws Error on a bad parameter.
  EeAttractor(const RobotModel<N>& model, const Params& p)
      : model_(&model),
        p_((p.validate(), p)),
        terms_{make_term(p), make_term(p), make_term(p)},
        forcing_{LogCoshPotential<3>(p.forcing_gain, p.forcing_sharpness), LogCoshPotential<3>(p.forcing_gain, p.forcing_sharpness),
                 LogCoshPotential<3>(p.forcing_gain, p.forcing_sharpness)} {
    offsets_[0].setZero();
    offsets_[1] = Eigen::Vector3d(p.point_offset, 0, 0);
    offsets_[2] = Eigen::Vector3d(0, p.point_offset, 0);
    KinematicsData<N> kin(model);
    forward_kinematics(model, kin, model.q_neutral);
    set_goal(frame_pose(model, kin, model.tip_frame), model.tip_frame);
  }
  EeAttractor(const EeAttractor&) = delete;  // the controller's tree references it
  EeAttractor& operator=(const EeAttractor&) = delete;

  /// Goal pose X_BG (base frame) for frame index \p frame.
  /// \throws Error if the pose is not finite or not rigid, or the frame does not exist.
  void set_goal(const Eigen::Isometry3d& X_BG, int frame) {
    if (!X_BG.matrix().allFinite()) throw Error("EeAttractor::set_goal: goal pose is not finite");
    if (!(X_BG.linear().transpose() * X_BG.linear()).isApprox(Eigen::Matrix3d::Identity(), 1e-6))
      throw Error("EeAttractor::set_goal: goal rotation is not orthonormal");
    if (frame < 0 || frame >= static_cast<int>(model_->frames.size()))
      throw Error("EeAttractor::set_goal: no frame " + std::to_string(frame));
    frame_ = frame;
    goal_ = X_BG;
    for (int k = 0; k < kPoints; ++k) {
      const Eigen::Vector3d target = X_BG * offsets_[k];
      terms_[k].geometry().potential().set_target(target);
      terms_[k].energy().set_target(target);
      forcing_[k].set_target(target);
    }
  }
  /// The goal pose.
  [[nodiscard]] const Eigen::Isometry3d& goal() const { return goal_; }
  /// The frame the points are fixed on (index into model.frames).
  [[nodiscard]] int frame() const { return frame_; }
  /// The points' offsets in the frame (m).
  [[nodiscard]] const std::array<Eigen::Vector3d, kPoints>& point_offsets() const { return offsets_; }
  /// The points' task states of the last update.
  [[nodiscard]] const std::array<PrecomputedMap<3, N>, kPoints>& points() const { return points_; }
  /// The parameters.
  [[nodiscard]] const Params& params() const { return p_; }

  /// The points' positions, Jacobians and J̇q̇ from the tick's kinematics.
  void update(const TickKinematics<N>& tick) {
    const RobotModel<N>& m = *model_;
    const Frame& f = m.frames[frame_];
    const Eigen::Isometry3d X = f.link < 0 ? f.X_link_frame : tick.kin.X_BL[f.link] * f.X_link_frame;
    for (int k = 0; k < kPoints; ++k) {
      TaskState<3, N>& ts = points_[k].state;
      const Eigen::Vector3d p = X * offsets_[k];
      Mat<6, N> J6;
      point_jacobian(m, tick.kin, f.link, p, J6);
      ts.x = p;
      ts.J = J6.template topRows<3>();
      ts.xd = ts.J * tick.qd();
      ts.Jdot_qdot = point_jdot_qdot(tick.kin, f.link, p);
    }
  }
  /// Σ pull(point, term).
  [[nodiscard]] auto geometry() const {
    return pull(points_[0], terms_[0]) + pull(points_[1], terms_[1]) + pull(points_[2], terms_[2]);
  }
  /// Σ pull(point, forcing).
  [[nodiscard]] auto forcing() const {
    return pull(points_[0], forcing_[0]) + pull(points_[1], forcing_[1]) + pull(points_[2], forcing_[2]);
  }

 private:
  static PointTerm make_term(const Params& p) {
    return PointTerm(AttractorGeometry<3>(LogCoshPotential<3>(p.geometry_gain, p.geometry_sharpness)), TanhMassEnergy<3>(p.mass));
  }

  const RobotModel<N>* model_;
  Params p_;
  int frame_ = 0;
  Eigen::Isometry3d goal_ = Eigen::Isometry3d::Identity();
  std::array<Eigen::Vector3d, kPoints> offsets_;
  std::array<PrecomputedMap<3, N>, kPoints> points_;
  std::array<PointTerm, kPoints> terms_;
  std::array<LogCoshPotential<3>, kPoints> forcing_;
};

/// Parameters of the joint-space attractor (thesis 3.3.2).
struct JointAttractorParams {
  /// Geometry potential toward the joint target (null-space posture): gain and sharpness (1/rad).
  double geometry_gain = 0.5, geometry_sharpness = 1.0;
  /// Isotropic joint-space mass (kg·m²): keeps the combined metric full rank and regularises it
  /// like the damping of a damped-least-squares step (smaller lets the attractor points steer more).
  double mass = 0.1;
  /// Forcing toward the joint target: 0 by default (the thesis's joint attractor is a geometry only,
  /// so at rest it never pulls the hand away from its goal); sharpness in 1/rad.
  double forcing_gain = 0.0, forcing_sharpness = 1.0;
  // (no validate(): the term's and the potential's constructors check every value and name it)
};

/// Joint-space attractor: a geometry (and optional forcing) toward a joint target, plus an optional
/// *posture* — a target and forcing gain that override the user's while set (the controller's
/// set_goal_with_posture sets one for its goal; set_goal clears it, so a new goal never keeps
/// pulling toward an old goal's posture).
template <int N>
class JointAttractor {
 public:
  using Params = JointAttractorParams;                           ///< its parameters
  static constexpr bool tick_only = true;  ///< update() reads only the tick and its own members
  using JointTerm = Term<AttractorGeometry<N>, IsotropicEnergy<N>>;  ///< geometry + energy

  /// Attractor toward model.q_neutral. \throws Error on a bad parameter.
  JointAttractor(const RobotModel<N>& model, const Params& p)
      : p_(p),
        term_(AttractorGeometry<N>(LogCoshPotential<N>(p.geometry_gain, p.geometry_sharpness, model.q_neutral)),
              IsotropicEnergy<N>(p.mass)),
        forcing_(p.forcing_gain, p.forcing_sharpness, model.q_neutral),
        target_(model.q_neutral),
        forcing_gain_(p.forcing_gain) {}
  JointAttractor(const JointAttractor&) = delete;  // the controller's tree references it
  JointAttractor& operator=(const JointAttractor&) = delete;

  /// The user's joint target (rad or m); ends any posture. \throws Error if not finite.
  void set_target(const Vec<N>& q_target) {
    if (!q_target.allFinite()) throw Error("JointAttractor::set_target: target is not finite");
    target_ = q_target;
    clear_posture();
  }
  /// The user's gains of the geometry and the forcing (0 and 0 switch the attractor off); ends any
  /// posture. \throws Error if either is negative or not finite.
  void set_gains(double geometry, double forcing) {
    if (!(geometry >= 0 && std::isfinite(geometry)) || !(forcing >= 0 && std::isfinite(forcing)))
      throw Error("JointAttractor::set_gains: gains must be >= 0 and finite");  // checked first: nothing half-set
    term_.geometry().potential().set_gain(geometry);
    forcing_gain_ = forcing;
    clear_posture();
  }
  /// Pulls toward \p q_posture with forcing gain \p forcing_gain until clear_posture (the geometry
  /// gain stays the user's). \throws Error if not finite or the gain is negative.
  void set_posture(const Vec<N>& q_posture, double forcing_gain) {
    if (!q_posture.allFinite()) throw Error("JointAttractor::set_posture: posture is not finite");
    forcing_.set_gain(forcing_gain);
    term_.geometry().potential().set_target(q_posture);
    forcing_.set_target(q_posture);
    posture_ = true;
  }
  /// Back to the user's target and gains.
  void clear_posture() {
    term_.geometry().potential().set_target(target_);
    forcing_.set_target(target_);
    forcing_.set_gain(forcing_gain_);
    posture_ = false;
  }
  /// Whether a posture is active.
  [[nodiscard]] bool has_posture() const { return posture_; }
  /// The target being pulled toward (the posture while one is active, else the user's).
  [[nodiscard]] const Vec<N>& active_target() const { return forcing_.target(); }
  /// The user's target.
  [[nodiscard]] const Vec<N>& target() const { return target_; }
  /// The geometry gain in force.
  [[nodiscard]] double geometry_gain() const { return term_.geometry().potential().gain(); }
  /// The forcing gain in force (the posture's while one is active).
  [[nodiscard]] double forcing_gain() const { return forcing_.gain(); }
  /// The parameters.
  [[nodiscard]] const Params& params() const { return p_; }

  /// Nothing to compute: the map is the identity.
  void update(const TickKinematics<N>& /*tick*/) {}
  /// pull(identity, term).
  [[nodiscard]] auto geometry() const { return pull(IdentityMap<N>{}, term_); }
  /// pull(identity, forcing).
  [[nodiscard]] auto forcing() const { return pull(IdentityMap<N>{}, forcing_); }

 private:
  Params p_;
  JointTerm term_;
  LogCoshPotential<N> forcing_;
  Vec<N> target_;
  double forcing_gain_;  // the user's (a posture overrides the potential's gain)
  bool posture_ = false;
};

}  // namespace fabrics
