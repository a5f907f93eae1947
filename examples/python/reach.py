#!/usr/bin/env python3
"""The reach example from Python (examples/reach.cpp's scene): the Panda goes from its ready pose to a
goal behind a box, under the geometric fabric at 60 Hz with ideal tracking. Prints time to goal, the
final position and orientation error, the minimum clearance, colliding states and the step time as
seen from Python, then a plain-text plot of the hand's height and its distance to the goal.

    PYTHONPATH=build/release/python python3 examples/python/reach.py    # or after cmake --install / pip install .
"""
import math
import sys
import time

import numpy as np

try:
    import fabrics
except ImportError:
    sys.exit("reach.py: no module 'fabrics': build it (cmake --workflow --preset release) and set "
             "PYTHONPATH=build/release/python, or install it (README 'Python')")

DT = 1.0 / 60.0


def scene():
    """The scene: a 4 cm thick, 30 cm wide, 30 cm tall box on the floor between the hand and a goal on
    its far side. Returns (world, goal pose); the tests reproduce examples/reach.cpp with it bit for bit."""
    world = fabrics.World()
    box = np.eye(4)
    box[:3, 3] = [0.45, 0.0, 0.15]
    world.add(fabrics.Obstacle.box([0.04, 0.3, 0.3], box))
    goal = np.eye(4)
    c, s = math.cos(math.pi), math.sin(math.pi)  # pi about x, as Eigen::AngleAxisd builds it: the hand pointing down
    goal[:3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    goal[:3, 3] = [0.62, 0.0, 0.35]
    return world, goal


def main():
    panda = fabrics.robots.panda()
    world, goal = scene()
    fabric = fabrics.FabricController(panda)
    fabric.set_world(world)
    fabric.set_goal(goal, "panda_hand")
    checker = fabrics.CollisionChecker(panda)
    kin = fabrics.Kinematics(panda)

    state = fabrics.FabricState(panda.q_neutral)
    step_us, heights, distances = [], [], []
    min_clearance, t_goal, collisions = math.inf, None, 0
    for k in range(20 * 60):
        t0 = time.perf_counter()
        state = fabric.step(state, DT)
        step_us.append((time.perf_counter() - t0) * 1e6)
        kin.update(state.q)
        collisions += bool(checker.check(kin, world))
        min_clearance = min(min_clearance, fabric.diagnostics.components.min_clearance)
        X = kin.frame_pose("panda_hand")
        pos_err = np.linalg.norm(X[:3, 3] - goal[:3, 3])
        cos = (np.trace(X[:3, :3].T @ goal[:3, :3]) - 1) / 2
        rot_err = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
        heights.append(X[2, 3])
        distances.append(pos_err)
        if t_goal is None and pos_err < 0.01 and rot_err < 15:
            t_goal = (k + 1) * DT

    step_us.sort()
    print(f"reach.py: time to goal (1 cm, 15 deg) {'not reached' if t_goal is None else f'{t_goal:.2f} s'}")
    print(f"reach.py: final position error {distances[-1]:.4f} m, orientation error {rot_err:.2f} deg")
    print(f"reach.py: minimum clearance {min_clearance:.4f} m, colliding states {collisions}")
    print(f"reach.py: step time from Python: median {step_us[len(step_us) // 2]:.1f} us, "
          f"p99 {step_us[len(step_us) * 99 // 100]:.1f} us ({len(step_us)} steps)")
    print("reach.py: hand height (#) and distance to the goal (o) over the first 6 s, 0 to 0.8 m:")
    for row in range(8, -1, -1):
        line = "".join("#" if round(heights[k] * 10) == row else "o" if round(distances[k] * 10) == row else " "
                       for k in range(0, 360, 6))
        print(f"  {row / 10:.1f} m |{line}")
    return 0 if collisions == 0 and t_goal is not None else 2


if __name__ == "__main__":
    sys.exit(main())
