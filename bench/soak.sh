#!/usr/bin/env bash
# A soak of the running suite (bench/soak.py): N minutes (default 30) of missions back
# to back on bench/soak_2d.yaml with random goals and spawns and one SIGKILL + restart
# of each node, RSS and CPU sampled from /proc; writes soak.json, samples.csv and
# soak.png to --out (default /tmp/hgq-soak-<time>). Runs inside
# launch_scripts/isolated.sh (no DDS packet leaves the machine). Not part of CI.
#
#   bench/soak.sh                      # 30 minutes, real time
#   bench/soak.sh --minutes 1          # smoke mode (kills at 18, 27, 36, 45 s)
#   bench/soak.sh --json docs/soak.json --png docs/img/soak.png
#
# HGQ_PREBUILT=1 skips the build; binaries come from $HGQ_TARGET_DIR,
# $CARGO_TARGET_DIR or ./target; the Python with rclpy (and matplotlib, for the plot)
# is $HGQ_PYTHON (default tests/.venv/bin/python; tests/setup_venv.sh makes it).
set -euo pipefail
ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
cd "$ROOT"
target="${HGQ_TARGET_DIR:-${CARGO_TARGET_DIR:-$ROOT/target}}"
if [[ "${HGQ_PREBUILT:-}" != "1" ]]; then
    CARGO_TARGET_DIR="$target" cargo build --release --bins
fi
py="${HGQ_PYTHON:-}"
if [[ -z "$py" ]]; then
    for c in tests/.venv/bin/python python3; do
        if command -v "$c" >/dev/null 2>&1; then py="$c"; break; fi
    done
fi
exec launch_scripts/isolated.sh env HGQ_TARGET_DIR="$target" "$py" bench/soak.py "$@"
