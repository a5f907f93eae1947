"""The Python module against the C++ library: the same numbers bit for bit, errors as exceptions,
NumPy mistakes refused by name, views without copies, the GIL released in long calls."""
import math
import threading
import time

import numpy as np
import pytest

import fabrics
from conftest import example

reach_scene = example("reach").scene  # examples/python/reach.py's scene: examples/reach.cpp's
DT = 1.0 / 60.0


# --- the same numbers as C++ -----------------------------------------------------------------------

@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_kinematics_agree_with_cpp_to_1e12(reference, robot):
    ref = reference("kinematics")[robot]
    model = fabrics.robots.get(robot)
    kin = fabrics.Kinematics(model)
    for point in ref:
        q = np.array(point["q"])
        kin.update(q)
        for frame in point["frames"].values():
            np.testing.assert_allclose(kin.frame_pose(frame["index"]), frame["pose"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(kin.frame_jacobian(frame["index"]), frame["jacobian"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(fabrics.frame_pose(model, q, frame["index"]), frame["pose"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(fabrics.frame_jacobian(model, q, frame["index"]), frame["jacobian"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.sphere_centers, point["sphere_centers"], rtol=0, atol=1e-12)
        last = len(model.sphere_radii) - 1
        np.testing.assert_allclose(kin.sphere_jacobian(last), point["sphere_jacobian_last"], rtol=0, atol=1e-12)
    assert kin.frame_pose().shape == (4, 4) and kin.frame_jacobian().shape == (6, model.dof)


def test_jacobian_is_the_derivative_of_the_pose():
    """Row and column order of the NumPy arrays: the Jacobian's linear rows against central differences."""
    model = fabrics.robots.panda()
    q = model.configuration_at(np.linspace(0.2, 0.8, 7))
    J = fabrics.frame_jacobian(model, q)
    h = 1e-6
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        fd = (fabrics.frame_pose(model, q + dq)[:3, 3] - fabrics.frame_pose(model, q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(J[:3, j], fd, atol=1e-8)


def test_reach_rollout_equals_cpp_bit_for_bit(reference):
    ref = reference("reach", 300)
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    fabric.set_goal(goal, "panda_hand")
    state = fabrics.FabricState(model.q_neutral)
    for k in range(300):
        state = fabric.step(state, DT)
        assert state.q.tolist() == ref["q"][k], f"step {k}"
        assert state.qd.tolist() == ref["qd"][k], f"step {k}"
    assert fabric.diagnostics.components.min_clearance == ref["min_clearance"]
    # rollout() is the same loop in C++.
    fabric2 = fabrics.FabricController(model)
    fabric2.set_world(world)
    fabric2.set_goal(goal, "panda_hand")
    final, Q, QD = fabric2.rollout(fabrics.FabricState(model.q_neutral), DT, 300)
    assert Q.shape == (300, 7) and Q.tolist() == ref["q"] and QD.tolist() == ref["qd"]
    assert final.q.tolist() == ref["q"][-1]


def test_reach_reaches_the_goal_behind_the_box_without_contact():
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    fabric.set_goal(goal, "panda_hand")
    final, Q, _ = fabric.rollout(fabrics.FabricState(model.q_neutral), DT, 20 * 60)
    checker = fabrics.CollisionChecker(model)
    kin = fabrics.Kinematics(model)
    min_box_clearance = math.inf
    for q in Q:
        kin.update(q)
        assert not checker.check(kin, world)
        r = model.sphere_radii
        d = np.array([world.distance(c) for c in kin.sphere_centers]) - r
        min_box_clearance = min(min_box_clearance, d.min())
    X = fabrics.frame_pose(model, final.q, "panda_hand")
    assert np.linalg.norm(X[:3, 3] - goal[:3, 3]) < 0.01
    assert min_box_clearance < 0.2  # within the barriers' range of the box on the way over it (0.115 m measured), never touching it
    assert min_box_clearance > 0


def test_evaluate_problem_equals_cpp(reference, wall_problems):
    ref = reference("eval", wall_problems)
    model = fabrics.robots.panda()
    problems = fabrics.load_problem_set(str(wall_problems))
    for mode, dynamics in (("ideal", False), ("dynamics", True)):
        opt = fabrics.EvalOptions()
        opt.dynamics = dynamics
        opt.keypoints = fabrics.KeypointBox.for_robot("panda")
        for p, r in zip(problems.problems, ref[mode]):
            got = fabrics.evaluate_problem(model, p, options=opt)
            for key, value in r.items():
                mine = getattr(got, key)
                if value is None:
                    assert math.isnan(mine), key
                else:
                    assert mine == value, f"{mode} {p.name} {key}: {mine} != {value}"


def test_problem_set_round_trips(work, wall_problems):
    s = fabrics.load_problem_set(str(wall_problems))
    assert s.robot == "panda" and len(s) == 2
    out = work / "again.json"
    fabrics.save_problem_set(s, str(out))
    t = fabrics.load_problem_set(str(out))
    for a, b in zip(s.problems, t.problems):
        assert a.name == b.name and a.start.tolist() == b.start.tolist()
        np.testing.assert_allclose(a.goal.pose, b.goal.pose, rtol=0, atol=1e-15)  # rotations are stored as quaternions
        assert len(a.world) == len(b.world)


def test_simulator_tracks_the_fabric():
    """Computed-torque tracking of the reach, the reference interpolated between fabric ticks (as test_sim.cpp)."""
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    fabric.set_goal(goal)
    sim = fabrics.Simulator(model)
    sim.set_world(world)
    s = fabrics.FabricState(model.q_neutral)
    sub = round(fabrics.SimParams7().rate * DT)
    worst = 0.0
    for _ in range(300):
        nxt = fabric.step(s, DT)
        for k in range(1, sub + 1):
            a = k / sub
            d = fabrics.FabricState((1 - a) * s.q + a * nxt.q, (1 - a) * s.qd + a * nxt.qd, (nxt.qd - s.qd) / DT)
            report = sim.track(d)
            assert not report.contacts.any()
            assert (np.abs(sim.tau) <= model.tau_max + 1e-12).all()
            worst = max(worst, np.abs(sim.q - d.q).max())
        s = nxt
    assert worst < 0.01  # rad (the C++ test's bound for its reach)
    assert sim.time == pytest.approx(300 * sub / 1000.0)


# --- errors as exceptions ---------------------------------------------------------------------------

def test_library_errors_are_fabrics_errors(work):
    model = fabrics.robots.panda()
    fabric = fabrics.FabricController(model)
    bad = np.eye(4)
    bad[0, 3] = np.nan
    with pytest.raises(fabrics.Error, match="not finite"):
        fabric.set_goal(bad)
    with pytest.raises(fabrics.Error, match="no frame named 'nope'"):
        fabric.set_goal(np.eye(4), "nope")
    with pytest.raises(fabrics.Error, match="dt must be positive"):
        fabric.step(fabrics.FabricState(model.q_neutral), 0.0)
    with pytest.raises(fabrics.Error, match="not finite"):
        fabric.step(fabrics.FabricState(np.full(7, np.nan)), DT)
    p = fabrics.FabricParams()
    p.control.damping = -1.0
    with pytest.raises(fabrics.Error, match="ControlParams::damping"):
        fabrics.FabricController(model, p)
    with pytest.raises(fabrics.Error, match="bundled: panda, ur5e"):
        fabrics.robots.get("nope")
    urdf = work / "broken.urdf"
    urdf.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(fabrics.Error, match="broken.urdf"):
        fabrics.load_urdf(str(urdf), "a", "b")
    with pytest.raises(fabrics.Error, match="missing.json"):
        fabrics.load_problem_set(str(work / "missing.json"))
    assert issubclass(fabrics.Error, RuntimeError)


def test_numpy_shape_and_dtype_mistakes_are_refused_by_name():
    model = fabrics.robots.panda()
    fabric = fabrics.FabricController(model)
    state = fabrics.FabricState(model.q_neutral)
    with pytest.raises(ValueError, match=r"FabricState7.q: expected shape \(7,\), got \(6,\)"):
        state.q = np.zeros(6)
    with pytest.raises(ValueError, match=r"expected shape \(4, 4\), got \(3, 3\)"):
        fabric.set_goal(np.eye(3))
    with pytest.raises(ValueError, match="bottom row"):
        fabric.set_goal(np.ones((4, 4)))
    with pytest.raises(TypeError, match="real numbers.*complex"):
        fabric.set_joint_target(np.zeros(7, dtype=complex))
    with pytest.raises(TypeError, match="real numbers"):
        fabric.set_joint_target(["a"] * 7)
    with pytest.raises(ValueError, match=r"shape \(6,\) or \(7,\), got \(5,\)"):
        fabrics.FabricState(np.zeros(5))
    with pytest.raises(ValueError, match=r"Kinematics.update: q: expected shape \(7,\), got \(7, 1\)"):
        fabrics.Kinematics(model).update(np.zeros((7, 1)))
    # Real dtypes other than float64 convert: float32 and integers are numbers.
    fabric.set_joint_target(np.zeros(7, dtype=np.float32))
    state.q = list(range(7))
    assert state.q.dtype == np.float64 and state.q.tolist() == list(map(float, range(7)))


def test_state_arrays_are_views_of_the_state():
    state = fabrics.FabricState(np.zeros(7))
    q = state.q
    q[2] = 1.5
    assert state.q[2] == 1.5
    assert np.shares_memory(state.q, state.q)
    copy = state.copy()
    copy.q[2] = 0.0
    assert state.q[2] == 1.5


def test_factories_pick_the_dof():
    ur = fabrics.robots.ur5e()
    assert isinstance(ur, fabrics.RobotModel6) and ur.dof == 6
    assert isinstance(fabrics.FabricController(ur), fabrics.FabricController6)
    assert isinstance(fabrics.FabricState(ur.q_neutral), fabrics.FabricState6)
    assert isinstance(fabrics.Simulator(ur), fabrics.Simulator6)
    s = fabrics.FabricController(ur).step(fabrics.FabricState(ur.q_neutral), DT)
    assert s.q.shape == (6,)


def test_the_gil_is_released_during_long_calls():
    """A rollout of many steps in one thread lets the interpreter run another thread meanwhile."""
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    fabric.set_goal(goal)
    done = threading.Event()
    spent = {}

    def work():
        t0 = time.perf_counter()
        fabric.rollout(fabrics.FabricState(model.q_neutral), DT, 6000)
        spent["rollout"] = time.perf_counter() - t0
        done.set()

    t = threading.Thread(target=work)
    ticks = 0
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    t.join()
    # Held, the interpreter could not return from sleep() until the rollout ended: a few ticks at most.
    assert spent["rollout"] > 0.05
    assert ticks > 0.3 * spent["rollout"] / 0.0015


def test_the_python_reach_example_runs_and_reaches_its_goal():
    import subprocess
    import sys
    path = example("reach").__file__
    out = subprocess.run([sys.executable, path], check=True, capture_output=True, text=True).stdout
    assert "colliding states 0" in out and "not reached" not in out


def test_every_public_binding_has_a_docstring():
    """pybind11 writes signature lines for every function; a binding without a docstring has nothing else."""
    import re

    def documented(name, obj):
        lines = [l.strip() for l in (getattr(obj, "__doc__", None) or "").splitlines() if l.strip()]
        if isinstance(obj, property):
            return bool(lines)
        signature = re.compile(r"^(\d+\. )?" + re.escape(name) + r"\(")
        return any(not signature.match(l) and l != "Overloaded function." for l in lines)

    missing = []
    for mod in (fabrics, fabrics.robots):
        for name in dir(mod):
            obj = getattr(mod, name)
            if name.startswith("_") or isinstance(obj, type(fabrics)):
                continue
            if not documented(name, obj):
                missing.append(f"{mod.__name__}.{name}")
            if isinstance(obj, type) and not hasattr(obj, "__members__"):  # enums: pybind11's own name / value
                for attr, member in vars(obj).items():
                    if not attr.startswith("_") and (callable(member) or isinstance(member, property)) and not documented(attr, member):
                        missing.append(f"{name}.{attr}")
    assert not missing, "bindings without a docstring: " + ", ".join(missing)


def test_load_urdf_gives_the_bundled_ur5e():
    """tools/models/ur5e.urdf is what robots.ur5e() was generated from: the same kinematics."""
    import os
    path = os.path.join(os.path.dirname(__file__), "..", "..", "tools", "models", "ur5e.urdf")
    ur = fabrics.load_urdf(path, "base_link", "tool0")
    bundled = fabrics.robots.ur5e()
    assert isinstance(ur, fabrics.RobotModel6) and ur.joint_names == bundled.joint_names
    np.testing.assert_array_equal(ur.q_max, bundled.q_max)
    for u in (0.3, 0.5, 0.7):
        q = bundled.configuration_at(np.full(6, u))
        np.testing.assert_allclose(fabrics.frame_pose(ur, q), fabrics.frame_pose(bundled, q), rtol=0, atol=1e-12)
    with pytest.raises(fabrics.Error, match="has 6 movable joints, dof=7"):
        fabrics.load_urdf(path, "base_link", "tool0", dof=7)


def test_posture_ik_and_summary():
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    r = fabric.set_goal_with_posture(goal, model.q_neutral)
    assert r.success and r.position_error < 1e-3
    np.testing.assert_allclose(fabrics.frame_pose(model, r.q)[:3, 3], goal[:3, 3], atol=1e-3)
    np.testing.assert_array_equal(fabric.goal(), goal)
    ik = fabrics.solve_ik(model, goal, model.q_neutral, accept=lambda q: q[0] > -10)
    assert ik.success
    rejected = fabrics.solve_ik(model, goal, model.q_neutral, accept=lambda q: False)
    assert not rejected.success
    results = [fabrics.evaluate_problem(model, fabrics.Problem("reach", world, model.q_neutral, fabrics.ProblemGoal(goal, "panda_hand")))]
    s = fabrics.summarize(results)
    assert s.problems == 1 and s.success_strict == 1.0 and s.collision == 0.0
    assert s.time_to_goal == results[0].time_to_goal


def test_moving_obstacles_move():
    world = fabrics.World()
    o = fabrics.Obstacle.sphere(0.05, [0.5, 0.0, 0.5])
    o.velocity = [0.0, 0.1, 0.0]
    world.add(o)
    world.add(fabrics.Obstacle.capsule(0.02, 0.2, np.eye(4)))
    world.add(fabrics.Obstacle.cylinder(0.02, 0.2, np.eye(4)))
    assert world.has_moving() and len(world) == 3
    world.advance(0.5)
    np.testing.assert_allclose(world[0].pose[:3, 3], [0.5, 0.05, 0.5], atol=1e-15)
    assert world.distance([0.5, 0.05, 0.6]) == pytest.approx(0.05)
    with pytest.raises(fabrics.Error, match="obstacle 1: radius must be finite"):
        bad = world[1]
        bad.radius = -1.0
        world[1] = bad


def test_goal_approach_parameters_and_configuration():
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    params = fabrics.FabricParams()
    assert params.obstacle.approach.enabled and params.obstacle.approach.min_clearance > 0
    params.obstacle.approach.outer_radius = 0.0  # below inner_radius
    with pytest.raises(fabrics.Error, match="outer_radius"):
        fabrics.FabricController(model, params)
    fabric = fabrics.FabricController(model)
    fabric.set_world(world)
    fabric.set_goal(goal)
    r = fabric.set_goal_with_posture(goal, model.q_neutral)
    fabric.set_goal(goal)
    fabric.set_approach_configuration(r.q)
    with pytest.raises(ValueError, match="set_approach_configuration: q_goal"):
        fabric.set_approach_configuration(np.zeros(6))
    options = fabrics.EvalOptions()
    assert options.approach_configuration and not options.base_contacts
    results = [fabrics.evaluate_problem(model, fabrics.Problem("reach", world, model.q_neutral, fabrics.ProblemGoal(goal, "panda_hand")))]
    s = fabrics.summarize(results)
    assert s.final_position_error == results[0].final_position_error <= 0.01
    assert s.final_position_error_p90 == pytest.approx(s.final_position_error)


def test_allowed_contacts_are_not_collisions():
    model = fabrics.robots.panda()
    world, goal = reach_scene()
    problem = fabrics.Problem("reach", world, model.q_neutral, fabrics.ProblemGoal(goal, "panda_hand"))
    problem.allowed_contacts = [fabrics.AllowedContact(0, ["panda_hand"])]
    assert problem.allowed_contacts[0].links == ["panda_hand"] and not problem.allowed_contacts[0].all_links
    r = fabrics.evaluate_problem(model, problem)
    assert r.success_strict and not r.collision_world
    problem.allowed_contacts = [fabrics.AllowedContact(0, ["panda_nohand"])]
    with pytest.raises(fabrics.Error, match="panda_nohand"):
        fabrics.evaluate_problem(model, problem)
    o = fabrics.Obstacle.sphere(0.05, [0.5, 0.0, 0.5])
    o.allow_contact(6)
    assert o.allows_contact(6) and not o.allows_contact(5) and o.allowed_contact == 1 << 7
