#!/usr/bin/env bash
# make live-demo: the whole live system on this machine, then a report from what it published.
#
#   bash scripts/live_demo.sh [--overwrite] OUT [DURATION_S]
#
# Starts a roscore on a free port (/use_sim_time true), one `vinenav node` running the thesis'
# GPS filter, its VO filter and the fused filter (OUT/node_params.yaml: configs/thesis_ekf_gps,
# thesis_ekf_vo and fused in one YAML, the GPS filter alone publishing the transform, the two
# reading the late visual odometry rewinding for it; each filter publishes
# FILTER/odometry/filtered) with the wheel, GNSS and visual odometry in the same process
# (the tracker in its worker), `rosbag record` of the sensors (not the camera's images) and of
# what the node publishes, and `vinenav simulate --live` (preset $LIVE_PRESET, default
# thesis_straight) with the camera. The camera renders at a fraction of real time on 2 cores and
# in bursts (what follows a frame waits for it), so the simulator runs with `--rate auto`
# ($LIVE_RATE): it renders ahead and publishes on a /clock that advances evenly at the pace it
# measures itself delivering (at most real time); a fixed rate it cannot keep would make /clock
# jump, and the node's timers, under /use_sim_time, tick once per jump instead of once per
# period. When the simulation ends every process is stopped by its PID. Then the reports:
# `vinenav experiment` on the simulator's own bag OUT/sim (the messages it published, with the
# datum and landmark map ROS 1 topics do not carry: the offline pipeline, OUT/report), with each
# filter's live output from OUT/live.bag scored beside the offline filters as the estimates
# live_ekf_gps, live_ekf_vo and live_ekf_fused; and per filter FILTER, from the recording
# OUT/live.bag, `vinenav fuse` of the node's own recorded inputs (OUT/node/FILTER/offline_fuse.tum:
# what the node should have computed) and `vinenav evaluate` of the node's live
# FILTER/odometry/filtered ("live") and of that offline replay ("offline_fuse") against
# /ground_truth/odom (OUT/node/FILTER/report, OUT/node/FILTER/scores.json).
# DURATION_S (simulated; default the preset's) of 6 s at least: the simulated receiver reaches its
# first RTK fix at 5 s, and `vinenav fuse` refuses a recording without /odometry/gps.
# An OUT that exists is refused, unless --overwrite is given and an earlier live demo wrote it; it is
# then replaced once the new one is complete. A run that fails or is interrupted leaves no OUT (the
# tails of its logs go to stderr). Environment: PYTHON (default .venv/bin/python), LIVE_PRESET,
# LIVE_RATE (auto, or simulated seconds per wall second).
set -euo pipefail

OVERWRITE=0
if [ "${1:-}" = "--overwrite" ]; then OVERWRITE=1; shift; fi
OUT=${1:?usage: live_demo.sh [--overwrite] OUT [DURATION_S]}
DURATION=${2:-}
MARKER=live_demo.txt
PY=${PYTHON:-.venv/bin/python}
PRESET=${LIVE_PRESET:-thesis_straight}
RATE=${LIVE_RATE:-auto}
FILTERS=(thesis_ekf_gps thesis_ekf_vo fused_ekf)  # (the filter nodes of the three YAMLs)
OUTPUTS=("${FILTERS[@]/%//odometry/filtered}")
LABELS=(live_ekf_gps live_ekf_vo live_ekf_fused)  # (their names in the experiment report)
VO_HISTORY_S=1.0  # (seconds of history the filters reading odometry/vo keep: see below)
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

# The three filters in one YAML; one transform odom -> base_link, the GPS filter's. Live, the
# visual odometry reaches its filters late by its tracking time (the worker's 4 pending frames,
# 0.27 s, and up to 0.45 s of tracking seen on this loaded machine): the filters reading it keep
# $VO_HISTORY_S s of history and rewind for a late message (robot_localization's
# smooth_lagged_data) instead of fusing it into a newer state.
"$PY" - "$OUT/node_params.yaml" "$VO_HISTORY_S" "$CONFIGS"/{thesis_ekf_gps,thesis_ekf_vo,fused}.yaml <<'EOF'
import sys, yaml
merged = {}
for i, path in enumerate(sys.argv[3:]):
    with open(path) as f:
        nodes = yaml.safe_load(f)
    for name, node in nodes.items():
        assert name not in merged, name
        if i > 0:
            node["ros__parameters"].update(publish_tf=False, smooth_lagged_data=True,
                                           history_length=float(sys.argv[2]))
        merged[name] = node
with open(sys.argv[1], "w") as f:
    yaml.safe_dump(merged, f, sort_keys=False)
EOF
"$PY" -m vinenav node --params "$OUT/node_params.yaml" \
    --wheel-params "$CONFIGS/husky_wheel.yaml" --navsat-params "$CONFIGS/navsat_rtk.yaml" \
    --vo-params "$CONFIGS/husky_vo.yaml" >"$OUT/logs/node.log" 2>&1 &
PIDS+=($!)
# (Debian's recorder itself: the `rosbag record` wrapper fails on a SIGINT that bash's background
# jobs start with ignored, after forwarding it)
record=(/usr/lib/rosbag/record)
[ -x "${record[0]}" ] || record=(rosbag record)
"${record[@]}" -O "$OUT/live.bag" __name:=live_record \
    /wheel/joint_states /imu/data /gps/fix /scan /ground_truth/odom /tf_static /tf \
    /odometry/wheel /odometry/gps /odometry/vo /diagnostics \
    "${OUTPUTS[@]/#//}" \
    >"$OUT/logs/record.log" 2>&1 &
PIDS+=($!)
running() { local nodes; nodes=$(rosnode list 2>/dev/null) || return 1; grep -qx "$1" <<<"$nodes"; }
for node in /vinenav_node /live_record; do
    for _ in $(seq 300); do running "$node" && break; sleep 0.2; done
    running "$node" || { echo "live_demo: $node did not start (see $OUT/logs)" >&2; exit 1; }
done
# (the node subscribes once its visual odometry's worker has started)
subscribed() {  # (grep -q on a pipe could end rostopic early: SIGPIPE, under pipefail)
    local info; info=$(rostopic info "$1" 2>/dev/null) || return 1
    grep -q "^ \* /vinenav_node " <<<"$info"
}
ready=0
for _ in $(seq 600); do subscribed /camera/color/image_raw && { ready=1; break; }; sleep 0.2; done
[ "$ready" = 1 ] ||
    { echo "live_demo: /vinenav_node did not subscribe to the camera (see $OUT/logs)" >&2; exit 1; }

sim=("$PY" -m vinenav simulate --live --rate "$RATE" --preset "$PRESET" --camera
     --out "$OUT/sim")
[ -n "$DURATION" ] && sim+=(--duration "$DURATION")
"${sim[@]}" 2>&1 | tee "$OUT/logs/simulate.log"
sleep 1  # (wall time for the last estimates to reach the recorder)
stop_all

experiment=("$PY" -m vinenav experiment --bag "$OUT/sim" --robot husky_sim --out "$OUT/report")
for i in "${!FILTERS[@]}"; do
    experiment+=(--set "estimates.${LABELS[i]}.file=$OUT/live.bag"
                 --set "estimates.${LABELS[i]}.topic=/${FILTERS[i]}/odometry/filtered")
done
"${experiment[@]}"
for filter in "${FILTERS[@]}"; do
    mkdir -p "$OUT/node/$filter"
    "$PY" -m vinenav fuse "$OUT/live.bag" --params "$OUT/node_params.yaml" --node "$filter" \
        --tum "$OUT/node/$filter/offline_fuse.tum"
    "$PY" -m vinenav evaluate "$OUT/live.bag" "$OUT/live.bag" "$OUT/node/$filter/offline_fuse.tum" \
        --ref-topic /ground_truth/odom --topic "/$filter/odometry/filtered" --align posyaw \
        --out "$OUT/node/$filter/report" --json "$OUT/node/$filter/scores.json"
done
echo "written by scripts/live_demo.sh (preset $PRESET, rate $RATE)" >"$OUT/$MARKER"
DONE=1
echo "live_demo: report $OUT/report/index.html; each filter's live estimate" \
     "$OUT/node/FILTER/report/index.html (FILTER: ${FILTERS[*]})"
