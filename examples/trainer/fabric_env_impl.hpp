/// \file
/// The definitions of FabricEnv's members (fabric_env.hpp declares them). The trainer's compiled
/// part (fabric_env.cpp, the CMake target trainer_core) includes this file once and instantiates
/// FabricEnv for N = 6 and 7; every other file sees those as `extern template` and compiles none of
/// it. An environment for another DOF includes this file in one source of its own and instantiates
/// `template class trainer::FabricEnv<5>;` there.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>

#include "fabric_env.hpp"

namespace trainer {

template <int N>
FabricEnv<N>::FabricEnv(std::shared_ptr<const fabrics::RobotModel<N>> model, EnvConfig cfg, ProblemPool pool)
    : model_(std::move(model)), cfg_(std::move(cfg)), pool_(std::move(pool)), fabric_(*model_, cfg_.fabric),
      kin_(*model_), checker_(*model_), map_(cfg_.explore, cfg_.intrinsic_decay, cfg_.intrinsic_offset) {
  if (!(cfg_.policy_rate > 0 && cfg_.control_rate >= cfg_.policy_rate && cfg_.episode_time > 0))
    throw Error("EnvConfig: need 0 < policy_rate <= control_rate and episode_time > 0");
  if (!(cfg_.joint_posture_gain >= 0 && std::isfinite(cfg_.joint_posture_gain))) throw Error("EnvConfig: joint_posture_gain must be >= 0");
  if (cfg_.bps.resolution < 1 || cfg_.explore.resolution < 1) throw Error("EnvConfig: grid resolutions must be positive");
  if (!((cfg_.bps.hi - cfg_.bps.lo).minCoeff() > 0) || !((cfg_.explore.hi - cfg_.explore.lo).minCoeff() > 0))
    throw Error("EnvConfig: grid boxes must have hi > lo on every axis");
  if (cfg_.takeover && !cfg_.switch_to_pure_fabrics) throw Error("EnvConfig: takeover needs switch_to_pure_fabrics true");
  if (!std::isfinite(cfg_.stall_speed)) throw Error("EnvConfig: stall_speed must be finite (negative: off)");
  if (cfg_.stall_speed >= 0 && !cfg_.takeover) throw Error("EnvConfig: stall_speed (takeover at a stall) needs takeover true");
  if (!std::isfinite(cfg_.stall_progress)) throw Error("EnvConfig: stall_progress must be finite (negative: off)");
  if (cfg_.stall_progress >= 0 && cfg_.stall_speed < 0) throw Error("EnvConfig: stall_progress (takeover at a crawl) needs stall_speed on");
  if (!(cfg_.stall_window > 0 && std::isfinite(cfg_.stall_window))) throw Error("EnvConfig: stall_window must be positive (s)");
  metrics_.keypoints = cfg_.keypoints;
  metrics_.keypoint_threshold = cfg_.success_threshold;
  ticks_per_action_ = static_cast<int>(std::lround(cfg_.control_rate / cfg_.policy_rate));
  max_actions_ = static_cast<int>(std::ceil(cfg_.episode_time * cfg_.policy_rate - 1e-9));
  spheres_ = static_cast<int>(model_->spheres.size());
  window_steps_ = std::max(1, static_cast<int>(std::lround(cfg_.stall_window * cfg_.policy_rate)));
  errors_.assign(static_cast<std::size_t>(max_actions_) + 1, 0.0);
  visited_now_.reserve(ticks_per_action_);
  obs_.setZero(obs_dim());
}

template <int N>
typename FabricEnv<N>::Obs FabricEnv<N>::reset(std::uint64_t seed) {
  if (!pool_ || pool_->empty()) throw Error("FabricEnv::reset: no problem pool (use reset_to)");
  fabrics::SceneRng rng(seed);
  const auto i = static_cast<std::size_t>(rng.next() % pool_->size());
  return reset_to((*pool_)[i]);
}

template <int N>
typename FabricEnv<N>::Obs FabricEnv<N>::reset_to(const fabrics::Problem& problem) {
  if (static_cast<int>(problem.start.size()) != N)
    throw Error("FabricEnv: problem '" + problem.name + "' start has " + std::to_string(problem.start.size()) +
                " values, expected " + std::to_string(N));
  finish_episode();
  *world_ = problem.world;
  fabrics::apply_allowed_contacts(*model_, problem, *world_);  // the problem's allowed contacts are not collisions
  moving_ = false;
  for (const auto& o : world_->obstacles()) moving_ |= o.v_WO.squaredNorm() > 0 || o.w_WO.squaredNorm() > 0;
  frame_ = model_->frame_index(problem.goal.frame);
  goal_ = problem.goal.X_BG;
  goal_kp_ = cfg_.keypoints.corners(goal_);
  has_goal_q_ = static_cast<int>(problem.goal.configuration.size()) == N;
  if (has_goal_q_) goal_q_ = Eigen::Map<const fabrics::Vec<N>>(problem.goal.configuration.data());
  fabric_.set_world(world_.get());
  set_pure_fabrics();
  state_ = {};
  state_.q = Eigen::Map<const fabrics::Vec<N>>(problem.start.data());
  q_robot_ = state_.q;
  if (cfg_.dynamics) {
    if (!sim_) sim_.emplace(*model_);
    sim_->set_world(world_.get());
    sim_->reset(state_.q, state_.qd);
  }
  map_.reset();
  actions_ = 0;
  switch_on_ = cfg_.takeover && stage_ == 2;  // takeover: pure fabrics drives first (set up above)
  ever_success_ = false;
  in_episode_ = true;
  result_ = {};
  result_.name = problem.name;
  qdd_prev_.setZero();
  first_tick_ = true;
  fabrics::forward_kinematics(*model_, kin_, q_robot_);
  fabrics::sphere_kinematics(*model_, kin_);
  {
    const Eigen::Isometry3d X0 = fabrics::frame_pose(*model_, kin_, frame_);
    p_prev_ = X0.translation();
    errors_[0] = cfg_.keypoints.error(X0, goal_);
  }
  ticks_ = 0;
  if (rec_) {
    *rec_ = fabrics::Recording();
    rec_->dt = rec_every_ / cfg_.control_rate;
    rec_->add(0.0, kin_, *world_, p_prev_);
  }
  update_bps();
  map_.mark(cfg_.explore.cell_of(p_prev_));  // the start cell counts as visited (no reward)
  build_observation();
  return obs_;
}

template <int N>
ppo::StepResult FabricEnv<N>::step(const Eigen::VectorXf& action) {
  if (!in_episode_) throw Error("FabricEnv::step: call reset() first");
  if (action.size() != act_dim()) throw Error("FabricEnv::step: action has " + std::to_string(action.size()) + " values, expected " + std::to_string(act_dim()));
  if (!action.allFinite()) throw Error("FabricEnv::step: action is not finite");
  const Eigen::VectorXd a = action.cast<double>().cwiseMax(-1.0).cwiseMin(1.0);
  apply_action(a);
  const double dt = 1.0 / cfg_.control_rate;
  visited_now_.clear();
  bool hit = false;
  for (int t = 0; t < ticks_per_action_ && !hit; ++t) {
    hit = tick(dt);
    const int c = cfg_.explore.cell_of(ee_position_);
    if (c >= 0 && std::find(visited_now_.begin(), visited_now_.end(), c) == visited_now_.end()) visited_now_.push_back(c);
  }
  ++actions_;
  // Rewards (Table 3.5).
  double reward = 0;
  const double intrinsic = map_.visit(visited_now_, goal_.translation());
  const bool task = stage_ == 2;
  const double d = cfg_.keypoints.error(fabrics::frame_pose(*model_, current_kin(), frame_), goal_);
  errors_[static_cast<std::size_t>(std::min(actions_, max_actions_))] = d;
  const bool success = !hit && d < cfg_.success_threshold;
  ever_success_ |= success;
  if (cfg_.intrinsic_reward) reward += cfg_.intrinsic_weight * intrinsic;
  if (task) reward += cfg_.dense_reward ? -cfg_.dense_weight * d : (success ? cfg_.success_reward : 0.0);
  if (hit) reward += cfg_.collision_penalty;
  const bool truncated = !hit && actions_ >= max_actions_;
  if (hit || truncated) {
    stats_.collisions += hit;
    finish_episode();
  }
  if (!hit) update_bps_if_moving();
  build_observation();
  return {obs_, static_cast<float>(reward), hit, truncated};
}

template <int N>
void FabricEnv<N>::finish_episode() {
  if (!in_episode_) return;
  in_episode_ = false;
  stats_.episodes += 1;
  stats_.successes += ever_success_;
  stats_.switched += switch_on_;
  stats_.unique_cells += map_.unique();
}

template <int N>
void FabricEnv<N>::set_pure_fabrics() {
  fabric_.set_goal(goal_, frame_);  // resets the approach configuration
  if (has_goal_q_) fabric_.set_approach_configuration(goal_q_);
  fabric_.set_joint_target(model_->q_neutral);
  fabric_.set_joint_attractor_gains(cfg_.fabric.joint.geometry_gain, cfg_.fabric.joint.forcing_gain);
}

template <int N>
void FabricEnv<N>::apply_action(const Eigen::VectorXd& a) {
  const bool deadline = actions_ >= cfg_.switch_deadline * max_actions_;
  bool want = a[act_dim() - 1] > cfg_.switch_threshold || deadline;
  if (stage_ == 2 && cfg_.takeover && cfg_.stall_speed >= 0 && switch_on_ && actions_ > 0 && !deadline) {
    // EnvConfig::stall_speed: pure fabrics drives and has stalled short of the goal
    const bool near = result_.final_keypoint_error < cfg_.success_threshold;
    const bool crawling = cfg_.stall_progress >= 0 && actions_ >= window_steps_ &&
                          errors_[static_cast<std::size_t>(actions_ - window_steps_)] - errors_[static_cast<std::size_t>(actions_)] < cfg_.stall_progress;
    if (!near && (state_.qd.norm() < cfg_.stall_speed || crawling)) want = false;
  }
  if (stage_ == 2 && cfg_.takeover) {  // both ways: pure fabrics set up afresh whenever it takes back over
    if (want && !switch_on_) set_pure_fabrics();
    switch_on_ = want;
  } else if (stage_ == 2 && want && !switch_on_) {
    switch_on_ = true;
    if (cfg_.switch_to_pure_fabrics) {
      set_pure_fabrics();
    } else {  // the thesis: the goal, the joint attractor off
      fabric_.set_goal(goal_, frame_);
      fabric_.set_joint_attractor_gains(0.0, 0.0);
    }
  }
  if (switch_on_) return;
  const Eigen::Isometry3d X = fabrics::frame_pose(*model_, current_kin(), frame_);
  Eigen::Isometry3d T = X;
  T.translation() = (X.translation() + cfg_.translation_scale * a.head<3>()).cwiseMax(cfg_.bps.lo).cwiseMin(cfg_.bps.hi);
  const Eigen::Vector3d r = cfg_.rotation_scale * a.segment<3>(3);
  if (r.norm() > 1e-12) T.linear() = (Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix() * X.linear());
  fabric_.set_goal(T, frame_);
  if (cfg_.joint_action) {
    const fabrics::Vec<N> u = 0.5 * (a.segment<N>(6).array() + 1.0);  // [−1, 1] → [0, 1] of each range
    if (cfg_.joint_posture_gain > 0) fabric_.joint().set_posture(model_->configuration_at(u), cfg_.joint_posture_gain);
    else fabric_.set_joint_target(model_->configuration_at(u));
  }
}

template <int N>
bool FabricEnv<N>::tick(double dt) {
  const fabrics::FabricState<N> next = fabric_.step(state_, dt);
  const bool measuring = !result_.success_strict && !result_.collision_world && !result_.collision_self;
  if (!first_tick_ && measuring) result_.peak_jerk = std::max(result_.peak_jerk, ((next.qdd - qdd_prev_) / dt).cwiseAbs().maxCoeff());
  first_tick_ = false;
  qdd_prev_ = next.qdd;
  bool hit = false;
  if (cfg_.dynamics) {
    const int sub = std::max(1, static_cast<int>(std::lround(dt * sim_->params().rate)));
    for (int k = 1; k <= sub && !hit; ++k) {
      const double w = static_cast<double>(k) / sub;
      fabrics::FabricState<N> d;
      d.q = (1 - w) * state_.q + w * next.q;
      d.qd = (1 - w) * state_.qd + w * next.qd;
      d.qdd = (next.qd - state_.qd) / dt;
      const fabrics::SimReport& rep = sim_->track(d);
      hit = rep.contacts.any();
      if (measuring) result_.collision_world |= rep.contacts.world_contacts > 0, result_.collision_self |= rep.contacts.self_contacts > 0;
    }
    q_robot_ = sim_->q();
  } else {
    world_->advance(dt);
    q_robot_ = next.q;
    fabrics::forward_kinematics(*model_, kin_, q_robot_);
    fabrics::sphere_kinematics(*model_, kin_);
    const fabrics::CollisionReport rep = checker_.check(kin_, *world_);
    hit = rep.any();
    if (measuring) result_.collision_world |= rep.world_contacts > 0, result_.collision_self |= rep.self_contacts > 0;
  }
  state_ = next;
  const Eigen::Isometry3d X = fabrics::frame_pose(*model_, current_kin(), frame_);
  ee_position_ = X.translation();
  ++ticks_;
  if (rec_ && (hit || ticks_ % rec_every_ == 0)) rec_->add(ticks_ * dt, current_kin(), *world_, ee_position_);
  if (!measuring) return hit;
  result_.duration += dt;
  if (hit) return true;
  fabrics::record_pose(result_, p_prev_, X, goal_, result_.duration, metrics_);
  return false;
}

template <int N>
void FabricEnv<N>::update_bps() {
  const auto t0 = std::chrono::steady_clock::now();
  basis_point_set(*world_, cfg_.bps, cfg_.bps_cap, obs_.data());
  bps_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <int N>
void FabricEnv<N>::update_bps_if_moving() {
  if (moving_) update_bps();
  else bps_seconds_ = 0;
}

template <int N>
void FabricEnv<N>::build_observation() {
  float* o = obs_.data() + bps_size();
  if (cfg_.exploration_map) {
    map_.write(o);
    o += cfg_.explore.size();
  }
  const fabrics::KinematicsData<N>& kin = current_kin();
  auto put3 = [&](const Eigen::Vector3d& v) {
    for (int c = 0; c < 3; ++c) *o++ = static_cast<float>(v[c]);
  };
  for (const auto& p : goal_kp_) put3(p);
  for (int j = 0; j < N; ++j) *o++ = static_cast<float>(q_robot_[j]);
  const Eigen::Isometry3d X = fabrics::frame_pose(*model_, kin, frame_);
  ee_position_ = X.translation();
  for (const auto& p : cfg_.keypoints.corners(X)) put3(p);
  for (int j = 0; j < N; ++j) *o++ = static_cast<float>(state_.q[j]);
  for (int j = 0; j < N; ++j) *o++ = static_cast<float>(state_.qd[j]);
  for (int j = 0; j < N; ++j) *o++ = static_cast<float>(state_.qdd[j]);
  for (int s = 0; s < spheres_; ++s) {  // dynamic BPS: sphere centres' distances to the nearest obstacle
    const double d = world_->size() ? world_->distance(Eigen::Vector3d(kin.sphere_centers.row(s).transpose())) : INFINITY;
    *o++ = static_cast<float>(std::min(d, cfg_.bps_cap));
  }
  *o++ = switch_on_ ? 1.0f : 0.0f;
  *o++ = static_cast<float>(static_cast<double>(actions_) / max_actions_);
  if (!obs_.allFinite()) throw Error("FabricEnv: non-finite observation in problem '" + result_.name + "'");
}

}  // namespace trainer
