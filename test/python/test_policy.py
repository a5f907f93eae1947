"""A policy exported by the example trainer, evaluated from Python: the observation, the actions and
the metrics equal fabrics-eval's C++ path bit for bit."""
import json
import math
import subprocess

import numpy as np
import pytest

import fabrics
from conftest import tool

FIELDS = ("success_keypoint", "success_strict", "collision_world", "collision_self", "duration", "path_length", "peak_jerk",
          "final_position_error", "final_angle_error", "final_keypoint_error")


@pytest.fixture(scope="session")
def policy_path(work, wall_problems):
    """A tiny training run of the example trainer (as tools.trainer_cli) writes a policy export."""
    cfg = work / "cfg.json"
    cfg.write_text(json.dumps({
        "mix": {"wall": 1.0}, "pool_size": 4, "envs": 2, "threads": 2, "total_steps": 32, "eval_limit": 2, "eval_every": 1,
        "checkpoint_every": 1, "mlp_hidden": [16], "ppo": {"horizon": 8, "epochs": 1, "minibatch_size": 16},
        "env": {"bps": {"resolution": 4}, "explore": {"resolution": 4}, "episode_time": 3.0}}))
    run = work / "run"
    subprocess.run([tool("FABRICS_TRAINER"), "--config", str(cfg), "--out", str(run), "--eval-problems", str(wall_problems), "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    return run / "policy.safetensors"


def same(result, ref):
    for key in FIELDS:
        assert getattr(result, key) == ref[key], f"{result.name} {key}: {getattr(result, key)} != {ref[key]}"


def test_policy_rollout_from_python_equals_cpp(reference, policy_path, wall_problems):
    ref = reference("policy", policy_path, wall_problems)["ideal"]
    model = fabrics.robots.panda()
    policy = fabrics.Policy(model, str(policy_path))
    assert policy.robot == "panda" and policy.network == "mlp"
    problems = fabrics.load_problem_set(str(wall_problems)).problems
    env = policy.make_env(dynamics=False)
    for problem, r in zip(problems, ref):
        # The loop of trainer::rollout_policy, written in Python.
        obs = env.reset_to(problem)
        assert obs.dtype == np.float32 and obs.shape == (policy.obs_dim,)
        steps = 0
        while True:
            action = policy.act(obs)
            assert action.shape == (policy.act_dim,)
            obs, reward, terminated, truncated = env.step(action)
            steps += 1
            assert math.isfinite(reward)
            if terminated or truncated or env.result().success_strict:
                break
        assert steps <= env.max_actions
        same(env.result(), r)
        same(fabrics.rollout_policy(env, policy, problem), r)
    for res, r in zip(fabrics.evaluate_policy(policy, problems, jobs=2, dynamics=False), ref):
        same(res, r)


def test_policy_errors(policy_path):
    with pytest.raises(fabrics.Error, match="trained for panda, not ur5e"):
        fabrics.Policy(fabrics.robots.ur5e(), str(policy_path))
    with pytest.raises(fabrics.Error, match="nope.safetensors"):
        fabrics.Policy(fabrics.robots.panda(), str(policy_path.parent / "nope.safetensors"))
    policy = fabrics.Policy(fabrics.robots.panda(), str(policy_path))
    with pytest.raises(ValueError, match=rf"Policy.act: observation: expected shape \({policy.obs_dim},\), got \(3,\)"):
        policy.act(np.zeros(3))
    env = policy.make_env()
    with pytest.raises(fabrics.Error, match="call reset"):
        env.step(np.zeros(env.act_dim))
