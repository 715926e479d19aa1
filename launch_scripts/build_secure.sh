#!/usr/bin/env bash
# Build the secure variant of the suite (cargo feature `secure`: DDS Security through
# RustDDS, which links the system's OpenSSL) and put its binaries in
# $TARGET/release/secure/: auv_sim obstacle_sensor block_planner path_selector
# hgq_record hgq_monitor, and the test participant examples/forger.
#
#   launch_scripts/build_secure.sh        (TARGET: $HGQ_TARGET_DIR, $CARGO_TARGET_DIR or ./target)
#
# It builds in the same target directory as the default build (the dependencies
# without OpenSSL are shared), so cargo first writes the secure binaries over
# target/release/<bin>; they are copied to release/secure/ and the default ones put
# back (`cargo build --release $HGQ_RESTORE_ARGS`, default `--workspace --bins
# --examples` as tests/run.sh builds: a no-op that relinks the cached default
# binaries, or builds them when they were never built). Needs libssl-dev and pkg-config: installed with apt-get
# when missing and running as root, else a clear error.
set -euo pipefail

ROOT="$(cd "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/.." && pwd)"
die() { echo "build_secure.sh: $*" >&2; exit 1; }
target="${HGQ_TARGET_DIR:-${CARGO_TARGET_DIR:-$ROOT/target}}"

if ! command -v pkg-config >/dev/null || ! pkg-config --exists openssl; then
    if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null; then
        echo "build_secure.sh: installing libssl-dev and pkg-config (OpenSSL for RustDDS security)"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libssl-dev pkg-config
    else
        die "OpenSSL headers not found: install libssl-dev and pkg-config (apt-get install libssl-dev pkg-config)"
    fi
fi

locked=()
[[ "${HGQ_CARGO_LOCKED:-1}" == 1 ]] && locked=(--locked)
pkgs=(-p auv_sim -p obstacle_sensor -p block_planner -p path_selector -p hgq_record -p hgq_node)
bins=(auv_sim obstacle_sensor block_planner path_selector hgq_record hgq_monitor)
cd "$ROOT"
CARGO_TARGET_DIR="$target" cargo build --release "${locked[@]}" "${pkgs[@]}" --features secure \
    --bins --example forger
mkdir -p "$target/release/secure"
for b in "${bins[@]}"; do
    cp -f "$target/release/$b" "$target/release/secure/$b"
done
cp -f "$target/release/examples/forger" "$target/release/secure/forger"
# The default binaries back in release/, with the caller's own build command (the
# same packages and targets, so cargo only relinks what it has cached).
read -r -a restore <<<"${HGQ_RESTORE_ARGS:---workspace --bins --examples}"
CARGO_TARGET_DIR="$target" cargo build --release "${locked[@]}" "${restore[@]}"
echo "build_secure.sh: secure binaries in $target/release/secure"
