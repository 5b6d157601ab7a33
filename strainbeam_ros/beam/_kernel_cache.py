"""Where the compiled (numba) kernels keep their machine code: a cache that
ships inside the package (docs/performance.md, "Start-up after installing").

numba's own ``cache=True`` keeps the code in ``__pycache__`` beside each
source file and reads it only when that directory is WRITABLE: from a
read-only install (a system or colcon install, a container image) it falls
back to a user-wide directory keyed by the source's absolute path, so the
first run of every install compiles all kernels inside its first ticks
(30-70 s on this machine).  :func:`package_cache` gives each kernel of
this package a :class:`PackageCache` instead:

* read from ``strainbeam_ros/beam/_numba_cache/<layer>/`` (:data:`CACHE_DIR`)
  first, whether or not that directory is writable, then from the user
  directory (:func:`user_cache_dir`);
* save a newly compiled kernel into the package directory when it can be
  written, else into the user directory (never an error);
* stamp each entry by the SHA-256 of its source file's content and of
  the package files it imports, transitively (:func:`source_stamp`; not
  the mtime), so a cache made at build time stays valid after pip or
  colcon copy the files, and a changed source invalidates the entries of
  its own kernels and of every kernel above it (numba compiles the
  callees from other files into the caller).

numba also keys every entry by the numba version, the Python version and
the CPU (LLVM target triple, CPU name and features): on another CPU, or
with another numba, the shipped entries do not match, and the kernels are
compiled once at first use and saved in the user directory (the one-line
:func:`summary` says so; ``python -m strainbeam_ros.node.precompile`` does
it ahead of time).  :func:`stats` counts, per process, the kernels loaded
from each directory and those compiled (numba's ``numba:compile`` event).

Plain numba and the standard library only (no ROS).
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import sys
import logging
import threading

import numba
from numba.core import caching as _caching
from numba.core import event as _event

#: the package's root directory (strainbeam_ros/)
PACKAGE_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: the shipped cache: one subdirectory per layer of the package (beam, aero)
CACHE_DIR = os.path.join(PACKAGE_ROOT, "beam", "_numba_cache")

_lock = threading.Lock()
_counts = {"package": 0, "user": 0, "compiled": 0, "saved_package": 0, "saved_user": 0}
_compiled_names: list = []
_warned = [False]


def user_cache_dir() -> str:
    """The directory of kernels compiled where the package directory is
    read-only: ``$NUMBA_CACHE_DIR/strainbeam_ros`` if that variable is set,
    else numba's user-wide cache directory (``~/.cache/numba`` on Linux)
    ``/strainbeam_ros``; one subdirectory per install (a hash of its path),
    so two installs of different versions do not overwrite each other."""
    base = numba.config.CACHE_DIR
    if not base:
        from numba.misc.appdirs import AppDirs
        base = AppDirs(appname="numba", appauthor=False).user_cache_dir
    tag = hashlib.sha1(PACKAGE_ROOT.encode()).hexdigest()[:16]
    return os.path.join(base, "strainbeam_ros", tag)


@functools.lru_cache(maxsize=None)
def _content_hash(path: str, mtime_ns: int, size: int) -> str:
    # keyed by mtime and size too, so that a file changed while the process
    # runs (a test editing a copy) is hashed again
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _package_imports(path: str) -> list:
    """The source files of this package that ``path`` imports (relative or
    ``strainbeam_ros.`` imports, read from its syntax tree, not executed)."""
    import ast
    here = os.path.dirname(os.path.abspath(path))
    try:
        with open(path, "rb") as fh:
            tree = ast.parse(fh.read(), filename=path)
    except (OSError, SyntaxError):
        return []
    found = []

    def add(base: str, names):
        mod = base + ".py"
        subs = [os.path.join(base, n) + ".py" for n in names]
        subs = [f for f in subs if os.path.isfile(f)]     # from . import _kernels
        if os.path.isfile(mod):
            found.append(mod)
        elif len(subs) < len(names) and os.path.isfile(os.path.join(base, "__init__.py")):
            found.append(os.path.join(base, "__init__.py"))
        found.extend(subs)

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names = [a.name for a in node.names]
            if node.level:
                base = here
                for _ in range(node.level - 1):
                    base = os.path.dirname(base)
            elif (node.module or "").split(".")[0] == "strainbeam_ros":
                base = os.path.dirname(PACKAGE_ROOT)
            else:
                continue
            if node.module:
                base = os.path.join(base, *node.module.split("."))
            add(base, names)
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "strainbeam_ros":
                    add(os.path.join(os.path.dirname(PACKAGE_ROOT), *a.name.split(".")), [])
    return [os.path.abspath(f) for f in found
            if os.path.abspath(f).startswith(PACKAGE_ROOT + os.sep)]


def source_stamp(py_file: str) -> str:
    """SHA-256 over the content of ``py_file`` and of every package source
    file it imports, transitively.  A kernel compiles the kernels it calls
    from other files into its own machine code (numba inlines them at the
    LLVM level), so an entry stamped by its own file only would survive a
    change of a callee and run the old callee's code; with the import
    closure in the stamp, a change anywhere below a kernel invalidates it.
    Relative paths, so a copied install keeps its stamps."""
    todo, seen = [os.path.abspath(py_file)], set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(_package_imports_cached(f, *_stat_key(f)))
    h = hashlib.sha256()
    for f in sorted(seen):
        st = os.stat(f)
        h.update(os.path.relpath(f, PACKAGE_ROOT).encode())
        h.update(_content_hash(f, st.st_mtime_ns, st.st_size).encode())
    return h.hexdigest()


def _stat_key(path: str):
    st = os.stat(path)
    return st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=None)
def _package_imports_cached(path: str, mtime_ns: int, size: int) -> list:
    return _package_imports(path)


class _Locator(_caching._CacheLocator):
    """One directory for one kernel, stamped by the source's content."""

    def __init__(self, py_func, py_file: str, cache_path: str):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = cache_path

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return ("sha256", source_stamp(self._py_file))

    def get_disambiguator(self):
        return str(self._lineno)

    def writable(self) -> bool:
        """Whether this directory exists or can be made, and takes a file."""
        try:
            self.ensure_cache_path()
        except OSError:
            return False
        return True


class _Impl(_caching.CompileResultCacheImpl):
    """numba's compile-result (de)serialization with a given locator
    (CacheImpl.__init__ searches numba's own locators instead)."""

    def __init__(self, py_func, locator):
        self._lineno = py_func.__code__.co_firstlineno
        qualname = getattr(py_func, "__qualname__", py_func.__name__)
        self._locator = locator
        modname = os.path.splitext(os.path.basename(inspect.getfile(py_func)))[0]
        self._filename_base = self.get_filename_base(f"{modname}.{qualname}",
                                                     getattr(sys, "abiflags", ""))


class PackageCache(_caching.FunctionCache):
    """numba's per-function cache (index + data files, same format and
    keys) with two directories: the package's (read first, written when
    writable) and the user's (read next, written otherwise)."""

    def __init__(self, py_func, layer: str):
        self._name = repr(py_func)
        self._py_func = py_func
        py_file = inspect.getfile(py_func)
        self._pkg = _Locator(py_func, py_file, os.path.join(CACHE_DIR, layer))
        self._usr = _Locator(py_func, py_file, os.path.join(user_cache_dir(), layer))
        self._impl = _Impl(py_func, self._pkg)
        self._cache_path = self._pkg.get_cache_path()
        stamp = self._pkg.get_source_stamp()
        base = self._impl.filename_base
        self._cache_file = _caching.IndexDataCacheFile(self._pkg.get_cache_path(), base, stamp)
        self._user_file = _caching.IndexDataCacheFile(self._usr.get_cache_path(), base, stamp)
        self.enable()

    def flush(self):
        for loc, f in ((self._pkg, self._cache_file), (self._usr, self._user_file)):
            if os.path.isdir(loc.get_cache_path()) and loc.writable():
                f.flush()

    def _load_overload(self, sig, target_context):
        if not self._enabled:
            return None
        key = self._index_key(sig, target_context.codegen())
        for where, f in (("package", self._cache_file), ("user", self._user_file)):
            data = f.load(key)
            if data is not None:
                with _lock:
                    _counts[where] += 1
                return self._impl.rebuild(target_context, data)
        return None

    def _save_overload(self, sig, data):
        if not self._enabled or not self._impl.check_cachable(data):
            return
        key = self._index_key(sig, data.codegen)
        reduced = None
        for where, loc, f in (("package", self._pkg, self._cache_file),
                              ("user", self._usr, self._user_file)):
            if not loc.writable():
                continue
            if reduced is None:
                reduced = self._impl.reduce(data)
            try:
                f.save(key, reduced)
            except OSError:
                continue
            with _lock:
                _counts["saved_" + where] += 1
            return

    def cached_signatures(self, codegen) -> list:
        """Argument types of every entry (package, then user directory) made
        for this source, this bytecode and this CPU."""
        out = []
        for f in (self._cache_file, self._user_file):
            try:
                keys = list(f._load_index())
            except Exception:             # unreadable or foreign index: a miss
                continue
            for key in keys:
                sig = key[0]
                if key == self._index_key(sig, codegen) and sig not in out:
                    out.append(sig)
        return out


#: every kernel made by package_cache, in definition order
_dispatchers: list = []


def preload() -> int:
    """Load every cached kernel of the modules imported so far now (numba
    loads each one at its first call, which would fall into a real-time
    node's first ticks: 0.7 s for the default wing's first tick here).
    Returns how many signatures it loaded; a kernel with nothing cached is
    left to compile at its first call."""
    n = 0
    for disp in list(_dispatchers):
        cache = disp._cache
        if not isinstance(cache, PackageCache):
            continue
        for sig in cache.cached_signatures(disp.targetctx.codegen()):
            if tuple(sig) in disp.overloads:
                continue
            try:
                disp.compile(sig)
            except Exception:             # stays lazy: compiled at first use
                continue
            n += 1
    return n


def _layer_of(py_file: str):
    """``beam`` / ``aero`` for a source file inside this package, else None."""
    rel = os.path.relpath(os.path.abspath(py_file), PACKAGE_ROOT)
    if rel.startswith(os.pardir) or os.path.isabs(rel):
        return None
    return os.path.dirname(rel).replace(os.sep, "_") or "_top"


def package_cache(decorator):
    """Wrap a numba decorator (``numba.njit(cache=True, ...)``): each kernel
    it makes keeps its machine code in a :class:`PackageCache`.  Kernels
    outside this package, or made without ``cache=True``, keep numba's."""

    @functools.wraps(decorator)
    def jit(func):
        disp = decorator(func)
        layer = _layer_of(inspect.getfile(func))
        if layer is not None and isinstance(disp._cache, _caching.FunctionCache):
            disp._cache = PackageCache(disp.py_func, layer)
            _dispatchers.append(disp)
        return disp

    return jit


class _CompileCounter(_event.Listener):
    """Counts numba compilations of this package's kernels (cache misses)."""

    def on_start(self, event):
        disp = event.data.get("dispatcher")
        py_func = getattr(disp, "py_func", None)
        if py_func is None or not isinstance(getattr(disp, "_cache", None), PackageCache):
            return
        name = f"{py_func.__module__}.{py_func.__qualname__}"
        with _lock:
            _counts["compiled"] += 1
            _compiled_names.append(name)
            first = not _warned[0]
            _warned[0] = True
        if first and not os.environ.get("STRAINBEAM_PRECOMPILING"):
            # logging, not warnings: a warning filter set to "error" must
            # not turn a cache miss into a failed compilation
            logging.getLogger("strainbeam_ros").warning(
                f"strainbeam_ros: compiling the numba kernel {name} (no machine code for "
                f"this source, numba {numba.__version__} and CPU in {CACHE_DIR} or "
                f"{user_cache_dir()}): the first calls are slow until it is saved; "
                "'python -m strainbeam_ros.node.precompile' compiles every kernel ahead of time")

    def on_end(self, event):
        pass


_event.register("numba:compile", _CompileCounter())


def stats() -> dict:
    """This process's counts: kernels (one per signature) loaded from the
    package cache (``package``) and the user cache (``user``), compiled
    (``compiled``, with their names in ``compiled_names``), saved to
    either directory (``saved_package``, ``saved_user``)."""
    with _lock:
        return {**_counts, "compiled_names": list(_compiled_names)}


def summary() -> str:
    """One line for the start-up log: where the kernels came from."""
    s = stats()
    line = (f"numba kernels: {s['package']} loaded from the package cache, {s['user']} from "
            f"the user cache, {s['compiled']} compiled")
    if s["compiled"]:
        line += (" (nothing cached for this source, numba version and CPU: not precompiled, "
                 "another CPU or numba than the build's, or a changed source; saved to "
                 f"{'the package cache' if s['saved_package'] else user_cache_dir()})")
    return line


_reported = [False]


def report_once(log) -> None:
    """``log(summary())`` the first time only (wing_node calls it after each
    timer tick: after the first one, every kernel a tick needs is loaded or
    compiled)."""
    if _reported[0]:
        return
    _reported[0] = True
    log(summary())


__all__ = ["CACHE_DIR", "PACKAGE_ROOT", "PackageCache", "package_cache", "preload", "report_once",
           "stats", "summary", "user_cache_dir"]
