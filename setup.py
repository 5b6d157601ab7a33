"""ament_python packaging of strainbeam_ros.

Works three ways:
* ``colcon build`` (ROS 2): console scripts land in
  ``install/strainbeam_ros/lib/strainbeam_ros`` (setup.cfg), where
  ``ros2 run strainbeam_ros wing_node`` looks; config and launch files in
  ``install/strainbeam_ros/share/strainbeam_ros``.
* ``pip install .``: data files under ``<sys.prefix>/share/strainbeam_ros``.
* ``pip install -e .``: the files are found in the source checkout.
:mod:`strainbeam_ros.resources` finds the packaged files in all three cases.

The build compiles the numba kernels ahead of time (``build_py`` below runs
``python -m strainbeam_ros.node.precompile`` on the built copy), so wheels
and colcon installs ship their machine code in
``strainbeam_ros/beam/_numba_cache`` and the first run compiles nothing
(docs/performance.md, "Start-up").  ``STRAINBEAM_PRECOMPILE=0`` skips it.
"""

import os
import shutil
import subprocess
import sys
from glob import glob

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

PACKAGE = "strainbeam_ros"
HERE = os.path.dirname(os.path.abspath(__file__))


def _runtime_env(build_lib: str) -> dict:
    """The environment of the precompile run: the built copy first on the
    path, the checkout's config/ as the share folder, and without pip's
    isolated build environment (it hides the interpreter's site-packages,
    where numba is: the cache must match the numba the package runs with)."""
    env = dict(os.environ)
    given = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    path = [p for p in given if "pip-build-env-" not in p]
    if len(path) < len(given):
        env.pop("PYTHONNOUSERSITE", None)      # pip's too
    env["PYTHONPATH"] = os.pathsep.join([os.path.abspath(build_lib)] + path)
    env["STRAINBEAM_ROS_SHARE"] = HERE
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


class BuildWithKernels(build_py):
    """build_py, then the kernels compiled into the built package (not for
    editable installs: those use the checkout, scripts/venv.sh precompiles
    it).  A failed precompile warns and leaves the kernels to be compiled at
    first use."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False) or os.environ.get("STRAINBEAM_PRECOMPILE") == "0":
            return
        # seed from the checkout's own cache when it has one (entries are
        # stamped by content: those of changed sources are ignored, and
        # whatever is missing compiles below); a fresh clone compiles all
        seed = os.path.join(HERE, PACKAGE, "beam", "_numba_cache")
        dest = os.path.join(self.build_lib, PACKAGE, "beam", "_numba_cache")
        if os.path.isdir(seed) and not os.path.exists(dest):
            shutil.copytree(seed, dest)
        cmd = [sys.executable, "-m", PACKAGE + ".node.precompile"]
        print("precompiling the numba kernels:", " ".join(cmd), flush=True)
        r = subprocess.run(cmd, cwd=self.build_lib, env=_runtime_env(self.build_lib))
        if r.returncode != 0:
            print(f"warning: the numba precompile failed (exit {r.returncode}): the kernels "
                  "will be compiled at first use; run 'python -m strainbeam_ros.node.precompile' "
                  "after installing", file=sys.stderr, flush=True)


setup(
    name=PACKAGE,
    version="0.1.0",
    description="Strain-based geometrically nonlinear beams (Su & Cesnik 2011) "
                "and a real-time ROS 2 wing node",
    packages=find_packages(include=[PACKAGE, PACKAGE + ".*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml", "LICENSE"]),
        ("share/" + PACKAGE + "/config", sorted(glob("config/*.yaml") + glob("config/*.csv"))),
        ("share/" + PACKAGE + "/launch", sorted(glob("launch/*.py"))),
    ],
    python_requires=">=3.10",
    install_requires=["numpy", "scipy", "numba>=0.58", "PyYAML"],
    extras_require={
        "rerun": ["rerun-sdk==0.41.*", "pyarrow"],
        # strainbeam campaign / envelope (docs/campaigns.md)
        "campaign": ["dask[distributed]", "pyarrow", "matplotlib", "bokeh>=3.1"],
        "test": ["pytest"],
    },
    zip_safe=False,
    cmdclass={"build_py": BuildWithKernels},
    maintainer="Strainbeamros maintainers",
    maintainer_email="maintainers@users.noreply.strainbeamros.example",
    license="Apache-2.0",
    license_files=["LICENSE"],
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "strainbeam = strainbeam_ros.cli:main",
            "wing_node = strainbeam_ros.node.wing_node:main",
            "load_player = strainbeam_ros.node.load_player:main",
            "motion_player = strainbeam_ros.node.motion_player:main",
        ],
    },
)
