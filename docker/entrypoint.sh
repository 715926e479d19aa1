#!/usr/bin/env bash
# Entrypoint of the hgq image: run CMD... (default launch_scripts/sim.sh).
#
# In a private network namespace (`--network none`: only `lo`), DDS discovery needs
# multicast on the loopback, as launch_scripts/isolated.sh sets it up on the host:
# `lo` multicast on and a 224.0.0.0/4 route to it. That needs the NET_ADMIN
# capability inside the container (`--cap-add NET_ADMIN`; it acts on the container's
# own namespace only). HGQ_ISOLATED=1 is then exported, so sim.sh --isolated and the
# rclpy tests do not try `unshare` (a container may not).
# With other interfaces (e.g. --network host on a vessel) nothing is changed.
set -euo pipefail

if ! ip -o link show | grep -v ': lo:' | grep -q .; then
    if ! ip -o link show lo | grep -q 'MULTICAST.*UP\|UP.*MULTICAST' ||
        ! ip route show 224.0.0.0/4 | grep -q .; then
        if ! { ip link set lo up && ip link set lo multicast on &&
            { ip route show 224.0.0.0/4 | grep -q . || ip route add 224.0.0.0/4 dev lo; }; }; then
            echo "entrypoint: cannot enable multicast on lo; run the container with --cap-add NET_ADMIN" >&2
            exit 1
        fi
    fi
    export HGQ_ISOLATED=1
fi
[[ $# -gt 0 ]] || set -- /hgq/launch_scripts/sim.sh
exec "$@"
