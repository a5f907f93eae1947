/// \file
/// A planner in the evaluator (fabrics-eval --planner): each problem planned with plan_joint_path,
/// then executed through the same simulator-in-the-loop rollout as the fabric (evaluate_rollout),
/// so its result has the same columns. Two executions: the path time-scaled rest-to-rest
/// (TimedPath, no fabric), or handed to a FabricController as moving targets (PathFollower: the
/// planner + fabric row). OMPL-free: plan_joint_path comes from the fabrics_planner library (or
/// fabrics/plan/ompl_planner.hpp).
#pragma once

#include <fabrics/plan/path.hpp>
#include <fabrics/sim/evaluation.hpp>

namespace fabrics {

/// How a planned path is executed.
enum class PlanExecution {
  kTimeScaling,  ///< TimedPath: rest-to-rest quintics within the limits, tracked by the simulator
  kFabric,       ///< PathFollower: the fabric follows the path (posture + hand pose of a carrot), then the goal
};

/// What a planned rollout adds to its ProblemResult.
template <int N>
struct PlannedResult {
  ProblemResult result;  ///< the rollout (reaction_time: the planning time, the time to the first action)
  PlanResult<N> plan;    ///< the plan it executed
};

/// Plans \p problem (its world at t = 0, its goal configuration when the set gives one, else its
/// goal pose) and rolls the plan out with \p exec. A failed plan: with kTimeScaling, the arm never
/// moves (a failure, rolled out for one tick); with kFabric, the fabric alone drives the arm (the
/// plan only supplies a route when there is one). result.reaction_time is the planning time.
template <int N>
PlannedResult<N> evaluate_planned(const RobotModel<N>& model, const FabricParams& params, const Problem& problem, const EvalOptions& opt,
                                  const PlannerOptions& popt, PlanExecution exec, double lookahead = 0.3, Recording* rec = nullptr,
                                  int record_every = 2) {
  check_start<N>(problem, "evaluate_planned");
  PlannedResult<N> out;
  World world = rollout_world(model, problem, opt);
  const Vec<N> start = Eigen::Map<const Vec<N>>(problem.start.data());
  const int frame = model.frame_index(problem.goal.frame);
  out.plan = plan_joint_path<N>(model, world, start, problem.goal.configuration, problem.goal.X_BG, frame, popt);
  if (exec == PlanExecution::kTimeScaling) {
    if (!out.plan.success) {
      EvalOptions once = opt;
      once.time_limit = 1.0 / opt.control_rate;
      out.result = evaluate_rollout(model, problem, once, world, [](const FabricState<N>& s, double) {
        FabricState<N> held = s;
        held.qd.setZero();
        held.qdd.setZero();
        return held;
      }, rec, record_every);
    } else {
      const TimedPath<N> timed(model, out.plan.path, params.control.velocity_scale);
      double t = 0;
      out.result = evaluate_rollout(model, problem, opt, world, [&](const FabricState<N>&, double dt) {
        t += dt;
        FabricState<N> next;
        timed.sample(t, next.q, next.qd, next.qdd);
        return next;
      }, rec, record_every);
    }
  } else {
    FabricController<N> fabric(model, params);
    fabric.set_world(&world);
    const bool has_configuration = static_cast<int>(problem.goal.configuration.size()) == N;
    auto final_goal = [&] {
      fabric.set_goal(problem.goal.X_BG, frame);
      if (out.plan.success) fabric.joint().set_posture(out.plan.path.back(), params.posture.forcing_gain);
      if (opt.approach_configuration && has_configuration)
        fabric.set_approach_configuration(Eigen::Map<const Vec<N>>(problem.goal.configuration.data()));
    };
    if (!out.plan.success) {
      final_goal();
      out.result = evaluate_rollout(model, problem, opt, world, [&](const FabricState<N>& s, double dt) { return fabric.step(s, dt); }, rec,
                                    record_every);
    } else {
      PathFollower<N> follower(out.plan.path, lookahead);
      KinematicsData<N> kin(model);
      bool ended = false;
      out.result = evaluate_rollout(model, problem, opt, world, [&](const FabricState<N>& s, double dt) {
        if (!ended) {
          const Vec<N> carrot = follower.update(s.q);
          if (follower.at_end()) {
            final_goal();
            ended = true;
          } else {
            forward_kinematics(model, kin, carrot);
            fabric.set_goal(frame_pose(model, kin, frame), frame);
            fabric.joint().set_posture(carrot, params.posture.forcing_gain);
          }
        }
        return fabric.step(s, dt);
      }, rec, record_every);
    }
  }
  out.result.reaction_time = out.plan.planning_time;
  return out;
}

}  // namespace fabrics
