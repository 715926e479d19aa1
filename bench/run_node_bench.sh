#!/usr/bin/env bash
# Node-suite measurements (bench/node_bench.py): builds the release binaries, then
# runs the benchmark inside launch_scripts/isolated.sh (no DDS packet leaves the
# machine). Arguments go to node_bench.py, e.g.
#
#   bench/run_node_bench.sh --json docs/node_bench.json
#
# HGQ_PREBUILT=1 skips the build; binaries come from $HGQ_TARGET_DIR,
# $CARGO_TARGET_DIR or ./target; the Python with rclpy is $HGQ_PYTHON (default
# tests/.venv/bin/python, else /work/venv/bin/python, else python3).
set -euo pipefail
ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
cd "$ROOT"
target="${HGQ_TARGET_DIR:-${CARGO_TARGET_DIR:-$ROOT/target}}"
if [[ "${HGQ_PREBUILT:-}" != "1" ]]; then
    CARGO_TARGET_DIR="$target" cargo build --release --bins
fi
py="${HGQ_PYTHON:-}"
if [[ -z "$py" ]]; then
    for c in tests/.venv/bin/python /work/venv/bin/python python3; do
        if command -v "$c" >/dev/null 2>&1; then py="$c"; break; fi
    done
fi
exec launch_scripts/isolated.sh env HGQ_TARGET_DIR="$target" "$py" bench/node_bench.py "$@"
