/// \file
/// A lightweight articulated-body simulator for any RobotModel<N>: ABA forward dynamics,
/// semi-implicit (symplectic) Euler at a configurable rate (default 1 kHz), torque limits, the
/// model's viscous damping and (smoothed) Coulomb friction, computed-torque PD tracking of a
/// fabric's (qₑ, q̇ₑ, q̈ₑ) (thesis eq. 3.12), moving obstacles advanced with the simulation clock,
/// and an FCL collision monitor reporting world and self contacts every step. SI units throughout.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <string>

#include <fabrics/controller.hpp>
#include <fabrics/robot/dynamics.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/robot/model.hpp>
#include <fabrics/world/collision.hpp>
#include <fabrics/world/world.hpp>

namespace fabrics {

/// Settings of a Simulator.
template <int N>
struct SimParams {
  double rate = 1000.0;             ///< Physics steps per second (Hz); 1 kHz as a torque-controlled arm.
  bool gravity = true;              ///< Apply the model's gravity.
  bool joint_damping = true;        ///< Apply the model's viscous damping −d·q̇.
  bool joint_friction = true;       ///< Apply the model's Coulomb friction −f·tanh(q̇/v_s).
  double friction_velocity = 0.01;  ///< v_s (rad/s): smoothing of the friction sign, avoids chatter.
  bool torque_limits = true;        ///< Clamp commanded torques to ±τ_max.
  bool collisions = true;           ///< Run the FCL collision monitor every step.
  CollisionOptions contacts;        ///< What the monitor counts (the base's spheres: not by default).
  /// Hard joint end stops at the position limits, as on the hardware: a joint reaching its limit
  /// stops there (inelastic: its velocity into the stop is removed). Without them a joint driven
  /// past its limit keeps going, and a long random-torque run can spin the arm up until the
  /// explicit integration blows up (then step() throws).
  bool joint_stops = true;
  /// PD gains of the computed-torque tracker (1/s², 1/s): critically damped, ω = 40 rad/s, well
  /// below the 1 kHz rate and above the fabric's 60 Hz updates.
  Vec<N> kp = Vec<N>::Constant(1600.0);
  Vec<N> kd = Vec<N>::Constant(80.0);  ///< 2ω.
};

/// What one physics step did.
struct SimReport {
  CollisionReport contacts;   ///< World and self contacts after the step (if monitored).
  bool torque_saturated = false;  ///< Some commanded torque exceeded its limit and was clamped.
  bool position_limit = false;    ///< Some joint is outside its position limits after the step.
};

/// Simulator of one robot; holds its state, buffers and (optionally) a World it advances.
template <int N>
class Simulator {
 public:
  /// A simulator of \p model (kept by reference: it must outlive the simulator).
  explicit Simulator(const RobotModel<N>& model, SimParams<N> params = {});

  /// Sets the state (positions, velocities) and the clock to 0.
  void reset(const VecIn<N>& q, const VecIn<N>& qd);
  /// Obstacles to advance and check against (null: none). Kept by pointer; advanced by step().
  void set_world(World* world) { world_ = world; }

  /// Joint positions.
  const Vec<N>& q() const { return q_; }
  /// Joint velocities.
  const Vec<N>& qd() const { return qd_; }
  /// Accelerations of the last step.
  const Vec<N>& qdd() const { return qdd_; }
  /// Torques applied in the last step (after limits).
  const Vec<N>& tau() const { return tau_; }
  /// Simulated time (s).
  double time() const { return time_; }
  /// Physics step (s).
  double dt() const { return 1.0 / params_.rate; }
  /// Settings.
  const SimParams<N>& params() const { return params_; }
  /// Kinematics of the current state (valid after a step with the monitor on, or after kinematics()).
  const KinematicsData<N>& kinematics_data() const { return dyn_.kin; }

  /// Kinetic energy ½q̇ᵀM(q)q̇ (J).
  double kinetic_energy();

  /// Computed-torque PD tracking (thesis eq. 3.12): τ = M(q)(q̈_d + K_p(q_d − q) + K_d(q̇_d − q̇))
  /// + C(q, q̇)q̇ + g(q) (one RNEA pass), plus compensation of the model's damping and friction.
  const Vec<N>& tracking_torque(const FabricState<N>& desired);

  /// One physics step with commanded torques \p tau: limits, passive torques, ABA, semi-implicit
  /// Euler (q̇ ← q̇ + dt·q̈, then q ← q + dt·q̇), world advance, collision monitor.
  const SimReport& step(const VecIn<N>& tau);

  /// tracking_torque(desired) then step().
  const SimReport& track(const FabricState<N>& desired) { return step(tracking_torque(desired)); }

 private:
  // Damping and friction torques acting on the joints at the current velocity.
  const Vec<N>& passive_torques();

  const RobotModel<N>* model_;
  SimParams<N> params_;
  DynamicsData<N> dyn_;
  CollisionChecker<N> checker_;
  World* world_ = nullptr;
  Vec<N> q_, qd_, qdd_ = Vec<N>::Zero(), tau_ = Vec<N>::Zero(), total_, passive_, ref_, cmd_;
  double time_ = 0;
  SimReport report_;
};

// Simulator's members, out of the class so that `extern template` (fabrics/instantiate.hpp) covers them.

template <int N>
Simulator<N>::Simulator(const RobotModel<N>& model, SimParams<N> params)
    : model_(&model), params_(params), dyn_(model), checker_(model, params.contacts) {
  if (!(params_.rate > 0) || !std::isfinite(params_.rate)) throw Error("Simulator: rate must be positive and finite");
  if (!(params_.friction_velocity > 0)) throw Error("Simulator: friction_velocity must be positive");
  if (!params_.kp.allFinite() || !params_.kd.allFinite() || (params_.kp.array() < 0).any() || (params_.kd.array() < 0).any())
    throw Error("Simulator: PD gains must be finite and non-negative");
  reset(model.q_neutral, Vec<N>::Zero());
}

template <int N>
void Simulator<N>::reset(const VecIn<N>& q, const VecIn<N>& qd) {
  if (!q.allFinite() || !qd.allFinite()) throw Error("Simulator::reset: non-finite state");
  q_ = q, qd_ = qd, qdd_.setZero(), tau_.setZero();
  time_ = 0;
}

template <int N>
double Simulator<N>::kinetic_energy() {
  crba(*model_, dyn_, q_);
  return 0.5 * qd_.dot(dyn_.M * qd_);
}

template <int N>
const Vec<N>& Simulator<N>::tracking_torque(const FabricState<N>& desired) {
  if (!desired.q.allFinite() || !desired.qd.allFinite() || !desired.qdd.allFinite())
    throw Error("Simulator::tracking_torque: non-finite desired state");
  ref_ = desired.qdd + params_.kp.cwiseProduct(desired.q - q_) + params_.kd.cwiseProduct(desired.qd - qd_);
  cmd_ = rnea(*model_, dyn_, q_, qd_, ref_);
  if (!params_.gravity) cmd_ -= gravity_torques(*model_, dyn_, q_);
  cmd_ -= passive_torques();
  return cmd_;
}

template <int N>
const SimReport& Simulator<N>::step(const VecIn<N>& tau) {
  if (!tau.allFinite()) throw Error("Simulator::step: non-finite torque command");
  report_ = SimReport{};
  tau_ = tau;
  if (params_.torque_limits) {
    const Vec<N> clamped = tau_.cwiseMax(-model_->tau_max).cwiseMin(model_->tau_max);
    report_.torque_saturated = (clamped.array() != tau_.array()).any();
    tau_ = clamped;
  }
  total_ = tau_ + passive_torques();
  if (!params_.gravity) total_ += gravity_torques(*model_, dyn_, q_);
  qdd_ = aba(*model_, dyn_, q_, qd_, total_);
  const double h = dt();
  qd_ += h * qdd_;
  q_ += h * qd_;
  time_ += h;
  if (!q_.allFinite() || !qd_.allFinite()) throw Error("Simulator::step: the state became non-finite");
  report_.position_limit = (q_.array() < model_->q_min.array()).any() || (q_.array() > model_->q_max.array()).any();
  if (params_.joint_stops && report_.position_limit)
    for (int i = 0; i < N; ++i) {
      if (q_[i] > model_->q_max[i]) q_[i] = model_->q_max[i], qd_[i] = std::min(qd_[i], 0.0);
      if (q_[i] < model_->q_min[i]) q_[i] = model_->q_min[i], qd_[i] = std::max(qd_[i], 0.0);
    }
  if (world_) world_->advance(h);
  if (params_.collisions) {
    forward_kinematics(*model_, dyn_.kin, q_);
    sphere_kinematics(*model_, dyn_.kin);
    report_.contacts = world_ ? checker_.check(dyn_.kin, *world_) : checker_.check_self(dyn_.kin);
  }
  return report_;
}

template <int N>
const Vec<N>& Simulator<N>::passive_torques() {
  passive_.setZero();
  if (params_.joint_damping) passive_ -= model_->damping.cwiseProduct(qd_);
  if (params_.joint_friction)
    passive_ -= model_->friction.cwiseProduct((qd_ / params_.friction_velocity).array().tanh().matrix());
  return passive_;
}


/// The explicit instantiations of this header for DOF \p N: `EXTERN` is `extern` for the
/// declarations (FABRICS_EXTERN_COMMON_DOFS), empty for the definitions (fabrics/instantiate.hpp).
#define FABRICS_SIMULATOR_TEMPLATES(EXTERN, N) \
  EXTERN template class Simulator<N>;

FABRICS_EXTERN_COMMON_DOFS(FABRICS_SIMULATOR_TEMPLATES)

}  // namespace fabrics
