"""Exceptions of the solver library.

Every error a user can cause names where it came from: the file, the key
path inside it (``members[0].section.stiffness``) and the reason, so the CLI
and the node can print one clear line instead of a traceback.
"""


class StrainbeamError(Exception):
    """Base class of every error raised on purpose by strainbeam_ros."""


class ModelError(StrainbeamError, ValueError):
    """Bad model, load or parameter input.

    ``file`` is the path of the offending file (or a label such as
    ``<parameters>``), ``key`` the dotted key path, ``reason`` plain words.
    """

    def __init__(self, file, key, reason):
        self.file = str(file) if file is not None else "<input>"
        self.key = key or "<root>"
        self.reason = reason
        super().__init__(f"{self.file}: {self.key}: {reason}")


class SolverError(StrainbeamError, RuntimeError):
    """A solution that did not converge or produced non-finite values.

    ``info`` carries the diagnostics (iterations, residual norm, time).
    """

    def __init__(self, message, **info):
        self.info = info
        super().__init__(message)
