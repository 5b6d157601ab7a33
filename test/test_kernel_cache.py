"""The package's numba kernel cache (strainbeam_ros/beam/_kernel_cache.py,
docs/performance.md "Start-up"): machine code made in one copy of the
package is used by another copy (new paths, new mtimes: what pip and colcon
do), read from a read-only package directory, invalidated per source file
by a changed source, with misses compiled into the user cache and nothing
written into the package.

Each check runs in a fresh interpreter on a copy of the package.  "Read-only"
is the copy made ``chmod -R a-w`` AND an audit hook in the child that
refuses (and records) every write, directory creation, rename or removal
under it, so the check holds when the tests run as root (whom the mode bits
do not stop).  Compilations are counted with numba's event API
(``numba:compile``, every dispatcher, not only the package's)."""

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, child_env

CHILD = r"""
import json, os, sys
RO = os.environ.get("TEST_READ_ONLY", "")
attempts = []

def _under(p):
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    return RO and isinstance(p, str) and os.path.abspath(p).startswith(RO)

def _hook(event, args):
    if not RO:
        return
    bad = False
    if event == "open":
        path, mode, flags = (tuple(args) + (None, None))[:3]
        writes = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
            isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT))
        bad = bool(writes) and _under(path)
    elif event in ("os.mkdir", "os.remove", "os.rmdir", "os.chmod", "os.utime"):
        bad = _under(args[0])
    elif event == "os.rename":
        bad = _under(args[0]) or _under(args[1])
    if bad:
        attempts.append(f"{event} {args[0]!r}")
        raise PermissionError(13, "read-only package (test)", str(args[0]))

sys.addaudithook(_hook)

from numba.core import event as ev
compiled = []

class Count(ev.Listener):
    def on_start(self, e):
        compiled.append(getattr(e.data["dispatcher"], "__qualname__", "?"))
    def on_end(self, e):
        pass

ev.register("numba:compile", Count())
import strainbeam_ros
from strainbeam_ros.beam import _kernel_cache as kc
what = sys.argv[1]
if what == "probes":
    from strainbeam_ros.beam._probe_a import probe_a
    from strainbeam_ros.beam._probe_b import probe_b
    assert probe_a(1.0) == 3.0 and probe_b(2.0) == 1.0
elif what == "caller":
    from strainbeam_ros.beam._probe_c import probe_c
    value = probe_c(1.0)
elif what == "wing":
    from strainbeam_ros.node.params import defaults
    from strainbeam_ros.node.sim import WingSim
    from strainbeam_ros.resources import find_config
    preloaded = kc.preload()           # as wing_node does before its first tick
    for extra in ({}, {"model_file": str(find_config("hale_wing_flight.yaml")),
                       "start_static": True, "rate_hz": 1000.0, "dt": 0.001}):
        sim = WingSim.from_params({**defaults(), **extra})
        for _ in range(3):
            out = sim.tick()
        assert sim.solver_error == "", sim.solver_error
print("RESULT " + json.dumps({"file": strainbeam_ros.__file__, "compiled": compiled,
                              "preloaded": locals().get("preloaded"),
                              "attempts": attempts, "stats": kc.stats(),
                              "value": locals().get("value")}))
"""

PROBE = '''"""A test kernel."""
from ._exp_kernels import _jit


@_jit
def {name}(x):
    return {body}
'''


CALLER = '''"""A test kernel calling a kernel of another file."""
from ._exp_kernels import _jit
from ._probe_a import probe_a


@_jit
def probe_c(x):
    return probe_a(x) + 10.0
'''


def run_child(root: Path, what: str, user: Path, read_only: bool, timeout=900):
    env = child_env(with_repo=False)
    env["PYTHONPATH"] = os.pathsep.join([str(root)] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["NUMBA_CACHE_DIR"] = str(user)
    env["STRAINBEAM_ROS_SHARE"] = str(REPO)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.pop("TEST_READ_ONLY", None)
    if read_only:
        env["TEST_READ_ONLY"] = str(root / "strainbeam_ros")
    r = subprocess.run([sys.executable, "-c", CHILD, what], capture_output=True, text=True,
                       env=env, cwd=str(user.parent), timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")][-1]
    res = json.loads(line[len("RESULT "):])
    assert res["file"] == str(root / "strainbeam_ros" / "__init__.py")
    return res


def copy_package(dest: Path, with_cache: bool, src: Path = REPO) -> Path:
    """strainbeam_ros/ into dest/ with new mtimes (shutil.copy: contents
    only, as pip and colcon copy), optionally with src's kernel cache."""
    skip = ["__pycache__", "*.pyc"] + ([] if with_cache else ["_numba_cache"])
    shutil.copytree(src / "strainbeam_ros", dest / "strainbeam_ros",
                    ignore=shutil.ignore_patterns(*skip), copy_function=shutil.copy)
    return dest


def snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*"))}


def files(d: Path) -> list:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file()) if d.exists() \
        else []


def make_read_only(root: Path):
    for p in [root, *root.rglob("*")]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def make_writable(root: Path):
    for p in [root, *root.rglob("*")]:
        p.chmod(p.stat().st_mode | stat.S_IWUSR)


@pytest.fixture
def probed(tmp_path):
    """A copy of the package with two probe kernels, their machine code
    compiled into its own kernel cache; yields (copy root, tmp_path)."""
    a = copy_package(tmp_path / "a", with_cache=False)
    beam = a / "strainbeam_ros" / "beam"
    (beam / "_probe_a.py").write_text(PROBE.format(name="probe_a", body="2.0 * x + 1.0"))
    (beam / "_probe_b.py").write_text(PROBE.format(name="probe_b", body="x - 1.0"))
    res = run_child(a, "probes", tmp_path / "user_a", read_only=False)
    assert sorted(res["compiled"]) == ["probe_a", "probe_b"]
    assert res["stats"]["saved_package"] == 2 and res["stats"]["saved_user"] == 0
    cached = files(beam / "_numba_cache")
    assert any(f.startswith("beam/_probe_a.probe_a-") and f.endswith(".nbi") for f in cached)
    assert files(tmp_path / "user_a") == []
    yield a, tmp_path
    for d in tmp_path.iterdir():
        make_writable(d)


def test_a_copied_cache_is_read_from_a_read_only_package(probed):
    """Another copy (other path, other mtimes), read-only: both kernels
    load from its package cache; nothing compiled, nothing written
    anywhere."""
    a, tmp = probed
    b = copy_package(tmp / "b", with_cache=True, src=a)
    pkg = b / "strainbeam_ros"
    for p in pkg.rglob("*.py"):
        os.utime(p, (1e9, 1e9))              # the stamp is the content, not the mtime
    make_read_only(b)
    before = snapshot(pkg)
    res = run_child(b, "probes", tmp / "user_b", read_only=True)
    assert res["compiled"] == [] and res["attempts"] == []
    assert res["stats"]["package"] == 2 and res["stats"]["user"] == 0
    assert snapshot(pkg) == before
    assert files(tmp / "user_b") == []


def test_a_changed_source_invalidates_its_own_entries_only(probed):
    """probe_a's file changed (a comment: same lines, new content): its
    kernel is compiled again, into the user cache (the package is
    read-only), probe_b still loads from the package cache; the next run
    loads probe_a from the user cache and writes nothing."""
    a, tmp = probed
    b = copy_package(tmp / "b", with_cache=True, src=a)
    src = b / "strainbeam_ros" / "beam" / "_probe_a.py"
    src.write_text(src.read_text() + "# changed\n")
    make_read_only(b)
    before = snapshot(b / "strainbeam_ros")
    user = tmp / "user_b"
    res = run_child(b, "probes", user, read_only=True)
    # (the save tried the package first: refused, so the user cache)
    assert res["compiled"] == ["probe_a"]
    assert res["stats"]["package"] == 1 and res["stats"]["saved_user"] == 1
    assert snapshot(b / "strainbeam_ros") == before
    assert any("_probe_a.probe_a-" in f for f in files(user))
    res = run_child(b, "probes", user, read_only=True)
    assert res["compiled"] == [] and res["attempts"] == []
    assert res["stats"]["user"] == 1 and res["stats"]["package"] == 1
    assert snapshot(b / "strainbeam_ros") == before


def test_precompiled_read_only_copy_ticks_without_compiling(tmp_path):
    """python -m strainbeam_ros.node.precompile (the node's parts) into a
    copy, made read-only: a fresh process that preloads the kernels (as
    wing_node does), then builds the node's core on the default wing and on
    the flying wing (static start, Peters inflow) and ticks each, compiles
    nothing, loads nothing after the preload and writes nothing."""
    c = copy_package(tmp_path / "c", with_cache=True)     # the checkout's cache: faster
    env = child_env(with_repo=False)
    env["PYTHONPATH"] = os.pathsep.join([str(c)] + [
        p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "user_pre")
    env["STRAINBEAM_ROS_SHARE"] = str(REPO)
    r = subprocess.run([sys.executable, "-m", "strainbeam_ros.node.precompile",
                        "--parts", "wing,flying_wing", "--no-cli"], capture_output=True,
                       text=True, env=env, cwd=str(tmp_path), timeout=1800)
    assert r.returncode == 0, r.stdout + r.stderr
    assert files(tmp_path / "user_pre") == []        # all in the (writable) package
    try:
        make_read_only(c)
        before = snapshot(c / "strainbeam_ros")
        res = run_child(c, "wing", tmp_path / "user", read_only=True)
        assert res["compiled"] == [] and res["attempts"] == []
        assert res["stats"]["package"] > 0 and res["stats"]["user"] == 0
        # the preload had loaded every kernel the cores and their ticks called
        assert res["preloaded"] == res["stats"]["package"]
        assert snapshot(c / "strainbeam_ros") == before
        assert files(tmp_path / "user") == []
    finally:
        make_writable(c)


def test_a_changed_callee_in_another_file_invalidates_its_callers(tmp_path):
    """numba compiles probe_a (its own file) into probe_c's machine code: a
    change of probe_a's body must reach probe_c (stamped by its import
    closure, _kernel_cache.source_stamp), not run the cached old callee."""
    a = copy_package(tmp_path / "a", with_cache=False)
    beam = a / "strainbeam_ros" / "beam"
    (beam / "_probe_a.py").write_text(PROBE.format(name="probe_a", body="2.0 * x + 1.0"))
    (beam / "_probe_c.py").write_text(CALLER)
    res = run_child(a, "caller", tmp_path / "user", read_only=False)
    assert res["value"] == 13.0 and "probe_c" in res["compiled"]
    (beam / "_probe_a.py").write_text(PROBE.format(name="probe_a", body="3.0 * x + 1.0"))
    res = run_child(a, "caller", tmp_path / "user", read_only=False)
    assert res["value"] == 14.0, "probe_c ran the cached code of the old probe_a"
    assert "probe_c" in res["compiled"]
    res = run_child(a, "caller", tmp_path / "user", read_only=False)
    assert res["value"] == 14.0 and res["compiled"] == []
