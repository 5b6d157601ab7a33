#!/usr/bin/env bash
# The main job on a fresh machine: FLY the HALE aircraft (config/hale_aircraft_free.yaml: the Patil, Hodges &
# Cesnik 2001 HALE aircraft, flexible wing and tail, fuselage, one
# propeller) in free flight: install into the project-local .venv/ (made if
# missing), trim it in level flight at 25 m/s (scripts/free_flight_demo.py:
# one trim, saved as a state file), run wing_node with flight_mode free from
# that state for DURATION s of simulated time in /clock lockstep while
# motion_player plays a vertical 1-cosine gust (world frame), an elevator
# doublet and an aileron pulse about the trim, mirrored into rerun (the
# aircraft in the world frame, its trail, a ground grid), and print a summary.
#   bash scripts/demo.sh                    # records out/demo.rrd
#   RERUN_MODE=spawn bash scripts/demo.sh   # live viewer (needs a display)
#   RERUN_MODE=serve bash scripts/demo.sh   # gRPC server on 127.0.0.1:9876
# The flying wing with B prescribed (the former demo): scripts/demo_wing.sh.
# View a recording with:  rerun out/demo.rrd
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=scripts/venv.sh
. scripts/venv.sh
DURATION="${DURATION:-14.0}"
MODEL="${MODEL:-config/hale_aircraft_free.yaml}"
SPEED="${SPEED:-25.0}"
# 5 ms steps: the flap, torsion and inflow time scales of the wing (b / V =
# 0.02 s) and the short-period mode are resolved
DT="${DT:-0.005}"
RERUN_MODE="${RERUN_MODE:-save}"
RRD="${RRD:-out/demo.rrd}"
# the "ground" of the hold check and of the viewer's grid: 200 m below the
# start at 20 km (the grid is then in view; a real terrain height works too)
GROUND="${GROUND:-19800.0}"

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

# the trim builds the solver's compiled kernels on the first run (cached
# afterwards), so the node then starts within the player's wait
echo "demo: trimming ${MODEL} at ${SPEED} m/s (compiles the solver's kernels on the first run)"
STATE=out/demo_trim.json
INPUTS=out/demo_inputs.csv
"$PY" scripts/free_flight_demo.py "${MODEL}" --speed "${SPEED}" --state "${STATE}" \
    --csv "${INPUTS}" --duration "${DURATION}"
echo "demo: wing_node (flight_mode free) on ${MODEL}, ${DURATION} s simulated, inputs" \
     "${INPUTS}, rerun ${RERUN_MODE} (ROS_DOMAIN_ID=${ROS_DOMAIN_ID})"
# lockstep: the node publishes /clock and motion_player follows it; the
# player starts after discovery, so the node runs 3 s longer than it
"$PY" -m strainbeam_ros.node.wing_node --ros-args \
    -p model_file:="${MODEL}" \
    -p flight_mode:=free \
    -p start_state:="${STATE}" \
    -p ground_altitude:="${GROUND}" \
    -p dt:="${DT}" \
    -p publish_clock:=true \
    -p stop_after:="$("$PY" -c "print(float('${DURATION}') + 3.0)")" \
    -p rerun_mode:="${RERUN_MODE}" \
    -p rerun_path:="${RRD}" >"$LOG" 2>&1 &
NODE_PID=$!

# absolute deflections about the trim: --hold-end keeps the trim's at the end
"$PY" -m strainbeam_ros.node.motion_player --csv "${INPUTS}" --frame-id odom --hold-end \
    --duration "${DURATION}" --wait 60 --use-sim-time

rc=0
wait "$NODE_PID" || rc=$?
NODE_PID=""
cat "$LOG"
if [ "$rc" -ne 0 ]; then
    echo "demo: wing_node exited with $rc" >&2
    exit "$rc"
fi
if grep -q "below ground\|diverged" "$LOG"; then
    echo "demo: the flight was held (see the log above)" >&2
    exit 1
fi
if [ "$RERUN_MODE" = "save" ]; then
    "$PY" - "$RRD" <<'PYEOF'
import math
import sys
import numpy as np
import rerun as rr
path = sys.argv[1]
store = rr.chunk.RrdReader(path).stream().collect()
pos, quat = [], []
for chunk in store.stream():
    rb = chunk.to_record_batch()
    entity = (rb.schema.metadata or {}).get(b"rerun:entity_path", b"").decode()
    if entity != "/world/aircraft":
        continue
    for i, name in enumerate(rb.schema.names):
        if name.endswith("Transform3D:translation"):
            pos += [np.ravel(v) for v in rb.column(i).to_pylist() if v]
        if name.endswith("Transform3D:quaternion"):
            quat += [np.ravel(v) for v in rb.column(i).to_pylist() if v]
pos, quat = np.array(pos), np.array(quat)
if not len(pos):
    sys.exit(f"demo: {path}: no aircraft pose recorded")
x, y, z, w = quat.T
# base_link is FLU (REP-103): a rotation about +y lowers the nose, about +x
# lowers the right wing; printed as nose-up pitch and right-wing-down roll
pitch = -np.degrees(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1)))
roll = np.degrees(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)))
dist = float(np.hypot(np.ptp(pos[:, 0]), np.ptp(pos[:, 1])))
print(f"demo: {path}: {len(pos)} frames; flew {dist:.0f} m; altitude from "
      f"{pos[:, 2].min():.1f} to {pos[:, 2].max():.1f} m; pitch (nose up) from "
      f"{pitch.min():+.2f} to {pitch.max():+.2f} deg; roll (right wing down) from "
      f"{roll.min():+.2f} to {roll.max():+.2f} deg")
print(f"demo: view it with:  rerun {path}")
PYEOF
fi
