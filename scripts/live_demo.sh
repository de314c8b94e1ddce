#!/usr/bin/env bash
# make live-demo: the whole live system on this machine, then a report from what it published.
#
#   bash scripts/live_demo.sh [--overwrite] OUT [DURATION_S]
#
# Starts a roscore on a free port (/use_sim_time true), `vinenav node` (the thesis' GPS filter with
# its wheel and GNSS odometry in the same process), `rosbag record` of the sensors and of what the
# node publishes, and `vinenav simulate --live` (preset $LIVE_PRESET, default thesis_straight;
# camera off: it renders at about a quarter of real time here, and the GPS filter does not read
# odometry/vo; tests/ros1/test_node_vo.py runs the node's visual odometry). When the simulation ends
# every process is stopped by its PID. Then the reports: `vinenav experiment` on the simulator's own
# bag OUT/sim (the messages it published, with the datum and landmark map ROS 1 topics do not carry:
# the offline pipeline, OUT/report), with the node's live /odometry/filtered from OUT/live.bag
# scored beside the offline filters as the estimate `vinenav_node`; from the recording
# OUT/live.bag, `vinenav fuse` of the node's own inputs (OUT/offline_fuse.tum: what the node should
# have computed) and `vinenav evaluate` of the node's live /odometry/filtered ("live") and of that
# offline replay ("offline_fuse") against
# /ground_truth/odom (OUT/node_report, OUT/node.json).
# DURATION_S (simulated; default the preset's) of 6 s at least: the simulated receiver reaches its
# first RTK fix at 5 s, and `vinenav fuse` refuses a recording without /odometry/gps.
# An OUT that exists is refused, unless --overwrite is given and an earlier live demo wrote it; it is
# then replaced once the new one is complete. A run that fails or is interrupted leaves no OUT (the
# tails of its logs go to stderr). Environment: PYTHON (default .venv/bin/python), LIVE_PRESET,
# LIVE_RATE.
set -euo pipefail

OVERWRITE=0
if [ "${1:-}" = "--overwrite" ]; then OVERWRITE=1; shift; fi
OUT=${1:?usage: live_demo.sh [--overwrite] OUT [DURATION_S]}
DURATION=${2:-}
MARKER=live_demo.txt
PY=${PYTHON:-.venv/bin/python}
PRESET=${LIVE_PRESET:-thesis_straight}
RATE=${LIVE_RATE:-1}
CONFIGS=$("$PY" -c 'import vinenav, pathlib; print(pathlib.Path(vinenav.__file__).parent / "configs")')

OLD=""
if [ -e "$OUT" ] || [ -L "$OUT" ]; then
    if [ "$OVERWRITE" != 1 ] || [ ! -f "$OUT/$MARKER" ]; then
        echo "live_demo: $OUT exists: give a new folder (--overwrite replaces one an earlier" \
             "live demo wrote)" >&2
        exit 2
    fi
    OLD="$(dirname "$OUT")/.$(basename "$OUT").$$.old"
    mv "$OUT" "$OLD"
fi
mkdir -p "$OUT/logs"
PORT=$("$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$PORT" ROS_HOSTNAME=127.0.0.1
export ROS_HOME="$OUT/logs" ROS_LOG_DIR="$OUT/logs" PYTHONUNBUFFERED=1
unset ROS_NAMESPACE

PIDS=()
stop() {  # SIGINT to one PID (as ROS stops a node), then SIGTERM, then SIGKILL after a while
    local pid=$1
    kill -INT "$pid" 2>/dev/null || return 0
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.1; done
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || return 0; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
}
stop_all() {
    local i
    for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do stop "${PIDS[i]}"; done
    PIDS=()
}
DONE=0
finish() {  # on the way out: stop what runs; an unfinished OUT goes, an older one comes back
    stop_all
    if [ "$DONE" = 1 ]; then
        [ -z "$OLD" ] || rm -rf "$OLD"
        return
    fi
    for log in "$OUT"/logs/*.log; do
        [ -f "$log" ] && { echo "--- $log"; tail -n 20 "$log"; } >&2
    done
    rm -rf "$OUT"
    [ -z "$OLD" ] || mv "$OLD" "$OUT"
}
trap finish EXIT
trap 'exit 130' INT TERM HUP

roscore -p "$PORT" >"$OUT/logs/roscore.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 300); do rosparam set /use_sim_time true 2>/dev/null && break; sleep 0.1; done
rosparam get /use_sim_time >/dev/null

"$PY" -m vinenav node --params "$CONFIGS/thesis_ekf_gps.yaml" \
    --wheel-params "$CONFIGS/husky_wheel.yaml" --navsat-params "$CONFIGS/navsat_rtk.yaml" \
    >"$OUT/logs/node.log" 2>&1 &
PIDS+=($!)
# (Debian's recorder itself: the `rosbag record` wrapper fails on a SIGINT that bash's background
# jobs start with ignored, after forwarding it)
record=(/usr/lib/rosbag/record)
[ -x "${record[0]}" ] || record=(rosbag record)
"${record[@]}" -O "$OUT/live.bag" __name:=live_record \
    /wheel/joint_states /imu/data /gps/fix /scan /ground_truth/odom /tf_static /tf \
    /odometry/wheel /odometry/gps /odometry/filtered /diagnostics \
    >"$OUT/logs/record.log" 2>&1 &
PIDS+=($!)
running() { local nodes; nodes=$(rosnode list 2>/dev/null) || return 1; grep -qx "$1" <<<"$nodes"; }
for node in /vinenav_node /live_record; do
    for _ in $(seq 300); do running "$node" && break; sleep 0.2; done
    running "$node" || { echo "live_demo: $node did not start (see $OUT/logs)" >&2; exit 1; }
done

sim=("$PY" -m vinenav simulate --live --rate "$RATE" --preset "$PRESET" --no-camera
     --out "$OUT/sim")
[ -n "$DURATION" ] && sim+=(--duration "$DURATION")
"${sim[@]}" 2>&1 | tee "$OUT/logs/simulate.log"
sleep 1  # (wall time for the last estimates to reach the recorder)
stop_all

"$PY" -m vinenav experiment --bag "$OUT/sim" --robot husky_sim --out "$OUT/report" \
    --set "estimates.vinenav_node.file=$OUT/live.bag" \
    --set estimates.vinenav_node.topic=/odometry/filtered
"$PY" -m vinenav fuse "$OUT/live.bag" --params "$CONFIGS/thesis_ekf_gps.yaml" \
    --tum "$OUT/offline_fuse.tum"
"$PY" -m vinenav evaluate "$OUT/live.bag" "$OUT/live.bag" "$OUT/offline_fuse.tum" \
    --ref-topic /ground_truth/odom --topic /odometry/filtered --align posyaw \
    --out "$OUT/node_report" --json "$OUT/node.json"
echo "written by scripts/live_demo.sh (preset $PRESET, rate $RATE)" >"$OUT/$MARKER"
DONE=1
echo "live_demo: report $OUT/report/index.html; the node's live estimate $OUT/node_report/index.html"
