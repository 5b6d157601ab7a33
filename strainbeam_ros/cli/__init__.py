"""The ``strainbeam`` command line (also ``python -m strainbeam_ros``).

One module per group of subcommands (``static.py``: static, modes;
``transient.py``; ``aero.py``: flutter, linearize; ``campaign.py``: campaign,
envelope); ``_common.py`` holds the
parser, argument types and output helpers they share.

Subcommands::

    strainbeam static    MODEL [--loads LOADS] [--method newton|fixed_point] [--json]
    strainbeam modes     MODEL [--loads LOADS] [--count K] [--json]
    strainbeam transient MODEL [--loads LOADS] --duration T --dt DT [--start rest|static]
                         [--rho-inf R] [--csv OUT] [--every N] [--quiet]
    strainbeam flutter   MODEL [--loads LOADS] --speeds V0:V1:dV [--json]
    strainbeam linearize MODEL [--loads LOADS] [--speed V] [--inputs ...] [--outputs ...]
                         --out ss.npz|ss.mat
    strainbeam trim      MODEL --speed V [--climb-angle G] [--bank B] [--controls A,B]
                         [--thrusters T,...] [--json] [--out STATE]
    strainbeam campaign  CAMPAIGN --out DIR [--scheduler ADDR | --workers N | --serial]
                         [--resume] [--keep-going]      (docs/campaigns.md)
    strainbeam envelope  DIR [--station S] [--pairs My:Mx,...]

All positions and axes are in the model's body frame B [m]; strains are per
element ``[eps_x, k_x, k_y, k_z]`` [-, 1/m, 1/m, 1/m].  A load file's ``body_motion``
moves B (static and modes: its t = 0 values); static and transient report the
root wrench of each root member (wing on body, body frame, about the root
point) and the readings of the model's IMUs.

Exit codes: 0 success, 2 bad input (model or load file, arguments,
unreadable or unwritable file), 3 solver failure (no convergence,
divergence), 1 internal error.  Every error is one line on stderr,
``strainbeam: error: <message>``, never a traceback (set
``STRAINBEAM_TRACEBACK=1`` to see one for internal errors).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from .. import __version__
from ..errors import ModelError, SolverError
from . import aero, campaign, flight, static, transient
from ._common import (EXIT_INPUT, EXIT_INTERNAL, EXIT_SOLVER, PROG, Parser, Progress,
                      UsageError)

__all__ = ["main", "build_parser", "Progress", "PROG"]

_COMMANDS: dict = {}


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of ``strainbeam`` (exposed for docs and tests)."""
    p = Parser(prog=PROG, description="Strain-based geometrically nonlinear beams "
                "(Su & Cesnik 2011): static, modal and transient solutions of a model file.",
                epilog="Exit codes: 0 ok, 2 bad input, 3 solver failure. File formats: "
                       "docs/file-formats.md.")
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for group in (static, transient, aero, campaign, flight):
        _COMMANDS.update(group.add_parsers(sub))
    return p


def _one_line(text) -> str:
    return " ".join(str(text).split())


def main(argv=None) -> int:
    """Entry point of the ``strainbeam`` console script; returns the exit code."""
    err = sys.stderr
    args = None
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            raise UsageError(f"a command is required: {', '.join(_COMMANDS)} "
                              f"(see '{PROG} --help')")
        with np.errstate(all="ignore"):
            return _COMMANDS[args.command](args, sys.stdout)
    except UsageError as exc:
        err.write(f"{PROG}: error: {_one_line(exc)}\n")
        return EXIT_INPUT
    except ModelError as exc:
        err.write(f"{PROG}: error: {_one_line(exc)}\n")
        return EXIT_INPUT
    except SolverError as exc:
        where = getattr(args, "model", None)
        prefix = f"{where}: {args.command}: " if where else ""
        err.write(f"{PROG}: error: {_one_line(prefix + str(exc))}\n")
        return EXIT_SOLVER
    except BrokenPipeError:
        # output piped into e.g. `head`: stop quietly
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0
    except OSError as exc:
        name = exc.filename if exc.filename is not None else ""
        reason = exc.strerror or str(exc)
        err.write(f"{PROG}: error: {_one_line(f'{name}: {reason}' if name else reason)}\n")
        return EXIT_INPUT
    except KeyboardInterrupt:
        err.write(f"\n{PROG}: error: interrupted\n")
        return 130
    except SystemExit as exc:       # --help / --version
        return exc.code if isinstance(exc.code, int) else 0
    except Exception as exc:        # a bug: still one line unless asked for more
        if os.environ.get("STRAINBEAM_TRACEBACK"):
            raise
        err.write(f"{PROG}: error: internal error: {type(exc).__name__}: "
                  f"{_one_line(exc)} (set STRAINBEAM_TRACEBACK=1 for a traceback)\n")
        return EXIT_INTERNAL


if __name__ == "__main__":      # pragma: no cover
    sys.exit(main())