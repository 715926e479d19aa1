#!/usr/bin/env bash
# Run the hgq image: launch_scripts/sim.sh inside, in a private network namespace.
#
#   docker/run.sh [SIM.SH OPTIONS...]     e.g. docker/run.sh --rtf 5, docker/run.sh --forever
#   docker/run.sh -- CMD [ARGS...]        another command in the image, e.g.
#                                         docker/run.sh -- bash -c 'launch_scripts/sim.sh --forever &
#                                                         sleep 5; python3 docker/echo_path.py'
#
# The container gets `--network none` (only a loopback: no DDS packet leaves it) and
# NET_ADMIN in that namespace, which the entrypoint needs to enable multicast on `lo`
# (with HGQ_NETWORK set to anything else, no NET_ADMIN and the entrypoint changes nothing).
# Exit status: sim.sh's (0 at the goal; see launch_scripts/sim.sh).
#
# Environment:
#   HGQ_NETWORK=none       the container's network (`host` on a vessel whose driver and
#                          sonar publish on the vehicle's network; then DDS is on that net)
#   HGQ_RUN_ARGS="..."     more options for `run` (e.g. "--name hgq -v $PWD/log:/hgq/log")
#   ROS_DOMAIN_ID          passed into the container when set
#   HGQ_IMAGE, HGQ_ENGINE, HGQ_PODMAN_ARGS: see docker/lib.sh
set -euo pipefail
HGQ_SCRIPT=run.sh
# shellcheck source=docker/lib.sh
. "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/lib.sh"
hgq_pick_engine
hgq_image_exists "$HGQ_IMAGE" || hgq_die "no image $HGQ_IMAGE; run docker/build.sh first"

if [[ "${1:-}" == "--" ]]; then
    shift
    [[ $# -gt 0 ]] || hgq_die "-- needs a command"
    cmd=("$@")
else
    cmd=(/hgq/launch_scripts/sim.sh "$@")
fi

net="${HGQ_NETWORK:-none}"
opts=(--rm --network "$net")
# NET_ADMIN only for the container's own namespace; not with the host's network.
[[ "$net" == none ]] && opts+=(--cap-add NET_ADMIN)
[[ -t 0 && -t 1 ]] && opts+=(-it)
[[ -n "${ROS_DOMAIN_ID:-}" ]] && opts+=(-e "ROS_DOMAIN_ID=$ROS_DOMAIN_ID")
# shellcheck disable=SC2206  # word splitting of the option list is intended
[[ -n "${HGQ_RUN_ARGS:-}" ]] && opts+=(${HGQ_RUN_ARGS})
exec "$HGQ_ENGINE" "${HGQ_ENGINE_ARGS[@]}" run "${opts[@]}" "$HGQ_IMAGE" "${cmd[@]}"
