"""Find the files this package ships (models, load files, launch files).

The same code runs from three kinds of installation, and each puts the
``config/`` folder somewhere else:

* a source checkout (also ``pip install -e .``):
  ``<checkout>/config`` next to ``package.xml``;
* ``colcon build`` (ROS 2): ``<prefix>/share/strainbeam_ros/config``, found
  through the ament index (``AMENT_PREFIX_PATH``, set by
  ``install/setup.sh``) or relative to this file
  (``<prefix>/lib/pythonX.Y/site-packages/strainbeam_ros``);
* ``pip install .``: ``<sys.prefix>/share/strainbeam_ros/config`` (the
  ament index finds nothing there: a pip prefix has no
  ``share/ament_index`` on ``AMENT_PREFIX_PATH``).

``STRAINBEAM_ROS_SHARE`` (a folder holding ``config/``) overrides them all.
Nothing here imports rclpy; ``ament_index_python`` is used when present.
"""

from __future__ import annotations

import os
import site
import sys
from pathlib import Path

PACKAGE = "strainbeam_ros"
DEFAULT_MODEL = "hale_wing.yaml"
ENV_SHARE = "STRAINBEAM_ROS_SHARE"


def _source_checkout() -> Path | None:
    root = Path(__file__).resolve().parent.parent
    if (root / "package.xml").is_file() and (root / "setup.py").is_file():
        return root
    return None


def _ament_share() -> Path | None:
    if not os.environ.get("AMENT_PREFIX_PATH"):
        return None
    try:
        from ament_index_python.packages import (PackageNotFoundError,
                                                 get_package_share_directory)
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(PACKAGE))
    except (PackageNotFoundError, LookupError, ValueError, OSError):
        return None


def share_candidates() -> list:
    """Folders that may hold ``config/`` and ``launch/``, best first."""
    out = []
    env = os.environ.get(ENV_SHARE)
    if env:
        out.append(Path(env))
    src = _source_checkout()
    if src is not None:
        out.append(src)
    ament = _ament_share()
    if ament is not None:
        out.append(ament)
    here = Path(__file__).resolve()
    # <prefix>/lib/pythonX.Y/site-packages/strainbeam_ros/resources.py
    if len(here.parents) > 4:
        out.append(here.parents[4] / "share" / PACKAGE)
    prefixes = [sys.prefix, sys.exec_prefix, getattr(sys, "base_prefix", sys.prefix)]
    try:
        prefixes.append(site.getuserbase())
    except Exception:  # pragma: no cover - exotic site configurations
        pass
    for prefix in prefixes:
        out.append(Path(prefix) / "share" / PACKAGE)
    seen, unique = set(), []
    for p in out:
        key = str(p)
        if key not in seen:
            seen.add(key)
            unique.append(p)
    return unique


def find_file(relative: str) -> Path:
    """Path of a packaged file such as ``config/hale_wing.yaml``.

    Raises FileNotFoundError listing every place that was searched.
    """
    tried = []
    for base in share_candidates():
        p = base / relative
        tried.append(str(p))
        if p.is_file():
            return p
    raise FileNotFoundError(
        f"packaged file '{relative}' not found; searched: {', '.join(tried)} "
        f"(set {ENV_SHARE} to the folder holding config/)")


def find_config(name: str) -> Path:
    """A file of the package's ``config/`` folder, e.g. ``paper_table1.yaml``."""
    return find_file(f"config/{name}")


def default_model() -> Path:
    """The shipped default wing model (``config/hale_wing.yaml``)."""
    return find_config(DEFAULT_MODEL)


def resolve_config(path: str) -> Path:
    """A file named by the user (a node's ``model_file``, a launch
    argument): ``path`` itself when it exists (absolute, or relative to the
    working directory), else, for a relative path, the package's
    ``config/<path>`` (``hale_aircraft.yaml``) or ``<share>/<path>``
    (``config/hale_aircraft.yaml`` from another directory).  Raises
    FileNotFoundError naming every place that was searched."""
    p = Path(path).expanduser()
    if p.is_file() or p.is_absolute():
        if p.is_file():
            return p
        raise FileNotFoundError(f"{path}: no such file")
    tried = [str(Path.cwd() / p)]
    for rel in (f"config/{path}", str(p)):
        for base in share_candidates():
            q = base / rel
            tried.append(str(q))
            if q.is_file():
                return q
    raise FileNotFoundError(f"{path}: no such file in the working directory nor in the "
                            f"package's config folder (searched {', '.join(tried)})")
