"""launch/aircraft.launch.py and launch/wing.launch.py without ``ros2
launch`` (not installable here): both compile, their launch descriptions
are built against stand-ins of the launch API and the node they describe
is checked; the argument handling (node/launch_args.py) is tested
directly; setup.py installs every launch file (test/test_colcon.py builds
the package and checks the installed share folder)."""

import ast
import sys
import types

import pytest
import yaml

from conftest import REPO
from strainbeam_ros.node.launch_args import (LaunchArgumentError, aircraft_parameters,
                                             params_file_model, wing_launch_check)

LAUNCH = REPO / "launch"


class _Config:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


class _Action:
    def __init__(self, *args, **kw):
        self.args, self.kw = args, kw


@pytest.fixture
def fake_launch(monkeypatch):
    """Stand-ins for launch, launch.actions, launch.substitutions and
    launch_ros.actions: enough to build a description and to call its
    OpaqueFunction with a context of argument values."""
    mods = {"launch": types.ModuleType("launch"),
            "launch.actions": types.ModuleType("launch.actions"),
            "launch.substitutions": types.ModuleType("launch.substitutions"),
            "launch_ros": types.ModuleType("launch_ros"),
            "launch_ros.actions": types.ModuleType("launch_ros.actions")}
    mods["launch"].LaunchDescription = lambda actions: list(actions)
    mods["launch.actions"].DeclareLaunchArgument = type("Declare", (_Action,), {})
    mods["launch.actions"].OpaqueFunction = type("Opaque", (_Action,), {})
    mods["launch.substitutions"].LaunchConfiguration = _Config
    mods["launch_ros.actions"].Node = type("Node", (_Action,), {})
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)
    return mods


def _describe(path, **given):
    """(declared {name: default}, the Node action) of a launch file with
    the arguments ``given`` over the declared defaults."""
    ns = {"__file__": str(path), "__name__": "launch_file"}
    exec(compile(path.read_text(), str(path), "exec"), ns)
    actions = ns["generate_launch_description"]()
    declared = {a.args[0]: a.kw["default_value"] for a in actions if "default_value" in a.kw}
    (opaque,) = [a for a in actions if "function" in a.kw]
    (node,) = opaque.kw["function"]({**declared, **given})
    return declared, node


def test_launch_files_compile_and_are_installed():
    for path in sorted(LAUNCH.glob("*.launch.py")):
        ast.parse(path.read_text(), str(path))
        compile(path.read_text(), str(path), "exec")
    assert (LAUNCH / "aircraft.launch.py").is_file()
    setup = (REPO / "setup.py").read_text()
    assert '"/launch", sorted(glob("launch/*.py"))' in setup
    assert 'glob("config/*.yaml")' in setup


def test_aircraft_launch_describes_one_node(fake_launch):
    declared, node = _describe(LAUNCH / "aircraft.launch.py")
    assert set(declared) == {"model_file", "rate", "body_axes", "use_sim_time", "namespace"}
    assert node.kw["executable"] == "wing_node" and node.kw["namespace"] == ""
    (params,) = node.kw["parameters"]
    assert params == {"model_file": str((REPO / "config" / "hale_aircraft.yaml").resolve()),
                      "rate_hz": 100.0, "body_axes": "FLU", "use_sim_time": False}
    _, node = _describe(LAUNCH / "aircraft.launch.py", rate="250", body_axes="frd",
                        use_sim_time="true", namespace="aircraft",
                        model_file="config/tail.yaml")
    (params,) = node.kw["parameters"]
    assert params["rate_hz"] == 250.0 and type(params["rate_hz"]) is float
    assert params["body_axes"] == "FRD" and params["use_sim_time"] is True
    assert params["model_file"].endswith("config/tail.yaml")
    assert node.kw["namespace"] == "aircraft"


def test_wing_launch_refuses_a_namespace_without_a_model(fake_launch):
    with pytest.raises(LaunchArgumentError, match="right wing"):
        _describe(LAUNCH / "wing.launch.py", namespace="left_wing")
    _, node = _describe(LAUNCH / "wing.launch.py", namespace="left_wing",
                        model_file="hale_wing_flight_left.yaml")
    params_file, overrides = node.kw["parameters"]
    assert overrides["model_file"].endswith("config/hale_wing_flight_left.yaml")
    assert params_file.endswith("config/wing_node.yaml")
    _, node = _describe(LAUNCH / "wing.launch.py")          # no namespace: the default wing
    assert "model_file" not in node.kw["parameters"][1]


@pytest.mark.parametrize("kw,fragment", [({"rate": "fast"}, "rate:=fast"),
                                         ({"rate": "5000"}, "rate_hz"),
                                         ({"body_axes": "NED"}, "body_axes:=NED"),
                                         ({"use_sim_time": "maybe"}, "use_sim_time"),
                                         ({"model_file": "nosuch.yaml"}, "nosuch.yaml")])
def test_aircraft_arguments_refused(kw, fragment):
    with pytest.raises(LaunchArgumentError, match=fragment.replace(".", r"\.")):
        aircraft_parameters(**kw)


def test_wing_launch_check(tmp_path):
    pf = tmp_path / "left.yaml"
    pf.write_text(yaml.safe_dump({"/left_wing/wing_node": {"ros__parameters": {
        "model_file": "hale_wing_flight_left.yaml"}}}))
    assert params_file_model(str(pf)) == "hale_wing_flight_left.yaml"
    assert wing_launch_check("left_wing", "", str(pf)) is None
    assert wing_launch_check("/left_wing", "x.yaml") is None
    assert wing_launch_check("", "") is None and wing_launch_check("/", "") is None
    shipped = str(REPO / "config" / "wing_node.yaml")      # model_file: "" (the default)
    assert params_file_model(shipped) is None
    assert "aircraft.launch.py" in wing_launch_check("left_wing", "", shipped)
