#!/usr/bin/env bash
# Install into the project-local .venv/ (CPython 3.11, made if missing) and
# run the whole test suite with it (CI and fresh machines).
#   bash scripts/test.sh [pytest args...]
# DDS stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST), on a
# ROS_DOMAIN_ID of its own per run (random 1..100 unless set), with ROS logs
# in a temporary ROS_HOME.  Exits non-zero on any failure, and when pytest
# collected no test at all (pytest exit code 5).
set -euo pipefail
cd "$(dirname "$0")/.."
# a project-local .venv/ with CPython 3.11 (scripts/venv.sh sets PY and PATH)
# shellcheck source=scripts/venv.sh
. scripts/venv.sh

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 1 ))}"
ROS_HOME="$(mktemp -d -t strainbeam_ros_home.XXXXXX)"
export ROS_HOME
trap 'rm -rf "$ROS_HOME"' EXIT
export RCUTILS_COLORIZED_OUTPUT=0
export CI="${CI:-true}"     # also keeps rerun's analytics off
export PYTHONUNBUFFERED=1
# one BLAS thread, as the node and the campaign workers run: on a shared
# 2-core machine a threaded BLAS made small dense solves many times slower
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
export MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
echo "scripts/test.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_HOME=$ROS_HOME"

set +e
"$PY" -m pytest -p no:cacheprovider -ra --durations=15 test "$@"
rc=$?
set -e
if [ "$rc" -eq 5 ]; then
    echo "scripts/test.sh: pytest collected no tests: failing" >&2
    exit 1
fi
exit "$rc"
