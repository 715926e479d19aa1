# shellcheck shell=bash disable=SC2034  # sourced; HGQ_ROOT etc. are for the scripts
# Shared by docker/build.sh, run.sh and test.sh (sourced, not run).
#
# The container engine: a running Docker engine if there is one, else podman.
#   HGQ_ENGINE=docker|podman   force one
#   HGQ_PODMAN_ARGS="..."      podman's global options (default none: podman's default
#                              storage root, whose driver podman picks: overlay where the
#                              kernel allows it, else vfs; a root keeps the driver it was
#                              made with). "--storage-driver vfs" where overlay fails.
#   HGQ_IMAGE=NAME             the image (default hgq:latest)
# With podman, CONTAINERS_CONF defaults to docker/containers.conf (runc, cgroupfs, no
# default ulimits: what the project's machines need).

HGQ_DOCKER_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
HGQ_ROOT="$(cd "$HGQ_DOCKER_DIR/.." && pwd)"
HGQ_IMAGE="${HGQ_IMAGE:-hgq:latest}"

hgq_die() { echo "${HGQ_SCRIPT:-docker}: $*" >&2; exit 1; }

hgq_pick_engine() {
    local e="${HGQ_ENGINE:-}"
    if [[ -z "$e" ]]; then
        if command -v docker >/dev/null 2>&1 && docker info >/dev/null 2>&1; then
            e=docker
        elif command -v podman >/dev/null 2>&1; then
            e=podman
        else
            hgq_die "no container engine: no running Docker engine and no podman (apt-get install podman runc)"
        fi
    fi
    HGQ_ENGINE="$e"
    HGQ_ENGINE_ARGS=()
    if [[ "$e" == podman ]]; then
        export CONTAINERS_CONF="${CONTAINERS_CONF:-$HGQ_DOCKER_DIR/containers.conf}"
        # shellcheck disable=SC2206  # word splitting of the option list is intended
        HGQ_ENGINE_ARGS=(${HGQ_PODMAN_ARGS:-})
    fi
}

# eng ARGS...: the engine with its global options.
eng() { "$HGQ_ENGINE" "${HGQ_ENGINE_ARGS[@]}" "$@"; }

# hgq_image_exists NAME
hgq_image_exists() { eng image inspect "$1" >/dev/null 2>&1; }
