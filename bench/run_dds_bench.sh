#!/usr/bin/env bash
# Reruns the DDS benchmark (docs/dds_bench.md): builds the release path_pub /
# path_sub examples, makes sure tests/.venv exists (real Jazzy rclpy,
# rmw_fastrtps_cpp) and runs bench/dds_bench.py inside ONE
# launch_scripts/isolated.sh, so every publisher and subscriber shares one
# private loopback-only network namespace and no DDS packet leaves the machine.
#
#   bench/run_dds_bench.sh                         # defaults, JSON to docs/dds_bench.json
#   bench/run_dds_bench.sh --samples 100 --json /tmp/b.json   # any dds_bench.py flags
#
# PYTHON=/path/to/python overrides the interpreter for the rclpy side (default
# tests/.venv/bin/python).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD

cargo build --release --locked -p hgq_node --example path_pub --example path_sub
target="${CARGO_TARGET_DIR:-$ROOT/target}"
if [[ -z "${PYTHON:-}" ]]; then
    tests/setup_venv.sh
    PYTHON="$ROOT/tests/.venv/bin/python"
fi

args=("$@")
if [[ " ${args[*]-} " != *" --json "* ]]; then
    args+=(--json docs/dds_bench.json)
fi
exec launch_scripts/isolated.sh "$PYTHON" bench/dds_bench.py \
    --bin-dir "$target/release/examples" --python "$PYTHON" "${args[@]}"
