"""pip install --no-build-isolation .  -- builds the Python module `fabrics` with CMake (README "Python").

Debian's setuptools drives CMake: the module target (tools/python) is configured and built in
build/python-setuptools/cmake (Release, tests, benchmarks, examples and tools off), then copied into
the wheel. FABRICS_BUILD_DIR=<an already configured build folder> builds the module there instead
(incremental; the project's tests use it). FABRICS_BUILD_JOBS sets the parallel jobs (default 2).
"""
import glob
import os
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))
WORK = os.path.join(ROOT, "build", "python-setuptools")


def version():
    with open(os.path.join(ROOT, "CMakeLists.txt")) as f:
        return re.search(r"project\(fabrics VERSION ([0-9.]+)", f.read()).group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        jobs = os.environ.get("FABRICS_BUILD_JOBS", "2")
        build_dir = os.environ.get("FABRICS_BUILD_DIR")
        if build_dir:
            build_dir = os.path.abspath(build_dir)
            if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
                raise RuntimeError(f"FABRICS_BUILD_DIR={build_dir} is not a configured CMake build folder")
        else:
            build_dir = os.path.join(WORK, "cmake")
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build_dir, "-DCMAKE_BUILD_TYPE=Release",
                                   "-DFABRICS_BUILD_TESTS=OFF", "-DFABRICS_BUILD_BENCH=OFF", "-DFABRICS_BUILD_EXAMPLES=OFF",
                                   "-DFABRICS_BUILD_TOOLS=OFF", "-DFABRICS_BUILD_PYTHON=ON",
                                   f"-DPython_EXECUTABLE={sys.executable}"])
        subprocess.check_call(["cmake", "--build", build_dir, "--target", "fabrics_python", "-j", jobs])
        suffix = self.get_ext_filename(ext.name)[len(ext.name):]
        built = glob.glob(os.path.join(build_dir, "python", "fabrics*" + suffix))
        if len(built) != 1:
            found = glob.glob(os.path.join(build_dir, "python", "fabrics*"))
            raise RuntimeError(f"no module fabrics{suffix} for this Python ({sys.executable}) in {build_dir}/python "
                               f"(found {found}): that build was configured for another interpreter")
        target = self.get_ext_fullpath(ext.name)
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(built[0], target)


os.makedirs(WORK, exist_ok=True)
setup(
    name="fabrics",
    version=version(),
    description="Geometric fabrics for manipulators: a stable, limit-respecting reactive controller, from NumPy",
    license="see the repository",
    python_requires=">=3.8",
    install_requires=[],  # NumPy is Debian's python3-numpy (no package index is assumed)
    ext_modules=[Extension("fabrics", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": os.path.join(WORK, "build")}, "egg_info": {"egg_base": WORK}},
    zip_safe=False,
)
