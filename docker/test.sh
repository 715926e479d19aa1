#!/usr/bin/env bash
# Build the image offline and run the suite in it; exit non-zero on any failure.
# Not part of CI (tests/run.sh and .ci/run do not call it).
#
#   docker/test.sh [--no-build]
#
# 1. docker/build.sh (vendored crates, wheelhouse, bases, build with the network off);
#    prints the time it took and the image size.
# 2. docker/run.sh: in one container with --network none, launch_scripts/sim.sh runs
#    the mission on paper_2d (--rtf $HGQ_TEST_RTF, default 2) while docker/echo_path.py
#    (rclpy from the wheelhouse) waits for /hgq/path. Checks: only a loopback in the
#    container, the echo got a path, sim.sh exited 0 (goal reached).
# 3. docker/compose.yaml, if docker compose or podman-compose is there: the echo
#    service gets /hgq/path from the hgq service (one private network namespace).
# 4. Removes dangling images (`image prune`).
set -euo pipefail
HGQ_SCRIPT=test.sh
# shellcheck source=docker/lib.sh
. "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/lib.sh"
hgq_pick_engine

passed=0
failed=0
check() {  # check NAME CONDITION-EXIT-CODE
    if [[ "$2" == 0 ]]; then
        echo "test.sh: PASS $1"; passed=$((passed + 1))
    else
        echo "test.sh: FAIL $1" >&2; failed=$((failed + 1))
    fi
}
t0=$SECONDS

if [[ "${1:-}" != "--no-build" ]]; then
    rc=0
    "$HGQ_DOCKER_DIR/build.sh" || rc=$?
    build_s=$((SECONDS - t0))
    check "docker/build.sh (${build_s} s)" "$rc"
    if [[ "$rc" != 0 ]]; then
        echo "test.sh: $passed passed, $failed failed"
        exit 1
    fi
fi
size="$(eng image inspect --format '{{.Size}}' "$HGQ_IMAGE")"
echo "test.sh: image $HGQ_IMAGE: $((size / 1000000)) MB"

out="$(mktemp /tmp/hgq-docker-test.XXXXXX)"
rtf="${HGQ_TEST_RTF:-2}"
t_run=$SECONDS
rc=0
# Everything below runs inside one container (one private network namespace).
# shellcheck disable=SC2016  # expanded inside the container
"$HGQ_DOCKER_DIR/run.sh" -- bash -c '
    set -u
    echo "links: $(ip -o link show | awk -F": " "{print \$2}" | tr "\n" " ")"
    others=0; ip -o link show | grep -v ": lo:" | grep -q . && others=1
    /hgq/launch_scripts/sim.sh --rtf '"$rtf"' --timeout 600 &
    sim=$!
    echo_rc=0; python3 /hgq/docker/echo_path.py --timeout 120 || echo_rc=$?
    sim_rc=0; wait "$sim" || sim_rc=$?
    echo "result: others=$others echo=$echo_rc sim=$sim_rc"
' 2>&1 | tee "$out" || rc=$?
run_s=$((SECONDS - t_run))
result="$(sed -n 's/^result: //p' "$out" | tail -n 1)"
check "docker/run.sh exit status ($run_s s)" "$rc"
c=0; [[ "$result" == *others=0* ]] || c=1
check "only a loopback in the container" "$c"
c=0; [[ "$result" == *echo=0* ]] && grep -q '^/hgq/path: [1-9][0-9]* poses' "$out" || c=1
check "rclpy echo of /hgq/path in the container" "$c"
c=0; [[ "$result" == *sim=0* ]] && grep -q 'sim.sh: goal reached' "$out" || c=1
check "sim.sh reached the goal (exit 0)" "$c"
rm -f "$out"

# docker/compose.yaml, where a compose tool is at hand (docker compose, podman-compose):
# `up --exit-code-from echo` is 0 once echo got the path; hgq is stopped then.
compose=()
if [[ "$HGQ_ENGINE" == docker ]] && docker compose version >/dev/null 2>&1; then
    compose=(docker compose)
elif [[ "$HGQ_ENGINE" == podman ]] && command -v podman-compose >/dev/null 2>&1; then
    compose=(podman-compose)
    [[ -n "${HGQ_PODMAN_ARGS:-}" ]] && compose+=(--podman-args "$HGQ_PODMAN_ARGS")
fi
if [[ ${#compose[@]} -gt 0 ]]; then
    out="$(mktemp /tmp/hgq-docker-test.XXXXXX)"
    proj="hgq-test-$$"
    rc=0
    timeout 300 "${compose[@]}" -p "$proj" -f "$HGQ_DOCKER_DIR/compose.yaml" up --exit-code-from echo \
        >"$out" 2>&1 || rc=$?
    "${compose[@]}" -p "$proj" -f "$HGQ_DOCKER_DIR/compose.yaml" down >/dev/null 2>&1 || true
    c=0; [[ "$rc" == 0 ]] && grep -q '/hgq/path: [1-9][0-9]* poses' "$out" || c=1
    [[ "$c" == 0 ]] || tail -n 30 "$out" >&2
    check "compose: echo got /hgq/path from hgq (${compose[*]})" "$c"
    rm -f "$out"
else
    echo "test.sh: compose: skipped (no docker compose or podman-compose)"
fi

eng image prune -f >/dev/null 2>&1 || true
echo "test.sh: total $((SECONDS - t0)) s"
echo "test.sh: $passed passed, $failed failed"
[[ "$failed" == 0 ]]
