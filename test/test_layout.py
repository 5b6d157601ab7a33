"""Import boundaries between the layers of the package.

The solver (``strainbeam_ros.beam``) is numpy/scipy (and numba for its
compiled kernels) only; the file formats
(``formats``) add PyYAML; the viewer geometry (``viz.geometry``) and the
simulation core the node drives are plain Python too.  Only the ROS
adapter (``node.wing_node``, ``node.messages``, the ROS half of
``node.load_player``) imports rclpy and only the rerun mirror imports
rerun.  Two checks: the static one reads every module's imports (what a
layer may name), the dynamic one imports a layer in a fresh interpreter
and lists what landed in ``sys.modules`` (what it really pulls in,
including through lazy paths taken at import time).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, child_env

PKG = REPO / "strainbeam_ros"

#: for each layer, the sibling layers (subpackages or top-level modules of
#: strainbeam_ros) its modules may import; the layer itself is always allowed
#: (the aerodynamics sit above the beam: they chain their node loads
#: through the beam's kinematics; the beam reaches the AeroModel only
#: through the model's aero spec, never by import)
ALLOWED = {
    "beam": {"errors"},
    "aero": {"errors", "beam"},
    "formats": {"errors", "beam", "aero"},
    "viz": {"errors", "beam"},
    "node": {"errors", "beam", "aero", "formats", "viz", "resources"},
    "cli": {"errors", "beam", "aero", "formats", "resources", "campaign", "__version__"},
    "campaign": {"errors", "beam", "aero", "formats"},
}
#: third-party packages a layer must never import, at any depth
FORBIDDEN = {
    "beam": {"rclpy", "rerun", "yaml"},
    "aero": {"rclpy", "rerun", "yaml"},
    "formats": {"rclpy", "rerun"},
    "viz": {"rclpy"},
    "cli": {"rclpy", "rerun"},
    "campaign": {"rclpy", "rerun"},
}


def _imports(path: Path):
    """(package-relative target, top-level third-party name) of every import
    in the file, resolved against the file's own package."""
    tree = ast.parse(path.read_text(), str(path))
    rel_pkg = path.relative_to(PKG).parts[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                out.append(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(rel_pkg[:len(rel_pkg) - (node.level - 1)])
                mod = ".".join(["strainbeam_ros"] + base + ([node.module] if node.module else []))
                if node.module is None:
                    out += [f"{mod}.{a.name}" for a in node.names]
                else:
                    out.append(mod)
            else:
                out.append(node.module)
    return out


def _layer_files(layer):
    return sorted((PKG / layer).rglob("*.py"))


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_layer_imports_only_lower_layers(layer):
    bad = []
    for f in _layer_files(layer):
        for name in _imports(f):
            parts = name.split(".")
            if parts[0] == "strainbeam_ros":
                if len(parts) < 2 or parts[1] in ("__init__",):
                    continue
                target = parts[1]
                if target != layer and target not in ALLOWED[layer]:
                    bad.append(f"{f.relative_to(REPO)} imports {name}")
            elif parts[0] in FORBIDDEN.get(layer, ()):
                bad.append(f"{f.relative_to(REPO)} imports {name}")
    assert not bad, "layer boundary crossed:\n" + "\n".join(bad)


def test_every_module_is_in_a_layer():
    """New modules go into a layer; the top level keeps only the entry
    points and what every layer shares."""
    top = sorted(p.name for p in PKG.glob("*.py"))
    assert top == ["__init__.py", "__main__.py", "errors.py", "resources.py"]
    assert sorted(p.name for p in PKG.iterdir() if p.is_dir() and p.name != "__pycache__") == \
        ["aero", "beam", "campaign", "cli", "formats", "node", "viz"]


def _loaded_after_import(modules):
    code = ("import json, sys\n"
            + "".join(f"import {m}\n" for m in modules)
            + "print(json.dumps(sorted(sys.modules)))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=child_env(), timeout=120)
    assert r.returncode == 0, r.stderr
    return set(json.loads(r.stdout.strip().splitlines()[-1]))


def _modules_of(layer):
    return [f"strainbeam_ros.{layer}.{p.stem}" for p in _layer_files(layer)
            if p.stem != "__init__"]


#: third-party dependencies whose own imports are theirs, not the layer's:
#: numba reads an optional .numba_config.yaml and so imports PyYAML when
#: it is installed (the solver itself reads no file)
DEPENDENCIES = ("numba",)


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_importing_a_layer_loads_no_forbidden_package(layer):
    loaded = _loaded_after_import(_modules_of(layer))
    assert f"strainbeam_ros.{layer}" in loaded      # the check imported something
    deps = _loaded_after_import(DEPENDENCIES)
    hit = sorted(m for m in loaded - deps
                 if m.split(".")[0] in FORBIDDEN[layer])
    assert not hit, f"importing strainbeam_ros.{layer} loaded {hit}"


def test_cli_static_path_loads_no_ros():
    """The offline command line never needs ROS or rerun."""
    loaded = _loaded_after_import(["strainbeam_ros.cli", "strainbeam_ros.formats.model_file",
                                   "strainbeam_ros.beam.static"])
    assert not any(m.split(".")[0] in ("rclpy", "rerun") for m in loaded)


def test_simulation_core_and_parameters_load_no_ros():
    """The node's simulation core, parameter table and load_player's
    schedule are plain Python: a test (or another front end) uses them
    without rclpy or rerun."""
    loaded = _loaded_after_import(["strainbeam_ros.node.sim", "strainbeam_ros.node.params",
                                   "strainbeam_ros.node.common",
                                   "strainbeam_ros.node.load_schedule"])
    assert "strainbeam_ros.node.sim" in loaded
    hit = sorted(m for m in loaded if m.split(".")[0] in ("rclpy", "rerun"))
    assert not hit, f"importing the core loaded {hit}"


def test_rerun_modes_agree():
    from strainbeam_ros.node.params import RERUN_MODES
    from strainbeam_ros.viz.rerun_mirror import MODES
    assert RERUN_MODES == MODES


def test_test_modules_have_distinct_names():
    """pytest imports test files by their basename (no packages under
    test/): two files of the same name in different folders stop the
    whole suite at collection."""
    names = {}
    for f in sorted((REPO / "test").rglob("test_*.py")):
        names.setdefault(f.name, []).append(str(f.relative_to(REPO)))
    same = {k: v for k, v in names.items() if len(v) > 1}
    assert not same, f"test files sharing a name: {same}"
