#!/usr/bin/env bash
# Run CMD... inside a private network namespace that has only a loopback
# interface (multicast enabled), so no DDS packet can leave this machine.
#
#   launch_scripts/isolated.sh CMD [ARGS...]
#
# If HGQ_ISOLATED=1 is already set (we are inside such a namespace), CMD is
# exec'd directly. As root `unshare -n` is used, otherwise `unshare -rn`
# (user namespace + network namespace, works without root).
set -euo pipefail

if [[ $# -eq 0 ]]; then
    echo "usage: $0 CMD [ARGS...]" >&2
    exit 2
fi

if [[ "${HGQ_ISOLATED:-}" == "1" ]]; then
    exec "$@"
fi

if [[ "${1:-}" != "--hgq-in-netns" ]]; then
    self="$(readlink -f "${BASH_SOURCE[0]}")"
    if [[ "$(id -u)" == "0" ]]; then
        flags=(-n)
    else
        flags=(-r -n)
    fi
    exec unshare "${flags[@]}" -- "$self" --hgq-in-netns "$@"
fi
shift

# Now inside the fresh network namespace: only `lo`, and it is down.
# Refuse to touch anything if another interface is visible (not a private netns).
if ip -o link show | grep -v ': lo:' | grep -q .; then
    echo "isolated.sh: not in a private network namespace; refusing" >&2
    ip -o link show >&2
    exit 1
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
export HGQ_ISOLATED=1
exec "$@"
