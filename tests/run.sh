#!/usr/bin/env bash
# THE test command: formatting, lints, every Rust test and every Python (rclpy) test.
# Everything that opens a DDS participant runs inside launch_scripts/isolated.sh, so no
# DDS packet leaves this machine.
#
#   tests/run.sh            everything
#   tests/run.sh --rust     Rust only (fmt, clippy, cargo test)
#   tests/run.sh --python   Python only (builds the release binaries it needs)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
want_rust=1
want_python=1
case "${1:-}" in
  --rust) want_python=0 ;;
  --python) want_rust=0 ;;
  "") ;;
  *) echo "usage: tests/run.sh [--rust|--python]" >&2; exit 2 ;;
esac

step() { printf '\n=== %s ===\n' "$*"; }
start=$(date +%s)

if [ "$want_rust" = 1 ]; then
  step "cargo fmt --check"
  cargo fmt --all -- --check
  step "cargo clippy -D warnings"
  cargo clippy --workspace --all-targets --locked -- -D warnings
  step "cargo clippy -D warnings, secure mode (hgq_node --features secure)"
  cargo clippy -p hgq_node --all-targets --locked --features secure -- -D warnings
  # Release: the Python half needs release binaries anyway, so the dependencies are
  # built once (at the cost of debug assertions in the tests).
  step "cargo test --release (inside isolated.sh)"
  launch_scripts/isolated.sh cargo test --release --workspace --locked
fi

if [ "$want_python" = 1 ]; then
  step "release binaries for the Python tests"
  cargo build --release --locked --workspace --bins --examples
  step "secure binaries (feature secure) for test_secure.py: launch_scripts/build_secure.sh"
  HGQ_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}" launch_scripts/build_secure.sh
  step "Python environment (tests/.venv, pinned in tests/requirements.txt)"
  tests/setup_venv.sh
  step "pytest with real rclpy (inside isolated.sh)"
  export HGQ_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
  # shellcheck disable=SC1091
  [ -f tests/env.sh ] && . tests/env.sh
  launch_scripts/isolated.sh tests/.venv/bin/python -m pytest -v -rA tests/python
fi

printf '\nall tests passed in %ss\n' "$(( $(date +%s) - start ))"
