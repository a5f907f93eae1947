#!/usr/bin/env python3
"""The binding's overhead per call: a 60 Hz control loop driven from Python (state = fabric.step(state,
dt): the state goes in, a new state comes out) against the same steps in one C++ loop
(fabric.rollout, same controller, same start: the same states bit for bit), on the reach example's
scene. Overhead per step = (Python loop - C++ loop) / steps. Medians over rounds, alternating.

    PYTHONPATH=build/release/python python3 bench/bench_python.py [--rounds 15] [--steps 600]
"""
import argparse
import os
import statistics
import sys
import time

import numpy as np

import fabrics

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "examples", "python"))
from reach import scene  # noqa: E402  (examples/python/reach.py's scene)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--steps", type=int, default=600)
    a = ap.parse_args()
    panda = fabrics.robots.panda()
    world, goal = scene()
    dt = 1.0 / 60.0
    start = fabrics.FabricState(panda.q_neutral)

    def controller():
        f = fabrics.FabricController(panda)
        f.set_world(world)
        f.set_goal(goal, "panda_hand")
        return f

    py_loop, cpp_loop, calls = [], [], []
    for _ in range(a.rounds):
        f = controller()
        s = start.copy()
        t0 = time.perf_counter()
        for _ in range(a.steps):
            s = f.step(s, dt)
        py_loop.append((time.perf_counter() - t0) / a.steps)
        last_py = s.q.copy()
        f = controller()
        t0 = time.perf_counter()
        final, _, _ = f.rollout(start, dt, a.steps)
        cpp_loop.append((time.perf_counter() - t0) / a.steps)
        assert final.q.tolist() == last_py.tolist(), "the two loops must compute the same states"
        # A call that does no fabric work: the bare round trip of a state through the binding.
        t0 = time.perf_counter()
        for _ in range(a.steps):
            s.q
            s.qd
        calls.append((time.perf_counter() - t0) / a.steps / 2)
    py, cpp = statistics.median(py_loop), statistics.median(cpp_loop)
    print(f"bench_python: module {fabrics.__file__}, built for {fabrics.build_info()['isa']}, Python {sys.version.split()[0]}")
    print(f"bench_python: {a.rounds} rounds of {a.steps} steps (reach scene, 60 Hz), medians:")
    print(f"  step from Python (state in, new state out)  {py * 1e6:8.2f} us")
    print(f"  the same steps in one C++ loop (rollout)     {cpp * 1e6:8.2f} us")
    print(f"  binding overhead per step                    {(py - cpp) * 1e6:8.2f} us")
    print(f"  one state-array view (state.q)               {statistics.median(calls) * 1e6:8.2f} us")


if __name__ == "__main__":
    main()
