"""``colcon build`` of this package (colcon from PyPI) and the built
``install/strainbeam_ros/lib/strainbeam_ros/wing_node``, which is what
``ros2 run strainbeam_ros wing_node`` starts.  The node must find the
default wing in ``install/strainbeam_ros/share/strainbeam_ros/config``.
Both builds here (colcon, pip) put the numba kernels' machine code into the
package (setup.py's build_py runs the precompile, seeded from the
checkout's cache; docs/performance.md "Start-up"): the installed copy ships
it and its first run compiles nothing."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest
from geometry_msgs.msg import PoseArray

from conftest import REPO, child_env, wait_first

PACKAGE_FILES = ["package.xml", "setup.py", "setup.cfg", "LICENSE", "resource",
                 "strainbeam_ros", "config", "launch"]


def copy_package(dest: Path) -> Path:
    """The files a build needs (no tests, no build leftovers)."""
    dest.mkdir(parents=True)
    # with the checkout's kernel cache, as a developer's workspace has it:
    # the build seeds its copy from it and compiles only what is missing
    # (test_kernel_cache.py covers copies without one; scripts/venv.sh
    # compiles a fresh clone's from nothing)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", "*.rrd")
    for name in PACKAGE_FILES:
        p = REPO / name
        if p.is_dir():
            shutil.copytree(p, dest / name, ignore=ignore)
        else:
            shutil.copy2(p, dest / name)
    return dest


@pytest.fixture(scope="module")
def colcon_ws(tmp_path_factory):
    if shutil.which("colcon") is None:
        pytest.fail("colcon is not installed (pip install -r requirements.txt)")
    ws = tmp_path_factory.mktemp("colcon_ws")
    copy_package(ws / "src" / "strainbeam_ros")
    env = child_env(with_repo=False)
    env["COLCON_LOG_PATH"] = str(ws / "log")
    r = subprocess.run(["colcon", "build", "--base-paths", "src", "--build-base", "build",
                        "--install-base", "install", "--event-handlers", "console_cohesion+"],
                       cwd=ws, env=env, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stdout + r.stderr
    return ws


def test_colcon_install_layout(colcon_ws):
    inst = colcon_ws / "install" / "strainbeam_ros"
    for exe in ("wing_node", "load_player", "strainbeam"):
        assert (inst / "lib" / "strainbeam_ros" / exe).is_file(), exe
    share = inst / "share" / "strainbeam_ros"
    assert (share / "package.xml").is_file()
    assert (share / "config" / "hale_wing.yaml").is_file()
    assert (share / "config" / "wing_node.yaml").is_file()
    assert (share / "launch" / "wing.launch.py").is_file()
    # the one-node aircraft: its launch file, its model and the launch helper
    assert (share / "launch" / "aircraft.launch.py").is_file()
    assert (share / "config" / "hale_aircraft.yaml").is_file()
    assert list(inst.glob("lib/python*/site-packages/strainbeam_ros/node/launch_args.py"))
    assert (inst / "share" / "ament_index" / "resource_index" / "packages"
            / "strainbeam_ros").is_file()


def test_built_wing_node_runs_with_default_model(probe, start_node, colcon_ws):
    exe = colcon_ws / "install" / "strainbeam_ros" / "lib" / "strainbeam_ros" / "wing_node"
    setup = colcon_ws / "install" / "setup.sh"
    env = child_env(with_repo=False)
    env.pop("STRAINBEAM_ROS_SHARE", None)
    node = start_node(cmd=["bash", "-c", f'. "{setup}" && exec "$0" "$@"', str(exe)], env=env)
    poses = probe.collect("poses", PoseArray)
    # the build compiled the kernels into the install (a few seconds to the
    # first tick); the timeout leaves room for a loaded machine
    wait_first(probe, poses, node, timeout=300, what="poses from the colcon-built wing_node")
    n_nodes = len(poses[-1][1].poses)
    assert n_nodes > 2
    assert node.stop() == 0, node.log()
    log = node.log()
    share_cfg = colcon_ws / "install" / "strainbeam_ros" / "share" / "strainbeam_ros" / "config"
    assert str(share_cfg / "hale_wing.yaml") in log, log
    # the kernels came from the cache the build shipped, none compiled
    assert re.search(r"numba kernels: [1-9]\d* loaded from the package cache, 0 from the user "
                     r"cache, 0 compiled", log), log
    # the built node runs the installed copy of the package, not the checkout
    r = subprocess.run(["bash", "-c", f'. "{setup}" && python3 -c '
                        '"import strainbeam_ros, sys; print(strainbeam_ros.__file__)"'],
                       env=env, capture_output=True, text=True, timeout=60, cwd=colcon_ws)
    assert str(colcon_ws / "install") in r.stdout, r.stdout + r.stderr
    assert Path(r.stdout.strip()).is_file()


def test_pip_install_finds_share_config(tmp_path):
    """``pip install .`` (here into a --prefix) puts config/ under
    <prefix>/share/strainbeam_ros; resources.default_model() finds it there
    when the package runs from that prefix."""
    import sys
    prefix = tmp_path / "prefix"
    src = copy_package(tmp_path / "src")
    # -I: without it pip uninstalls the package from the running environment
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-I",
                        "--disable-pip-version-check", "-q", "--prefix", str(prefix), str(src)],
                       capture_output=True, text=True, env=child_env(with_repo=False),
                       timeout=1800, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    site = next(prefix.glob("lib/python3*/site-packages"))
    # the wheel's build compiled the kernels into it (setup.py build_py)
    cache = site / "strainbeam_ros" / "beam" / "_numba_cache"
    assert list(cache.glob("beam/*.nbi")) and list(cache.glob("aero/*.nbi")), r.stdout
    env = child_env(with_repo=False)
    env["PYTHONPATH"] = str(site)
    r = subprocess.run([sys.executable, "-c",
                        "import strainbeam_ros, strainbeam_ros.resources as r; "
                        "print(strainbeam_ros.__file__); print(r.default_model())"],
                       capture_output=True, text=True, env=env, timeout=60, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    mod, model = r.stdout.split()
    assert mod.startswith(str(site))
    assert model == str(prefix / "share" / "strainbeam_ros" / "config" / "hale_wing.yaml")
