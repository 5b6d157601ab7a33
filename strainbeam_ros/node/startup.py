"""Model set-up of :class:`~strainbeam_ros.node.sim.WingSim` from the node
parameters: the model file read (empty: the shipped default wing), the
``damping`` override, the extra ``gauges`` and the stepper.  Every problem
is a :class:`~strainbeam_ros.node.params.StartupError` with one line.
"""

from __future__ import annotations

from dataclasses import replace

from ..beam.loads import LoadSet
from ..errors import ModelError
from .params import StartupError, validate


def override_damping(model, alpha: float):
    """The model with every section's stiffness-proportional damping alpha
    [s] set to ``alpha`` (the ``damping`` parameter)."""
    model.members = [replace(m, sections=tuple(replace(s, damping=float(alpha))
                                               for s in m.sections))
                     for m in model.members]
    model.sections = [s for m in model.members for s in m.sections]
    return model


def extra_gauges(model, entries) -> list:
    """Gauges from the ``gauges`` parameter (``'name member s y z'``, s on a
    node); StartupError for a bad member or arc length."""
    from ..beam.model import Gauge
    out = []
    for i, g in enumerate(entries or []):
        name, member, s, y, z = g.split()
        try:
            node = model.node_at(member, float(s), f"gauges[{i}]")
        except ModelError as exc:
            raise StartupError(f"parameter 'gauges' entry '{g}': {exc.reason}") from exc
        out.append(Gauge(name, member, float(s), float(y), float(z), node))
    return out


def make_transient(model, params: dict):
    """The stepper for a model from the node parameters: one ``Transient``
    for every model (with ``aero`` it also steps the inflow states)."""
    from ..beam.transient import Transient
    return Transient(model, loads=LoadSet(), rho_inf=params["rho_inf"],
                     tol=params["newton_tol"], max_iter=params["newton_max_iter"])


def model_from_params(params: dict):
    """``(model, model_file, gauges)`` for a parameter set: the parameters
    validated, the model file read (empty ``model_file``: the shipped
    default wing; a relative path that is not in the working directory is
    looked up in the package's config folder), ``damping`` applied (>= 0)
    and the gauges: the model's plus the ``gauges`` parameter's.  Raises :class:`StartupError`."""
    errs = validate(params)
    if errs:
        # every bad value at once (one line): a params file with several
        # typos is fixed in one round, not one per start
        raise StartupError("; ".join("invalid parameter " + e for e in errs))
    model_file = params["model_file"]
    from ..resources import default_model, resolve_config
    try:
        # empty: the default wing; a relative name not in the working
        # directory: the package's config folder (model_file:=hale_aircraft.yaml)
        model_file = str(resolve_config(model_file) if model_file else default_model())
    except FileNotFoundError as exc:
        raise StartupError(f"model_file: {exc}") from exc
    try:
        from ..formats.model_file import load_model
        model = load_model(model_file)
    except ModelError as exc:
        raise StartupError(f"model_file: {exc}") from exc
    except OSError as exc:
        raise StartupError(f"model_file: {model_file}: {exc.strerror or exc}") from exc
    if params["damping"] >= 0.0:
        model = override_damping(model, params["damping"])
    gauges = list(model.gauges) + extra_gauges(model, params["gauges"])
    return model, model_file, gauges
