#!/usr/bin/env bash
# The flying-wing demo (the README's first command before free flight,
# scripts/demo.sh): install into the project-local .venv/ (CPython 3.11,
# made if missing), then FLY the default wing, B prescribed at rest: wing_node
# on config/hale_wing_flight.yaml (the default wing with its air loads at
# 20 km, 25 m/s, trimmed root incidence: lift carries its weight), from
# its static aeroelastic equilibrium, for 10 s of simulated time, with the
# inputs of config/flight_demo.csv (a 1-cosine gust, then an aileron input)
# played by motion_player, mirrored into rerun, and print a summary.
#   bash scripts/demo_wing.sh                    # records out/demo_wing.rrd
#   RERUN_MODE=spawn bash scripts/demo_wing.sh   # live viewer instead (needs a display)
#   RERUN_MODE=serve bash scripts/demo_wing.sh   # gRPC server on 127.0.0.1:9876
# View a recording with:  rerun out/demo_wing.rrd
set -euo pipefail
cd "$(dirname "$0")/.."
# a project-local .venv/ with CPython 3.11 (scripts/venv.sh sets PY and PATH)
# shellcheck source=scripts/venv.sh
. scripts/venv.sh
DURATION="${DURATION:-10.0}"
MODEL="${MODEL:-config/hale_wing_flight.yaml}"
INPUTS="${INPUTS:-config/flight_demo.csv}"
# 2 solver steps per 100 Hz tick: the air loads about double the cost of a
# step, and 5 ms resolves the flap, torsion and inflow time scales of the
# flying wing (b / V = 0.02 s; flutter would be 3.6 Hz)
DT="${DT:-0.005}"
RERUN_MODE="${RERUN_MODE:-save}"
RRD="${RRD:-out/demo_wing.rrd}"

export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( (RANDOM % 100) + 1 ))}"
ROS_HOME="$(mktemp -d -t strainbeam_ros_home.XXXXXX)"
export ROS_HOME
export PYTHONUNBUFFERED=1
mkdir -p out
LOG="$(mktemp -t wing_node_demo.XXXXXX.log)"
NODE_PID=""
cleanup() {
    if [ -n "$NODE_PID" ] && kill -0 "$NODE_PID" 2>/dev/null; then
        kill -INT "$NODE_PID" 2>/dev/null || true
        wait "$NODE_PID" 2>/dev/null || true
    fi
    rm -rf "$ROS_HOME"
}
trap cleanup EXIT

# the solver's compiled kernels are built on the first run after an install
# (~15 s) and cached: build them here, so that the node starts within the
# player's wait and the played inputs meet a running node
echo "demo: loading the solver (compiles its kernels on the first run)"
"$PY" -m strainbeam_ros static "${MODEL}" >/dev/null
echo "demo: wing_node on ${MODEL}, ${DURATION} s simulated, inputs ${INPUTS}, rerun ${RERUN_MODE}" \
     "(ROS_DOMAIN_ID=${ROS_DOMAIN_ID})"
# lockstep: the node publishes /clock and motion_player follows it, so the
# gust and the aileron are in simulated time whatever the machine's speed;
# the player starts after discovery, so the node runs 3 s longer than it
"$PY" -m strainbeam_ros.node.wing_node --ros-args \
    -p model_file:="${MODEL}" \
    -p dt:="${DT}" \
    -p publish_clock:=true \
    -p stop_after:="$("$PY" -c "print(float('${DURATION}') + 3.0)")" \
    -p start_static:=true \
    -p rerun_mode:="${RERUN_MODE}" \
    -p rerun_path:="${RRD}" >"$LOG" 2>&1 &
NODE_PID=$!

"$PY" -m strainbeam_ros.node.motion_player --csv "${INPUTS}" \
    --duration "${DURATION}" --wait 20 --use-sim-time

rc=0
wait "$NODE_PID" || rc=$?
NODE_PID=""
cat "$LOG"
if [ "$rc" -ne 0 ]; then
    echo "demo: wing_node exited with $rc" >&2
    exit "$rc"
fi
if [ "$RERUN_MODE" = "save" ]; then
    "$PY" - "$RRD" <<'PYEOF'
import sys
import numpy as np
import rerun as rr
path = sys.argv[1]
store = rr.chunk.RrdReader(path).stream().collect()
tips, gauges, fz = [], [], []
for chunk in store.stream():
    rb = chunk.to_record_batch()
    entity = (rb.schema.metadata or {}).get(b"rerun:entity_path", b"").decode()
    for i, name in enumerate(rb.schema.names):
        if entity == "/world/beam" and name.endswith("LineStrips3D:strips"):
            tips += [strips[0][-1] for strips in rb.column(i).to_pylist() if strips]
        if entity == "/gauges" and name.endswith("Scalars:scalars"):
            gauges += [g for g in rb.column(i).to_pylist() if g]
        if entity.startswith("/flight/root_wrench/") and name.endswith("Scalars:scalars"):
            fz += [r[2] for r in rb.column(i).to_pylist() if r]
tips = np.array(tips)
print(f"demo: {path}: {len(tips)} frames; tip z from {tips[:, 2].min():+.3f} m to "
      f"{tips[:, 2].max():+.3f} m; root_upper gauge from "
      f"{np.min(np.array(gauges)[:, 0]):+.0f} to {np.max(np.array(gauges)[:, 0]):+.0f} microstrain")
if fz:
    print(f"demo: root force fz (wing on body, root_wrench/wing) from {min(fz):+.1f} N to "
          f"{max(fz):+.1f} N")
print(f"demo: view it with:  rerun {path}")
PYEOF
fi
