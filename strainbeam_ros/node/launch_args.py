"""What the launch files (launch/wing.launch.py, launch/aircraft.launch.py)
compute from their arguments, as plain Python (no launch, no rclpy) so it
can be tested where ``ros2 launch`` is not installed.

Launch arguments are strings; these functions turn them into typed node
parameters (a double for ``rate``, a boolean for ``use_sim_time``), resolve
``model_file`` against the working directory and the package's config
folder, and refuse a combination that would silently run another model
than the user meant.  Errors are :class:`LaunchArgumentError` with one line
naming the argument.
"""

from __future__ import annotations

from .params import BODY_AXES, defaults, validate

#: the model of the one-node aircraft (config/)
AIRCRAFT_MODEL = "hale_aircraft.yaml"


class LaunchArgumentError(ValueError):
    """A bad launch argument: one line naming it."""


def _bool(name, text):
    t = str(text).strip().lower()
    if t in ("true", "1", "yes", "on"):
        return True
    if t in ("false", "0", "no", "off", ""):
        return False
    raise LaunchArgumentError(f"{name}:={text}: must be true or false")


def aircraft_parameters(model_file: str = AIRCRAFT_MODEL, rate: str = "100.0",
                        body_axes: str = "FLU", use_sim_time: str = "false") -> dict:
    """The wing_node parameters of ``aircraft.launch.py``: ``model_file``
    (default the shipped config/hale_aircraft.yaml; a relative name is
    looked up in the working directory, then in the package's config
    folder) as an absolute path, ``rate_hz`` [Hz] a double, ``body_axes``
    FLU or FRD (case-insensitive), ``use_sim_time`` a boolean.  Raises
    LaunchArgumentError."""
    from ..resources import resolve_config
    try:
        path = str(resolve_config(model_file or AIRCRAFT_MODEL).resolve())
    except FileNotFoundError as exc:
        raise LaunchArgumentError(f"model_file:={model_file}: {exc}") from exc
    try:
        rate_hz = float(rate)
    except ValueError as exc:
        raise LaunchArgumentError(f"rate:={rate}: must be a number [Hz]") from exc
    axes = str(body_axes).strip().upper()
    if axes not in BODY_AXES:
        raise LaunchArgumentError(f"body_axes:={body_axes}: must be one of "
                                  f"{', '.join(BODY_AXES)}")
    out = {"model_file": path, "rate_hz": rate_hz, "body_axes": axes,
           "use_sim_time": _bool("use_sim_time", use_sim_time)}
    errs = validate({**defaults(), **out})
    if errs:
        raise LaunchArgumentError(f"{errs[0]}")
    return out


def params_file_model(params_file: str, node_name: str = "wing_node"):
    """The ``model_file`` a params file gives the node (under its name,
    ``/**`` or a namespaced name ending in ``/<node_name>``), or None."""
    if not params_file:
        return None
    import yaml
    try:
        with open(params_file) as fh:
            data = yaml.safe_load(fh) or {}
    except (OSError, yaml.YAMLError):
        return None
    if not isinstance(data, dict):
        return None
    found = None
    for key, node in data.items():
        key = str(key)
        if key in ("/**", node_name, "/" + node_name) or key.endswith("/" + node_name):
            rp = node.get("ros__parameters") if isinstance(node, dict) else None
            if isinstance(rp, dict) and rp.get("model_file"):
                found = str(rp["model_file"])
    return found


def wing_launch_check(namespace: str, model_file: str, params_file: str = ""):
    """Why ``wing.launch.py`` refuses its arguments, or None: a namespace
    (``namespace:=left_wing``) with no model named (neither ``model_file``
    nor a ``model_file`` in the params file) would run the default model,
    the right wing, under the left wing's name."""
    if not str(namespace).strip("/ "):
        return None
    if model_file or params_file_model(params_file):
        return None
    return (f"namespace:={namespace} without model_file would run the default model "
            "(config/hale_wing.yaml, a right wing): give model_file:=... (e.g. "
            "hale_wing_flight_left.yaml), or run the whole aircraft in one node: "
            "ros2 launch strainbeam_ros aircraft.launch.py")
