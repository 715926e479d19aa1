#!/usr/bin/env bash
# Run the hgq suite on a scenario and report how the mission ended.
#
#   launch_scripts/sim.sh [--scenario FILE] [--rtf X] [--isolated] [--no-sim]
#                         [--forever] [--timeout S] [--record DIR]
#                         [--namespace NS] [--no-clock] [--secure] [--keystore DIR]
#
#   --scenario FILE  scenario YAML (default launch_scripts/scenarios/paper_2d.yaml;
#                    relative to the working directory, else to the repository)
#   --rtf X          real-time factor of auv_sim (default 1.0; 5 = five times faster)
#   --isolated       re-run inside launch_scripts/isolated.sh (loopback-only netns)
#   --no-sim         start only block_planner and path_selector (+ the monitor), for a
#                    real driver publishing /auv/odom and /sonar/detections; wall time
#   --forever        keep running after the verdict until Ctrl-C
#   --timeout S      mission time limit in (sim) seconds (default 600; 0 = none)
#   --record DIR     also run hgq_record: every topic into DIR/hgq-<date>.mcap
#                    (MCAP, ROS 2 profile; `hgq replay FILE --check` replays it)
#   --namespace NS   every node under NS (`-r __ns:=NS`): one vehicle's topics,
#                    action and service; /clock, /tf, /diagnostics stay global
#   --no-clock       auv_sim publishes no /clock and follows the one already
#                    published (a second vehicle: `--namespace /auv2 --no-clock`)
#   --secure         DDS Security: the secure build (launch_scripts/build_secure.sh),
#                    every node in its enclave of the keystore (made if missing)
#   --keystore DIR   the keystore for --secure (default ./keystore; README "Secure mode")
#
# Builds the release binaries first (`cargo build --release --bins`) unless
# HGQ_PREBUILT=1; binaries come from $HGQ_TARGET_DIR, $CARGO_TARGET_DIR or ./target.
# Starts auv_sim, obstacle_sensor, block_planner and path_selector (a planner
# whose binary is not built is skipped with a warning), each logging to
# $HGQ_LOG_DIR (default log/sim-<date>/<node>.log), with
#   --ros-args --params-file launch_scripts/params/default.yaml
#              -p scenario:=<abs path> -p use_sim_time:=true   (+ real_time_factor for auv_sim)
# and runs hgq_monitor in the foreground for progress and verdict.
#
# Exit status: hgq_monitor's (0 goal reached, 2 unreachable, 3 collision,
# 4 timeout, 5 no data; see crates/hgq_node/src/bin/hgq_monitor.rs), 6 when a node
# died, 1 on a usage or build error, 130/143 on SIGINT/SIGTERM. Every process it
# started is stopped on exit (SIGTERM, then SIGKILL after 5 s).
set -euo pipefail

ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
ORIG_ARGS=("$@")

usage() { sed -n '2,26p' "$0" | sed 's/^# \{0,1\}//'; }
die() { echo "sim.sh: $*" >&2; exit 1; }

scenario="launch_scripts/scenarios/paper_2d.yaml"
rtf="1.0"
isolated=0
no_sim=0
forever=0
timeout_s="600"
record_dir=""
namespace=""
no_clock=0
secure=0
keystore=""
while [[ $# -gt 0 ]]; do
    case "$1" in
        --scenario) [[ $# -ge 2 ]] || die "--scenario needs a file"; scenario="$2"; shift 2 ;;
        --rtf) [[ $# -ge 2 ]] || die "--rtf needs a number"; rtf="$2"; shift 2 ;;
        --timeout) [[ $# -ge 2 ]] || die "--timeout needs seconds"; timeout_s="$2"; shift 2 ;;
        --record) [[ $# -ge 2 ]] || die "--record needs a directory"; record_dir="$2"; shift 2 ;;
        --namespace) [[ $# -ge 2 ]] || die "--namespace needs a name"; namespace="$2"; shift 2 ;;
        --no-clock) no_clock=1; shift ;;
        --secure) secure=1; shift ;;
        --keystore) [[ $# -ge 2 ]] || die "--keystore needs a directory"; keystore="$2"; shift 2 ;;
        --isolated) isolated=1; shift ;;
        --no-sim) no_sim=1; shift ;;
        --forever) forever=1; shift ;;
        -h|--help) usage; exit 0 ;;
        *) usage >&2; die "unknown argument: $1" ;;
    esac
done
is_number() { [[ "$1" =~ ^[0-9]+([.][0-9]*)?$|^[.][0-9]+$ ]]; }
is_number "$rtf" || die "--rtf wants a positive number, got '$rtf'"
[[ "$rtf" =~ [1-9] ]] || die "--rtf must be > 0"
is_number "$timeout_s" || die "--timeout wants seconds, got '$timeout_s'"
if [[ -n "$namespace" ]]; then
    [[ "$namespace" =~ ^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$ ]] ||
        die "--namespace wants a ROS namespace like /auv1, got '$namespace'"
    [[ "$namespace" == /* ]] || namespace="/$namespace"
    [[ -z "$record_dir" ]] || die "--record records the root names; it does not combine with --namespace"
fi

if [[ "$isolated" == 1 && "${HGQ_ISOLATED:-}" != "1" ]]; then
    exec "$ROOT/launch_scripts/isolated.sh" "$(readlink -f "$0")" "${ORIG_ARGS[@]}"
fi

# The scenario as an absolute path, so every node reads the same file.
if [[ "$scenario" != /* ]]; then
    if [[ -f "$PWD/$scenario" ]]; then scenario="$PWD/$scenario"; else scenario="$ROOT/$scenario"; fi
fi
[[ -f "$scenario" ]] || die "scenario not found: $scenario"

target="${HGQ_TARGET_DIR:-${CARGO_TARGET_DIR:-$ROOT/target}}"
bin="$target/release"
if [[ "${HGQ_PREBUILT:-}" != "1" ]]; then
    echo "sim.sh: building release binaries (HGQ_PREBUILT=1 skips this)"
    (cd "$ROOT" && CARGO_TARGET_DIR="$target" cargo build --release --bins) || die "build failed"
    if [[ "$secure" == 1 ]]; then
        HGQ_TARGET_DIR="$target" HGQ_CARGO_LOCKED=0 HGQ_RESTORE_ARGS="--bins" \
            "$ROOT/launch_scripts/build_secure.sh" ||
            die "secure build failed"
    fi
fi
[[ "$secure" == 1 ]] && bin="$target/release/secure"
[[ -x "$bin/hgq_monitor" ]] || die "hgq_monitor not built in $bin"

if [[ "$secure" == 1 ]]; then
    [[ -n "$keystore" ]] || keystore="$ROOT/keystore"
    if [[ ! -d "$keystore/enclaves" ]]; then
        echo "sim.sh: making the keystore $keystore"
        ks_args=()
        [[ -n "$namespace" ]] && ks_args=(--namespace "$namespace")
        "$ROOT/launch_scripts/make_keystore.sh" "${ks_args[@]}" "$keystore" || die "keystore failed"
    fi
    keystore="$(cd "$keystore" && pwd)"
    for n in auv_sim obstacle_sensor block_planner path_selector hgq_monitor; do
        [[ -d "$keystore/enclaves${namespace}/$n" ]] ||
            die "keystore $keystore has no enclave ${namespace}/$n (make_keystore.sh --namespace ${namespace:-/} makes one)"
    done
    export ROS_SECURITY_ENABLE=true ROS_SECURITY_KEYSTORE="$keystore" ROS_SECURITY_STRATEGY=Enforce
    unset ROS_SECURITY_ENCLAVE_OVERRIDE
    echo "sim.sh: secure mode, keystore $keystore"
elif [[ -n "$keystore" ]]; then
    die "--keystore needs --secure"
fi

logdir="${HGQ_LOG_DIR:-$ROOT/log/sim-$(date +%Y%m%d-%H%M%S)}"
mkdir -p "$logdir"
echo "sim.sh: scenario $scenario, rtf $rtf, logs in $logdir"

params="$ROOT/launch_scripts/params/default.yaml"
sim_time=true
[[ "$no_sim" == 1 ]] && sim_time=false
common=(--ros-args --params-file "$params" -p "scenario:=$scenario" -p "use_sim_time:=$sim_time")
ns_args=()
[[ -n "$namespace" ]] && ns_args=(-r "__ns:=$namespace")
common+=("${ns_args[@]}")
clock_args=()
[[ "$no_clock" == 1 ]] && clock_args=(-p "publish_clock:=false")

pids=()
names=()
cleanup() {
    trap - EXIT INT TERM
    local i
    for i in "${!pids[@]}"; do
        kill -TERM "${pids[$i]}" 2>/dev/null || true
    done
    local deadline=$((SECONDS + 5))
    for i in "${!pids[@]}"; do
        while kill -0 "${pids[$i]}" 2>/dev/null && [[ $SECONDS -lt $deadline ]]; do sleep 0.1; done
        if kill -0 "${pids[$i]}" 2>/dev/null; then
            echo "sim.sh: ${names[$i]} did not stop; killing it" >&2
            kill -KILL "${pids[$i]}" 2>/dev/null || true
        fi
        wait "${pids[$i]}" 2>/dev/null || true
    done
}
trap cleanup EXIT
trap 'echo "sim.sh: interrupted"; cleanup; exit 130' INT
trap 'echo "sim.sh: terminated"; cleanup; exit 143' TERM

start() {  # start NAME CMD...: background, output to $logdir/NAME.log
    local name="$1"; shift
    "$@" >"$logdir/$name.log" 2>&1 &
    pids+=("$!")
    names+=("$name")
    echo "sim.sh: started $name (pid $!, log $logdir/$name.log)"
}

if [[ -n "$record_dir" ]]; then
    [[ -x "$bin/hgq_record" ]] || die "hgq_record not built in $bin"
    mkdir -p "$record_dir" || die "cannot create $record_dir"
    recording="$(cd "$record_dir" && pwd)/hgq-$(date +%Y%m%d-%H%M%S).mcap"
    [[ "$secure" == 0 || -d "$keystore/enclaves/hgq_record" ]] || die "keystore has no enclave /hgq_record"
    start hgq_record "$bin/hgq_record" -o "$recording" --ros-args -p "use_sim_time:=$sim_time"
    echo "sim.sh: recording to $recording"
    # Let its readers be discovered before the first message goes out.
    sleep 1
fi
if [[ "$no_sim" == 0 ]]; then
    for n in auv_sim obstacle_sensor; do
        [[ -x "$bin/$n" ]] || die "$n not built in $bin"
    done
    # Recording: the simulation holds 2 s, so the recorder has matched every
    # node's writers before the first odometry and /clock.
    delay_args=()
    [[ -n "$record_dir" ]] && delay_args=(-p "start_delay_s:=2.0")
    start auv_sim "$bin/auv_sim" "${common[@]}" -p "real_time_factor:=$rtf" "${clock_args[@]}" "${delay_args[@]}"
    start obstacle_sensor "$bin/obstacle_sensor" "${common[@]}"
fi
planners=0
for n in block_planner path_selector; do
    if [[ -x "$bin/$n" ]]; then
        start "$n" "$bin/$n" "${common[@]}"
        planners=$((planners + 1))
    else
        echo "sim.sh: warning: $n not built in $bin; not started" >&2
    fi
done
[[ "$no_sim" == 0 || "$planners" -gt 0 ]] || die "--no-sim and no planner built: nothing to run"

monitor_args=(--timeout-s "$timeout_s")
# The scenario's goal for the distance shown (flow style `goal: [x, y(, z)]`); the
# monitor otherwise takes the last pose of /hgq/path.
goal="$(sed -n 's/^goal:[[:space:]]*\[\([^]]*\)\].*/\1/p' "$scenario" | tr -d ' ' | head -n 1)"
[[ -n "$goal" ]] && monitor_args+=(--goal "$goal")
[[ "$forever" == 1 ]] && monitor_args+=(--forever)
"$bin/hgq_monitor" "${monitor_args[@]}" --ros-args -p "use_sim_time:=$sim_time" "${ns_args[@]}" &
monitor=$!
pids+=("$monitor")
names+=("hgq_monitor")

# Wait for the monitor's verdict, or for a node to die first.
while true; do
    if ! kill -0 "$monitor" 2>/dev/null; then
        code=0
        wait "$monitor" || code=$?
        if [[ "$code" == 0 ]]; then
            echo "sim.sh: goal reached"
        else
            echo "sim.sh: mission failed (hgq_monitor exit $code)" >&2
        fi
        exit "$code"
    fi
    for i in "${!pids[@]}"; do
        pid="${pids[$i]}"
        [[ "$pid" == "$monitor" ]] && continue
        if ! kill -0 "$pid" 2>/dev/null; then
            code=0
            wait "$pid" || code=$?
            echo "sim.sh: node ${names[$i]} died (exit $code); last lines of $logdir/${names[$i]}.log:" >&2
            tail -n 15 "$logdir/${names[$i]}.log" >&2 || true
            exit 6
        fi
    done
    sleep 0.5
done
