# shellcheck shell=bash
# Sourced by scripts/demo.sh and scripts/test.sh: make the project-local
# virtual environment .venv/ (git-ignored) with CPython 3.11, install
# requirements.txt and the package (editable) into it, and set PY to its
# python.  The install is skipped when .venv already has it: a stamp file
# holds a hash of requirements.txt, setup.py, setup.cfg and package.xml.
# After installing, the numba kernels are compiled into the checkout's
# kernel cache (python -m strainbeam_ros.node.precompile; docs/performance.md
# "Start-up"), so the first demo or test run does not compile them.
#
# Interpreter: $PYTHON if set, else python3 if it is 3.11, else python3.11
# on PATH.  3.11 is the version CI runs; the suite also passed on 3.12 with
# the same PyPI wheels (docs/dependencies.md), which PYTHON=python3.12 selects.

_sb_fail() {
    echo "$(basename "$0"): $*" >&2
    exit 1
}

_sb_version() {   # "3.11" of an interpreter, or nothing
    "$1" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true
}

_sb_pick_python() {
    if [ -n "${PYTHON:-}" ]; then
        command -v "$PYTHON" >/dev/null 2>&1 || _sb_fail "PYTHON=$PYTHON: not found"
        if [ "$(_sb_version "$PYTHON")" != "3.11" ]; then
            echo "$(basename "$0"): warning: PYTHON=$PYTHON is Python" \
                 "$(_sb_version "$PYTHON"), not 3.11 (the version CI runs)" >&2
        fi
        echo "$PYTHON"
        return
    fi
    for cand in python3 python3.11; do
        if command -v "$cand" >/dev/null 2>&1 && [ "$(_sb_version "$cand")" = "3.11" ]; then
            echo "$cand"
            return
        fi
    done
    local have
    have="$(_sb_version python3)"
    _sb_fail "no CPython 3.11 found (python3 is ${have:-missing}). Install CPython 3.11:" \
             "on Debian/Ubuntu 'apt-get install python3.11 python3.11-venv' (Ubuntu 24.04:" \
             "from the deadsnakes PPA), or 'pyenv install 3.11', then run again; or set" \
             "PYTHON=/path/to/python3.11 (PYTHON=python3.12 also works, not what CI runs)"
}

_sb_hash() {
    cat requirements.txt setup.py setup.cfg package.xml | sha256sum | cut -d' ' -f1
}

BASE_PY="$(_sb_pick_python)"
VENV="${VENV:-.venv}"
want="$(_sb_version "$BASE_PY")"
if [ -x "$VENV/bin/python" ] && [ "$(_sb_version "$VENV/bin/python")" != "$want" ]; then
    echo "$(basename "$0"): $VENV has Python $(_sb_version "$VENV/bin/python"), want $want:" \
         "making it again" >&2
    rm -rf "$VENV"
fi
if [ ! -x "$VENV/bin/python" ]; then
    echo "$(basename "$0"): creating $VENV with $BASE_PY (Python $want)"
    "$BASE_PY" -m venv "$VENV" || _sb_fail "'$BASE_PY -m venv $VENV' failed; on Debian/Ubuntu" \
        "install the venv module: apt-get install python$want-venv"
fi
PY="$PWD/$VENV/bin/python"
STAMP="$VENV/.strainbeam_ros-installed"
export PIP_DISABLE_PIP_VERSION_CHECK=1
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$(_sb_hash)" ]; then
    echo "$(basename "$0"): installing requirements.txt and the package into $VENV"
    "$PY" -m pip install -q -r requirements.txt
    "$PY" -m pip install -q -e .
    echo "$(basename "$0"): compiling the numba kernels (python -m strainbeam_ros.node.precompile)"
    OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 "$PY" -m strainbeam_ros.node.precompile >/dev/null \
        || echo "$(basename "$0"): warning: the precompile failed; the kernels compile at" \
                "first use" >&2
    _sb_hash >"$STAMP"
fi
export PATH="$PWD/$VENV/bin:$PATH"
export VIRTUAL_ENV="$PWD/$VENV"
