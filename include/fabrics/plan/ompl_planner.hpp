/// \file
/// plan_joint_path (declared in fabrics/plan/path.hpp): OMPL's AIT* or RRT-Connect over the
/// project's own collision model. Needs OMPL (Debian libompl-dev; CMake: find_package(ompl)) and
/// is not included by <fabrics/fabrics.hpp>: the header-only core does not depend on it. The
/// project compiles it once for N = 6 and 7 (the fabrics_planner library of tools/); a user with
/// OMPL may include this header instead. Units: SI.
#pragma once

#include <fabrics/plan/path.hpp>
#include <fabrics/robot/ik.hpp>
#include <fabrics/robot/kinematics.hpp>
#include <fabrics/world/clearance.hpp>

#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/AITstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <chrono>
#include <memory>
#include <mutex>
#include <random>

namespace fabrics {

namespace internal {
/// OMPL's global set-up, once per process: its log silenced below warnings, its seed set.
inline void ompl_setup_once(unsigned long seed) {
  static std::once_flag once;
  std::call_once(once, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
    if (seed != 0) ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed));
  });
}
}  // namespace internal

template <int N>
PlanResult<N> plan_joint_path(const RobotModel<N>& model, const World& world, const Vec<N>& start, const std::vector<double>& q_goal,
                              const Eigen::Isometry3d& X_goal, int frame, const PlannerOptions& options) {
  namespace ob = ompl::base;
  namespace og = ompl::geometric;
  options.validate();
  if (!start.allFinite()) throw Error("plan_joint_path: start is not finite");
  if (!q_goal.empty() && static_cast<int>(q_goal.size()) != N)
    throw Error("plan_joint_path: goal configuration has " + std::to_string(q_goal.size()) + " values, expected " + std::to_string(N));
  internal::ompl_setup_once(options.seed);
  const auto t0 = std::chrono::steady_clock::now();
  PlanResult<N> out;
  auto finish = [&](const std::string& why) {
    out.message = why;
    out.planning_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
  };

  // Validity: the evaluator's checks (counted spheres against the world, self pairs) plus a clearance.
  KinematicsData<N> kin(model);
  auto clearance_at = [&](const Vec<N>& q) {
    forward_kinematics(model, kin, q);
    sphere_kinematics(model, kin);
    return self_spheres_overlap(model, kin) ? -std::numeric_limits<double>::infinity() : sphere_clearance(model, kin, world, options.contacts);
  };
  if (clearance_at(start) < 0) return finish("the start is in collision");
  std::vector<Vec<N>> goals;
  if (!q_goal.empty() && !options.plan_to_pose) {
    goals.push_back(Eigen::Map<const Vec<N>>(q_goal.data()));
  } else {  // a goal region: IK solutions from the start and from seeded random configurations
    IkOptions ik;
    ik.restarts = 0;
    ik.solutions = 1;
    std::mt19937_64 rng(options.seed == 0 ? 1 : options.seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Vec<N> seed = start;
    for (int attempt = 0; attempt < 20 * options.goal_samples && static_cast<int>(goals.size()) < options.goal_samples; ++attempt) {
      IkResult<N> r = solve_ik(model, frame, X_goal, seed, ik, [&](const Vec<N>& q) { return clearance_at(q) >= 0; });
      // The same pose nearest the start: a joint a whole turn away (UR arms' ±2π joints) only
      // lengthens the path, and a randomly seeded IK solution lands anywhere in the range.
      if (r.success) r.q = nearest_turn(model, r.q, start);
      if (r.success && std::none_of(goals.begin(), goals.end(), [&](const Vec<N>& g) { return (g - r.q).norm() < 0.1; }))
        goals.push_back(r.q);
      Vec<N> u;
      for (int j = 0; j < N; ++j) u[j] = u01(rng);
      seed = model.configuration_at(u);
    }
    if (goals.empty()) return finish("no collision-free IK solution of the goal pose");
  }
  double goal_clearance = -std::numeric_limits<double>::infinity();
  for (const Vec<N>& g : goals) goal_clearance = std::max(goal_clearance, clearance_at(g));
  if (goal_clearance < 0) return finish("the goal is in collision");
  const double need = std::min(options.clearance, std::max(0.0, goal_clearance - 5e-4));

  auto space = std::make_shared<ob::RealVectorStateSpace>(N);
  ob::RealVectorBounds bounds(N);
  for (int j = 0; j < N; ++j) {
    bounds.setLow(j, std::isfinite(model.q_min[j]) ? model.q_min[j] : -2 * M_PI);
    bounds.setHigh(j, std::isfinite(model.q_max[j]) ? model.q_max[j] : 2 * M_PI);
  }
  space->setBounds(bounds);
  og::SimpleSetup ss(space);
  const ob::SpaceInformationPtr& si = ss.getSpaceInformation();
  auto to_vec = [](const ob::State* s) {
    const double* v = s->as<ob::RealVectorStateSpace::StateType>()->values;
    return Vec<N>(Eigen::Map<const Vec<N>>(v));
  };
  ss.setStateValidityChecker([&](const ob::State* s) { return clearance_at(to_vec(s)) >= need; });
  double travel = options.max_sphere_travel;
  for (const CollisionSphere& sp : model.spheres) travel = std::min(travel, 2 * sp.radius);
  const double step = travel / robot_sweep_bound(model);  // rad between checked states
  si->setStateValidityCheckingResolution(std::min(1.0, step / space->getMaximumExtent()));
  auto scoped = [&](const Vec<N>& q) {
    ob::ScopedState<ob::RealVectorStateSpace> st(space);
    for (int j = 0; j < N; ++j) st[j] = std::clamp(q[j], bounds.low[j], bounds.high[j]);
    return st;
  };
  ss.setStartState(scoped(start));
  auto goal = std::make_shared<ob::GoalStates>(si);
  for (const Vec<N>& g : goals) goal->addState(scoped(g));
  ss.setGoal(goal);
  ss.setOptimizationObjective(std::make_shared<ob::PathLengthOptimizationObjective>(si));
  if (options.planner == PlannerKind::kAitStar)
    ss.setPlanner(std::make_shared<og::AITstar>(si));
  else
    ss.setPlanner(std::make_shared<og::RRTConnect>(si));
  ss.setup();
  const ob::PlannerStatus status = ss.solve(options.time);
  if (status != ob::PlannerStatus::EXACT_SOLUTION) return finish("no path within " + std::to_string(options.time) + " s (" + status.asString() + ")");
  if (options.planner == PlannerKind::kRrtConnect) ss.simplifySolution(0.1 * options.time);
  const og::PathGeometric& path = ss.getSolutionPath();
  for (std::size_t i = 0; i < path.getStateCount(); ++i) out.path.push_back(to_vec(path.getState(i)));
  // Every state of the returned path, interpolated at half the step, must be contact-free.
  for (std::size_t i = 1; i < out.path.size(); ++i) {
    const Vec<N> d = out.path[i] - out.path[i - 1];
    const int steps = std::max(1, static_cast<int>(std::ceil(2 * d.norm() / step)));
    for (int k = 1; k <= steps; ++k)
      if (clearance_at(out.path[i - 1] + d * (static_cast<double>(k) / steps)) < 0) {
        out.path.clear();
        return finish("the planner's path touches an obstacle between checked states");
      }
  }
  out.success = true;
  out.length = path_length(out.path);
  return finish("");
}

}  // namespace fabrics
