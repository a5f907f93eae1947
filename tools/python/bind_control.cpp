// Python bindings: the controller's parameters, FabricState, FabricController and the Simulator.
#include "bindings.hpp"

#include <fabrics/controller.hpp>
#include <fabrics/sim/simulator.hpp>

#include <tuple>

namespace fabrics::python {
namespace {

template <int N>
void bind_dof(py::module_& m) {
  using Model = RobotModel<N>;
  using State = FabricState<N>;
  using Ctrl = FabricController<N>;
  const std::string state_name = dof_name("FabricState", N);

  py::class_<State> state(m, state_name.c_str(),
                          ("Joint state of the fabric: q, qd and qdd (the acceleration of the last step) as writable NumPy views "
                           "of shape (" + std::to_string(N) + ",), no copies. C++ fabrics::FabricState<" + std::to_string(N) + ">.")
                              .c_str());
  auto set = [state_name](const char* field) {
    const std::string what = state_name + "." + field;
    return [what](Vec<N>& dst, py::handle v) { dst = vector<N>(v, what); };
  };
  state
      .def(py::init([set](py::handle q, py::handle qd, py::handle qdd) {
             State s;
             if (!q.is_none()) set("q")(s.q, q);
             if (!qd.is_none()) set("qd")(s.qd, qd);
             if (!qdd.is_none()) set("qdd")(s.qdd, qdd);
             return s;
           }),
           py::arg("q") = py::none(), py::arg("qd") = py::none(), py::arg("qdd") = py::none(), "A state (zeros where not given).")
      .def_property(
          "q", [](py::object self) { return view(self.cast<State&>().q.data(), N, self); },
          [set](State& s, py::handle v) { set("q")(s.q, v); }, "Position (rad or m): a writable view.")
      .def_property(
          "qd", [](py::object self) { return view(self.cast<State&>().qd.data(), N, self); },
          [set](State& s, py::handle v) { set("qd")(s.qd, v); }, "Velocity (rad/s or m/s): a writable view.")
      .def_property(
          "qdd", [](py::object self) { return view(self.cast<State&>().qdd.data(), N, self); },
          [set](State& s, py::handle v) { set("qdd")(s.qdd, v); }, "Acceleration of the last step (rad/s^2): a writable view.")
      .def("copy", [](const State& s) { return s; }, "An independent copy.")
      .def("__repr__", [state_name](const State& s) {
        std::string r = "<fabrics." + state_name + " q=[";
        for (int j = 0; j < N; ++j) r += (j ? ", " : "") + std::to_string(s.q[j]);
        return r + "]>";
      });

  py::class_<Ctrl>(m, dof_name("FabricController", N).c_str(),
                   ("The geometric-fabric controller for a " + std::to_string(N) +
                    "-joint robot: the thesis's default composition (end-effector and joint attractors, obstacle, self and "
                    "joint-limit repulsion) with damping, acceleration/jerk limits, the state box and the clearance guard. "
                    "C++ fabrics::FabricController<" + std::to_string(N) + ">. Keeps its model (and world) alive.")
                       .c_str())
      .def(py::init<const Model&, const FabricParams&>(), py::arg("model"), py::arg("params") = FabricParams{}, py::keep_alive<1, 2>(),
           "A controller for model (referenced) with params (copied; raises fabrics.Error naming a field out of range). "
           "The goal starts at the tip pose of model.q_neutral.")
      .def(
          "set_goal", [](Ctrl& c, py::handle X, py::handle f) { c.set_goal(pose(X, "set_goal: pose"), frame_arg(c.model(), f)); },
          py::arg("pose"), py::arg("frame") = py::none(),
          "Goal pose (4x4, base frame) of a frame (name, index, or None: the tip). Ends any posture. Raises fabrics.Error if "
          "the pose is not finite or not rigid.")
      .def(
          "set_goal_with_posture",
          [](Ctrl& c, py::handle X, py::handle q, py::handle f) {
            const Eigen::Isometry3d goal = pose(X, "set_goal_with_posture: pose");
            const Vec<N> qc = vector<N>(q, "set_goal_with_posture: q_current");
            const int frame = frame_arg(c.model(), f);
            py::gil_scoped_release nogil;
            return c.set_goal_with_posture(goal, qc, frame);
          },
          py::arg("pose"), py::arg("q_current"), py::arg("frame") = py::none(),
          "Goal pose plus a posture from inverse kinematics seeded at q_current (collision-free solutions only); the joint "
          "attractor then pulls toward it. Returns the IkResult (on failure only the goal is set). 0.05-2 ms: call it when "
          "the goal changes. Releases the GIL.")
      .def("goal", [](const Ctrl& c) { return to_numpy(c.goal()); }, "The current goal pose (4x4).")
      .def(
          "set_approach_configuration",
          [](Ctrl& c, py::handle q) { c.set_approach_configuration(vector<N>(q, "set_approach_configuration: q_goal")); }, py::arg("q_goal"),
          "The configuration the arm will have at the goal: the goal approach relieves every sphere near its goal position "
          "(pulls nothing toward it). Call after set_goal, which resets it.")
      .def(
          "set_joint_target", [](Ctrl& c, py::handle q) { c.set_joint_target(vector<N>(q, "set_joint_target: q_target")); }, py::arg("q_target"),
          "Joint-space target of the joint attractor; ends any posture.")
      .def("set_joint_attractor_gains", &Ctrl::set_joint_attractor_gains, py::arg("geometry"), py::arg("forcing"),
           "Gains of the joint attractor's geometry and forcing (0 and 0 switch it off); ends any posture.")
      .def(
          "set_world", [](Ctrl& c, const World* w) { c.set_world(w); }, py::arg("world"), py::keep_alive<1, 2>(),
          "The World whose obstacles repel the arm (referenced and kept alive; None removes it). Call it again after adding "
          "obstacles, so buffers grow outside the control loop.")
      .def(
          "step", [](Ctrl& c, const State& s, double dt) { return c.step(s, dt); }, py::arg("state"), py::arg("dt"),
          "One control tick of dt seconds from state: evaluates the fabric, limits, integrates; returns the next state. "
          "Raises fabrics.Error for a non-finite state or dt <= 0.")
      .def(
          "rollout",
          [](Ctrl& c, const State& s0, double dt, int steps) {
            if (steps < 0) throw Error("FabricController.rollout: steps must be >= 0");
            Eigen::Matrix<double, Eigen::Dynamic, N, Eigen::RowMajor> Q(steps, N), QD(steps, N);
            State s = s0;
            {
              py::gil_scoped_release nogil;
              for (int k = 0; k < steps; ++k) {
                s = c.step(s, dt);
                Q.row(k) = s.q.transpose();
                QD.row(k) = s.qd.transpose();
              }
            }
            return std::make_tuple(s, to_numpy(Q), to_numpy(QD));
          },
          py::arg("state"), py::arg("dt"), py::arg("steps"),
          "steps ticks of dt from state in C++ (the world held as it is), with the GIL released. Returns (final state, "
          "q after each step (steps, N), qd after each step (steps, N)): the same states as calling step() in a loop.")
      .def_property_readonly("diagnostics", [](const Ctrl& c) { return c.diagnostics(); }, "Diagnostics of the last step (a copy).")
      .def_property_readonly("params", [](const Ctrl& c) { return c.params(); }, "The parameters (a copy).")
      .def_property_readonly("model", [](const Ctrl& c) -> const Model& { return c.model(); }, py::return_value_policy::reference_internal,
                             "The model.")
      .def("acceleration_bound", [](const Ctrl& c, double dt) { return to_numpy(c.acceleration_bound(dt)); }, py::arg("dt"),
           "Per-joint acceleration bound min(qdd_max, dt qddd_max / 2) (thesis eq. 3.8).");
  m.def("FabricController", [](const Model& r, const FabricParams& p) { return std::make_unique<Ctrl>(r, p); }, py::arg("model"),
        py::arg("params") = FabricParams{}, py::keep_alive<0, 1>(),
        "A FabricController6 or FabricController7 for model (see those classes).");

  using SP = SimParams<N>;
  py::class_<SP> sp(m, dof_name("SimParams", N).c_str(), "Settings of the Simulator.");
  sp.def(py::init<>())
      .def_readwrite("rate", &SP::rate, "Physics steps per second (Hz).")
      .def_readwrite("gravity", &SP::gravity, "Apply the model's gravity.")
      .def_readwrite("joint_damping", &SP::joint_damping, "Apply the model's viscous damping.")
      .def_readwrite("joint_friction", &SP::joint_friction, "Apply the model's Coulomb friction.")
      .def_readwrite("friction_velocity", &SP::friction_velocity, "Smoothing velocity of the friction sign (rad/s).")
      .def_readwrite("torque_limits", &SP::torque_limits, "Clamp commanded torques to +-tau_max.")
      .def_readwrite("collisions", &SP::collisions, "Run the FCL collision monitor every step.")
      .def_readwrite("joint_stops", &SP::joint_stops, "Hard stops at the position limits.");
  vector_property(sp, "kp", &SP::kp, "Tracking stiffness per joint (1/s^2).");
  vector_property(sp, "kd", &SP::kd, "Tracking damping per joint (1/s).");

  using Sim = Simulator<N>;
  py::class_<Sim>(m, dof_name("Simulator", N).c_str(),
                  "Articulated-body simulator of a model (ABA, semi-implicit Euler at params.rate) with torque limits, "
                  "damping, friction, joint stops and the collision monitor. Keeps its model (and world) alive.")
      .def(py::init<const Model&, SP>(), py::arg("model"), py::arg("params") = SP{}, py::keep_alive<1, 2>())
      .def(
          "reset", [](Sim& s, py::handle q, py::handle qd) { s.reset(vector<N>(q, "Simulator.reset: q"), vector<N>(qd, "Simulator.reset: qd")); },
          py::arg("q"), py::arg("qd"), "Puts the robot at (q, qd) and the clock at 0.")
      .def("set_world", &Sim::set_world, py::arg("world"), py::keep_alive<1, 2>(),
           "The World the collision monitor checks and each step advances in time (None: none).")
      .def_property_readonly("q", [](const Sim& s) { return to_numpy(s.q()); }, "Position.")
      .def_property_readonly("qd", [](const Sim& s) { return to_numpy(s.qd()); }, "Velocity.")
      .def_property_readonly("qdd", [](const Sim& s) { return to_numpy(s.qdd()); }, "Acceleration of the last step.")
      .def_property_readonly("tau", [](const Sim& s) { return to_numpy(s.tau()); }, "Commanded torque of the last step (after limits).")
      .def_property_readonly("time", &Sim::time, "Simulated time (s).")
      .def_property_readonly("dt", &Sim::dt, "Physics step (s).")
      .def("kinetic_energy", &Sim::kinetic_energy, "Kinetic energy (J).")
      .def(
          "tracking_torque", [](Sim& s, const State& d) { return to_numpy(s.tracking_torque(d)); }, py::arg("desired"),
          "Computed-torque command tracking a desired FabricState.")
      .def(
          "step", [](Sim& s, py::handle tau) { return s.step(vector<N>(tau, "Simulator.step: tau")); }, py::arg("tau"),
          "One physics step with commanded torque tau; returns the SimReport.")
      .def(
          "track", [](Sim& s, const State& d) { return s.track(d); }, py::arg("desired"),
          "One physics step tracking the desired FabricState (computed torque); returns the SimReport.");
  m.def("Simulator", [](const Model& r, const SP& p) { return std::make_unique<Sim>(r, p); }, py::arg("model"), py::arg("params") = SP{},
        py::keep_alive<0, 1>(), "A Simulator6 or Simulator7 for model.");
}

/// Binds one field with its documentation.
#define FIELD(cls, T, name, doc) cls.def_readwrite(#name, &T::name, doc)

}  // namespace

void bind_control(py::module_& m) {
  py::class_<BarrierParams> b(m, "BarrierParams", "A barrier potential psi = k_b/x + (k_r/a) log(1 + exp(-a (x - x0))), floored and cut off.");
  b.def(py::init<>());
  FIELD(b, BarrierParams, barrier_gain, "k_b: strength of the 1/x wall.");
  FIELD(b, BarrierParams, relu_gain, "k_r: slope of the soft-ReLU ramp far from the wall.");
  FIELD(b, BarrierParams, sharpness, "a (1/unit of x): how sharply the ramp switches off past x0.");
  FIELD(b, BarrierParams, offset, "x0: distance at which the ramp switches off.");
  FIELD(b, BarrierParams, floor, "x_min > 0: below it psi continues as its tangent line (finite at contact).");
  FIELD(b, BarrierParams, cutoff, "x_c: psi is 0 beyond it (inf: no cutoff).");

  py::class_<TanhMassParams> tm(m, "TanhMassParams", "Mass m(d) rising from mass_far to mass_near as the target nears.");
  tm.def(py::init<>());
  FIELD(tm, TanhMassParams, mass_far, "Mass far from the target.");
  FIELD(tm, TanhMassParams, mass_near, "Mass at the target.");
  FIELD(tm, TanhMassParams, sharpness, "How fast the mass rises (1/m).");
  FIELD(tm, TanhMassParams, offset, "Distance around which the rise happens (m).");
  FIELD(tm, TanhMassParams, smoothing, "Smoothing of the distance at the target (m).");

  py::class_<EeAttractorParams> ee(m, "EeAttractorParams", "The end-effector attractor (thesis 3.3.1): three points on the goal frame.");
  ee.def(py::init<>());
  FIELD(ee, EeAttractorParams, point_offset, "Distance (m) of the 2nd and 3rd attractor points from the frame origin.");
  FIELD(ee, EeAttractorParams, geometry_gain, "Gain of the geometry potential k log cosh(a |x_d - x|).");
  FIELD(ee, EeAttractorParams, geometry_sharpness, "Its sharpness a (1/m).");
  FIELD(ee, EeAttractorParams, mass, "The energy's mass (TanhMassParams).");
  FIELD(ee, EeAttractorParams, forcing_gain, "Gain of the forcing potential (what makes the fabric converge).");
  FIELD(ee, EeAttractorParams, forcing_sharpness, "Its sharpness (1/m).");

  py::class_<JointAttractorParams> ja(m, "JointAttractorParams", "The joint-space attractor (thesis 3.3.2).");
  ja.def(py::init<>());
  FIELD(ja, JointAttractorParams, geometry_gain, "Gain of the geometry potential toward the joint target.");
  FIELD(ja, JointAttractorParams, geometry_sharpness, "Its sharpness (1/rad).");
  FIELD(ja, JointAttractorParams, mass, "Isotropic joint-space mass (kg m^2).");
  FIELD(ja, JointAttractorParams, forcing_gain, "Forcing toward the joint target (0: geometry only).");
  FIELD(ja, JointAttractorParams, forcing_sharpness, "Its sharpness (1/rad).");

  py::class_<PostureParams> pp(m, "PostureParams", "The posture of set_goal_with_posture.");
  pp.def(py::init<>());
  FIELD(pp, PostureParams, forcing_gain, "Forcing gain toward the posture (N m at saturation).");
  FIELD(pp, PostureParams, ik, "Inverse kinematics of the posture (IkOptions).");
  FIELD(pp, PostureParams, clearance, "Clearance (m) the posture keeps from the world's obstacles.");

  py::class_<RepulsionParams> rp(m, "RepulsionParams", "A repulsion: barrier geometry, its energy, and its short-ranged forcing copy.");
  rp.def(py::init<>());
  FIELD(rp, RepulsionParams, barrier, "Barrier geometry (BarrierParams).");
  FIELD(rp, RepulsionParams, metric, "Barrier energy gain.");
  FIELD(rp, RepulsionParams, forcing, "The forcing copy (BarrierParams).");
  FIELD(rp, RepulsionParams, activation, "Pairs closer than this (m or rad) and approaching carry the barrier term.");
  FIELD(rp, RepulsionParams, forcing_range, "Pairs closer than this carry the forcing copy; also its cutoff.");
  FIELD(rp, RepulsionParams, approaching_first, "List the approaching pairs first in the batch (faster; same terms).");
  py::class_<GoalApproachParams> ga(m, "GoalApproachParams", "The goal-aware final approach of the obstacle repulsion.");
  ga.def(py::init<>());
  FIELD(ga, GoalApproachParams, enabled, "Relieve the pairs the goal brings close.");
  FIELD(ga, GoalApproachParams, reference, "Clearance (m) a relieved pair looks to have at the goal.");
  FIELD(ga, GoalApproachParams, tolerance, "How far (m) below its goal clearance the guard lets a relieved pair come.");
  FIELD(ga, GoalApproachParams, min_clearance, "Smallest clearance (m) the guard keeps for any pair.");
  FIELD(ga, GoalApproachParams, inner_radius, "Full relief within this distance (m) of a sphere's goal position.");
  FIELD(ga, GoalApproachParams, outer_radius, "No relief beyond this distance (m).");
  FIELD(ga, GoalApproachParams, contact_band, "Pairs whose goal clearance is below -contact_band (m) are not relieved.");
  py::class_<ObstacleRepulsionParams, RepulsionParams> orp(m, "ObstacleRepulsionParams", "Sphere-obstacle repulsion (thesis 3.3.3).");
  orp.def(py::init<>());
  FIELD(orp, ObstacleRepulsionParams, approach, "The goal approach (GoalApproachParams).");
  FIELD(orp, ObstacleRepulsionParams, base_spheres, "Repel the base's spheres too (no joint moves them).");
  py::class_<SelfRepulsionParams, RepulsionParams>(m, "SelfRepulsionParams", "Self-collision repulsion.").def(py::init<>());
  py::class_<LimitRepulsionParams, RepulsionParams>(m, "LimitRepulsionParams", "Joint-limit barriers.").def(py::init<>());

  py::class_<GuardParams> gp(m, "GuardParams", "The clearance guard: every pair near contact keeps room to stop margin clear.");
  gp.def(py::init<>());
  FIELD(gp, GuardParams, enabled, "Run it.");
  FIELD(gp, GuardParams, margin, "Distance (m) kept between a sphere and an obstacle or another sphere.");
  FIELD(gp, GuardParams, brake_fraction, "Fraction of a pair's braking capacity it may use.");
  FIELD(gp, GuardParams, sweeps, "Alternating-projection sweeps at most.");

  py::class_<ControlParams> cp(m, "ControlParams", "Damping, limits, the clearance guard and the energy check.");
  cp.def(py::init<>());
  FIELD(cp, ControlParams, damping, "Joint-space damping b in B = b I + beta M (N m s/rad).");
  FIELD(cp, ControlParams, metric_damping, "Metric-proportional damping beta (1/s).");
  FIELD(cp, ControlParams, velocity_scale, "Fraction of the velocity limits the fabric may use.");
  FIELD(cp, ControlParams, limit_acceleration, "Acceleration/jerk limiting with (M + alpha I) (thesis 3.3.4).");
  FIELD(cp, ControlParams, enforce_state_limits, "Keep the state inside the position and velocity limits.");
  FIELD(cp, ControlParams, guard, "The clearance guard (GuardParams).");
  FIELD(cp, ControlParams, energy_check, "The energy-checked step: H + psi never rises by the fabric's own step.");
  FIELD(cp, ControlParams, energy_tolerance, "Relative tolerance of the energy check.");
  FIELD(cp, ControlParams, max_energy_halvings, "How often the raw fabric's tick may be halved.");
  FIELD(cp, ControlParams, reuse_evaluation,
        "Reuse the energy check's evaluation when the next step is given exactly the state it returned and nothing changed "
        "(the same results bit for bit with it off).");

  py::class_<FabricParams> fp(m, "FabricParams",
                              "Every parameter of the default composition, one member per component (defaults tuned on the "
                              "bundled Panda at 60 Hz). Members are edited in place: p.control.damping = 2.0.");
  fp.def(py::init<>());
  FIELD(fp, FabricParams, ee, "End-effector attractor (EeAttractorParams).");
  FIELD(fp, FabricParams, joint, "Joint-space attractor (JointAttractorParams).");
  FIELD(fp, FabricParams, posture, "The posture of set_goal_with_posture (PostureParams).");
  FIELD(fp, FabricParams, obstacle, "Sphere-obstacle repulsion (ObstacleRepulsionParams).");
  FIELD(fp, FabricParams, self, "Self-collision repulsion (SelfRepulsionParams).");
  FIELD(fp, FabricParams, limits, "Joint-limit barriers (LimitRepulsionParams).");
  FIELD(fp, FabricParams, control, "Damping, limits, clearance guard (ControlParams).");
  fp.def("validate", &FabricParams::validate, "Raises fabrics.Error naming the field that is out of range.");

  py::class_<ComponentStats>(m, "ComponentStats", "Active barriers and minimum clearances of a step.")
      .def_readonly("obstacle_pairs", &ComponentStats::obstacle_pairs, "Sphere-obstacle pairs within activation and approaching.")
      .def_readonly("self_pairs", &ComponentStats::self_pairs, "Self sphere pairs within activation and approaching.")
      .def_readonly("limit_barriers", &ComponentStats::limit_barriers, "Joint-limit barriers within activation and approaching.")
      .def_readonly("min_clearance", &ComponentStats::min_clearance, "Minimum sphere-obstacle distance seen (m).")
      .def_readonly("min_self_clearance", &ComponentStats::min_self_clearance, "Minimum self pair distance seen (m).");
  py::class_<FabricDiagnostics>(m, "FabricDiagnostics", "Per-step diagnostics of a FabricController.")
      .def_readonly("energy", &FabricDiagnostics::energy, "L_e of the combined fabric.")
      .def_readonly("potential", &FabricDiagnostics::potential, "psi of the forcing terms.")
      .def_readonly("alpha_energize", &FabricDiagnostics::alpha_energize, "Energization coefficient.")
      .def_readonly("alpha_limit", &FabricDiagnostics::alpha_limit, "alpha of the (M + alpha I) limiter (0 when not limiting).")
      .def_readonly("clamped_joints", &FabricDiagnostics::clamped_joints, "Joints the position/velocity box clamped.")
      .def_readonly("guarded_pairs", &FabricDiagnostics::guarded_pairs, "Pairs the clearance guard corrected.")
      .def_readonly("energy_next", &FabricDiagnostics::energy_next, "H + psi at the returned state per the energy check (NaN: unchecked).")
      .def_readonly("energy_evaluations", &FabricDiagnostics::energy_evaluations, "Fabric evaluations the energy check took.")
      .def_readonly("energy_substeps", &FabricDiagnostics::energy_substeps, "Sub-steps the tick was split into.")
      .def_readonly("reused_evaluation", &FabricDiagnostics::reused_evaluation, "The step's evaluation was the previous check's.")
      .def_readonly("energy_projected", &FabricDiagnostics::energy_projected, "The check scaled the velocity down.")
      .def_readonly("energy_stopped", &FabricDiagnostics::energy_stopped, "The check's last resort: the arm stopped.")
      .def_readonly("components", &FabricDiagnostics::components, "ComponentStats.");

  py::class_<SimReport>(m, "SimReport", "What a simulator step reports.")
      .def_readonly("contacts", &SimReport::contacts, "World and self contacts after the step (CollisionReport).")
      .def_readonly("torque_saturated", &SimReport::torque_saturated, "Some commanded torque was clamped.")
      .def_readonly("position_limit", &SimReport::position_limit, "Some joint is outside its position limits.");

  bind_dof<6>(m);
  bind_dof<7>(m);
  m.def(
      "FabricState",
      [m](py::handle q, py::handle qd, py::handle qdd) -> py::object {
        const Array a = real_array(q, "FabricState: q");
        const py::ssize_t n = a.ndim() == 1 ? a.shape(0) : -1;
        if (n != 6 && n != 7) throw py::value_error("FabricState: q must have shape (6,) or (7,), got " + shape_of(a));
        return m.attr(dof_name("FabricState", static_cast<int>(n)).c_str())(a, qd, qdd);
      },
      py::arg("q"), py::arg("qd") = py::none(), py::arg("qdd") = py::none(), "A FabricState6 or FabricState7, by the length of q.");
}

}  // namespace fabrics::python
