"""Fixtures of the Python bindings' tests (run by ctest: test/CMakeLists.txt sets the environment).

FABRICS_PY_REFERENCE: the C++ reference program (test/python/reference.cpp);
FABRICS_SCENES, FABRICS_TRAINER: the fabrics-scenes tool and the example trainer;
PYTHONPATH: the folder holding the built module.
"""
import importlib.util
import json
import os
import subprocess

import pytest


def tool(name):
    path = os.environ.get(name)
    if not path or not os.path.exists(path):
        pytest.fail(f"{name} is not set to an existing program (run these tests through ctest)")
    return path


def example(name):
    """examples/python/<name>.py as a module."""
    path = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python", name + ".py")
    spec = importlib.util.spec_from_file_location("example_" + name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fabrics_py")


@pytest.fixture(scope="session")
def reference(work):
    """reference(*args) runs the C++ reference program and returns its JSON output."""
    exe = tool("FABRICS_PY_REFERENCE")

    def run(*args):
        out = work / ("ref_" + "_".join(os.path.basename(str(a)) for a in args) + ".json")
        subprocess.run([exe, *map(str, args), str(out)], check=True)
        with open(out) as f:
            return json.load(f)

    return run


@pytest.fixture(scope="session")
def wall_problems(work):
    """Two procedural wall problems for the Panda (fabrics-scenes, seed 5)."""
    path = work / "wall.json"
    subprocess.run([tool("FABRICS_SCENES"), "--family", "wall", "--count", "2", "--seed", "5", "--out", str(path)], check=True,
                   stdout=subprocess.DEVNULL)
    return path
