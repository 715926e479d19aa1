#!/usr/bin/env bash
# Build the hgq image offline: one command.
#
#   docker/build.sh [ENGINE BUILD OPTIONS...]      e.g. docker/build.sh --no-cache
#
# 1. Inputs, on the host (the only step that reaches package registries):
#    docker/.ctx/vendor          `cargo vendor --locked` of Cargo.lock
#    docker/.ctx/cargo-config.toml  the source replacement `cargo vendor` prints,
#                                   pointing at the vendored crates (used only in the build)
#    docker/.ctx/wheels          `pip wheel -r tests/requirements.txt` (the pinned rclpy
#                                   wheels and their dependencies; sdists built to wheels)
#    docker/.ctx/rust            the host's Rust toolchain (cargo, rustc, std; no docs),
#                                   unless HGQ_RUST=debian
# 2. Base images, unless given: two Debian bookworm root file systems made with
#    debootstrap from the host's Debian mirror and imported (`import`), reused while
#    their package lists are unchanged:
#    hgq-base-build:bookworm-<hash>  minbase + C/C++ compiler, pkg-config, fontconfig headers
#    hgq-base-run:bookworm-<hash>    minbase + python3 (3.11), venv, iproute2, fontconfig
# 3. `build --network none -f docker/Dockerfile -t $HGQ_IMAGE .` with BASE and RUN_BASE;
#    the build stage is also tagged NAME-build-cache:TAG (its layers are the cache
#    of the next build; `image prune` leaves them).
#
# Environment:
#   HGQ_IMAGE=NAME            image to make (default hgq:latest)
#   HGQ_BASE=IMAGE            build-stage base instead of the debootstrap one (needs gcc,
#                             g++, libc6-dev, pkg-config, libfontconfig-dev, zlib)
#   HGQ_RUN_BASE=IMAGE        run-stage base (needs python3.11 with venv, iproute2,
#                             libfontconfig1, bash)
#   HGQ_DEBIAN_MIRROR=URL     mirror for debootstrap (default: from /etc/apt/sources.list*)
#   HGQ_DEBIAN_SECURITY=URL   security mirror for the bases' upgrade (default: likewise)
#   HGQ_BASE_UPGRADE=0        do not apply bookworm-updates/-security to the bases
#   HGQ_REBUILD_BASE=1        make the debootstrap bases again even if they exist
#   HGQ_RUST=host|debian      the compiler in the build stage: the host's toolchain (default;
#                             the compiler the tests ran with) or Debian's rustc-web and
#                             cargo-web from bookworm-security (1.96 in 2026; bookworm's
#                             rustc 1.63 and trixie's 1.85 are older than rust-version 1.88),
#                             installed into the debootstrap build base
#   PYTHON=python3.11         the interpreter that builds the wheelhouse
#   HGQ_ENGINE, HGQ_PODMAN_ARGS: see docker/lib.sh
set -euo pipefail
HGQ_SCRIPT=build.sh
# shellcheck source=docker/lib.sh
. "$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/lib.sh"

ctx="$HGQ_DOCKER_DIR/.ctx"
suite=bookworm
build_pkgs="gcc g++ libc6-dev pkg-config libfontconfig-dev zlib1g"
run_pkgs="python3 python3-venv iproute2 libfontconfig1 fonts-dejavu-core"

log() { echo "build.sh: $*"; }
t_start=$SECONDS
hgq_pick_engine
log "engine: $HGQ_ENGINE${HGQ_ENGINE_ARGS[*]:+ ${HGQ_ENGINE_ARGS[*]}}"
mkdir -p "$ctx"

# --- 1. inputs --------------------------------------------------------------------

# The Rust toolchain: the host's sysroot, without docs and tools the build does not use;
# or none in the context (HGQ_RUST=debian: Debian's packages in the build base).
rust_mode="${HGQ_RUST:-host}"
build_extra=""
case "$rust_mode" in
host)
    sysroot="$(cd "$HGQ_ROOT" && rustc --print sysroot)" || hgq_die "no rustc on the host"
    host="$(rustc -vV | sed -n 's/^host: //p')"
    want_rust="$(rustc -vV; cargo -V)"
    need="$(sed -n 's/^rust-version *= *"\([0-9.]*\)".*/\1/p' "$HGQ_ROOT/Cargo.toml" | head -n 1)"
    have="$(rustc -V | awk '{print $2}')"
    if [[ -n "$need" ]] && [[ "$(printf '%s\n%s\n' "$need" "${have%%-*}" | sort -V | head -n 1)" != "$need" ]]; then
        hgq_die "the host's rustc $have is older than the workspace's rust-version $need"
    fi
    if [[ -f "$ctx/rust/.hgq-stamp" && "$(cat "$ctx/rust/.hgq-stamp")" == "$want_rust" ]]; then
        log "Rust toolchain: $have (already in docker/.ctx/rust)"
    else
        log "Rust toolchain: copying $have from $sysroot"
        rm -rf "$ctx/rust" "$ctx/rust.new"
        mkdir -p "$ctx/rust.new/bin" "$ctx/rust.new/lib/rustlib"
        # Hard links where the sysroot is on the same file system (no copy of ~550 MB).
        cpl() { cp -al "$@" 2>/dev/null || cp -a "$@"; }
        cpl "$sysroot/bin/cargo" "$sysroot/bin/rustc" "$ctx/rust.new/bin/"
        cpl "$sysroot"/lib/*.so* "$ctx/rust.new/lib/"
        cpl "$sysroot/lib/rustlib/$host" "$ctx/rust.new/lib/rustlib/"
        echo "$want_rust" >"$ctx/rust.new/.hgq-stamp"
        mv "$ctx/rust.new" "$ctx/rust"
    fi
    ;;
debian)
    [[ -z "${HGQ_BASE:-}" ]] || hgq_die "HGQ_RUST=debian installs rustc-web into the debootstrap base; not with HGQ_BASE"
    rm -rf "$ctx/rust"
    want_rust="debian: rustc-web cargo-web from $suite-security"
    build_extra="rustc-web cargo-web"
    log "Rust toolchain: Debian's rustc-web and cargo-web (in the build base)"
    ;;
*) hgq_die "HGQ_RUST must be host or debian, not '$rust_mode'" ;;
esac

# The crates, and the source replacement that points cargo at them inside the build.
log "vendoring crates (cargo vendor --locked)"
(cd "$HGQ_ROOT" && cargo vendor --locked --versioned-dirs docker/.ctx/vendor 2>"$ctx/vendor.log") \
    >"$ctx/vendor.toml" || { tail -n 20 "$ctx/vendor.log" >&2; hgq_die "cargo vendor failed"; }
sed 's|^directory = .*|directory = "/ctx/vendor"|' "$ctx/vendor.toml" >"$ctx/cargo-config.toml"
rm -f "$ctx/vendor.toml"
grep -q '^directory = "/ctx/vendor"' "$ctx/cargo-config.toml" ||
    hgq_die "unexpected cargo vendor output: $(cat "$ctx/cargo-config.toml")"

# The wheelhouse of the pinned Python requirements (cp311: Debian bookworm's Python).
req="$HGQ_ROOT/tests/requirements.txt"
want_py="$(sha256sum <"$req")"
if [[ -f "$ctx/wheels/.hgq-stamp" && "$(cat "$ctx/wheels/.hgq-stamp")" == "$want_py" ]]; then
    log "wheelhouse: up to date ($(find "$ctx/wheels" -name '*.whl' | wc -l) wheels)"
else
    py="${PYTHON:-python3.11}"
    "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null ||
        hgq_die "need Python 3.11 to make the wheelhouse (the image's Python is bookworm's 3.11); set PYTHON="
    log "wheelhouse: pip wheel -r tests/requirements.txt"
    rm -rf "$ctx/wheels.new"
    "$py" -m pip wheel --quiet --disable-pip-version-check -r "$req" -w "$ctx/wheels.new" ||
        hgq_die "pip wheel failed"
    echo "$want_py" >"$ctx/wheels.new/.hgq-stamp"
    rm -rf "$ctx/wheels"
    mv "$ctx/wheels.new" "$ctx/wheels"
fi

# What the build and run stages read through bind mounts, as files that are COPY'd:
# a change here busts the layer cache (podman 4.3 does not checksum bind mounts).
{
    echo "$want_rust"
    sha256sum "$HGQ_ROOT/Cargo.lock" | cut -d' ' -f1
    (cd "$ctx/vendor" && ls)
    sha256sum "$ctx/cargo-config.toml" | cut -d' ' -f1
} >"$ctx/rust-inputs.txt"
(cd "$ctx/wheels" && sha256sum -- *.whl) >"$ctx/py-inputs.txt"

# --- 2. base images ---------------------------------------------------------------

# The host's Debian mirror for SUITE (deb822 .sources or one-line .list entries).
apt_mirror() {  # apt_mirror SUITE
    local files=()
    [[ -f /etc/apt/sources.list ]] && files+=(/etc/apt/sources.list)
    for f in /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
        [[ -f "$f" ]] && files+=("$f")
    done
    [[ ${#files[@]} -gt 0 ]] || return 0
    awk -v want="$1" '
        function flush() { if (uris != "" && suites != "") { n = split(suites, s, " ");
            for (i = 1; i <= n; i++) if (s[i] == want) { split(uris, u, " "); print u[1]; found = 1; exit } }
            uris = ""; suites = "" }
        /^[[:space:]]*$/ { flush(); next }
        /^URIs:/ { sub(/^URIs:[[:space:]]*/, ""); uris = $0; next }
        /^Suites:/ { sub(/^Suites:[[:space:]]*/, ""); suites = $0; next }
        /^deb[[:space:]]/ { sub(/^deb[[:space:]]+(\[[^]]*\][[:space:]]+)?/, "");
            if ($2 == want) { print $1; found = 1; exit } }
        END { if (!found) flush() }
    ' "${files[@]}" | head -n 1
}

make_base() {  # make_base KIND PACKAGES MIRROR SECURITY [EXTRA] -> prints the image name
    # EXTRA: packages installed after the upgrade (from -updates / -security too).
    local kind="$1" pkgs="$2" mirror="$3" security="$4" extra="${5:-}"
    local tag
    tag="$(printf '%s\n' "$suite" "$pkgs" "$mirror" "$security" "${HGQ_BASE_UPGRADE:-1}" "$extra" "v1" |
        sha256sum | cut -c1-12)"
    local name="hgq-base-$kind:$suite-$tag"
    if [[ "${HGQ_REBUILD_BASE:-0}" != 1 ]] && hgq_image_exists "$name"; then
        log "base $name exists" >&2
        echo "$name"; return
    fi
    command -v debootstrap >/dev/null || hgq_die "debootstrap missing (apt-get install debootstrap)"
    [[ "$(id -u)" == 0 ]] || hgq_die "debootstrap needs root"
    local dir
    dir="$(mktemp -d "/var/tmp/hgq-base-$kind.XXXXXX")"
    log "base $name: debootstrap --variant=minbase $suite from $mirror" >&2
    debootstrap --variant=minbase --include="${pkgs// /,}" "$suite" "$dir" "$mirror" \
        >"$dir.log" 2>&1 || { tail -n 20 "$dir.log" >&2; rm -rf "$dir"; hgq_die "debootstrap failed"; }
    {
        echo "deb $mirror $suite main"
        echo "deb $mirror $suite-updates main"
        [[ -n "$security" ]] && echo "deb $security $suite-security main"
    } >"$dir/etc/apt/sources.list"
    if [[ "${HGQ_BASE_UPGRADE:-1}" == 1 || -n "$extra" ]]; then
        cp /etc/resolv.conf "$dir/etc/resolv.conf"
        mount -t proc proc "$dir/proc"
        local ok=1
        chroot "$dir" apt-get update -q >>"$dir.log" 2>&1 || ok=0
        if [[ "$ok" == 1 && "${HGQ_BASE_UPGRADE:-1}" == 1 ]]; then
            log "base $name: apt-get upgrade from $suite-updates and -security" >&2
            DEBIAN_FRONTEND=noninteractive chroot "$dir" apt-get -y -q \
                -o Dpkg::Options::=--force-confold upgrade >>"$dir.log" 2>&1 || ok=0
        fi
        if [[ "$ok" == 0 ]]; then
            tail -n 20 "$dir.log" >&2
            log "warning: upgrade of $name failed; the base has $suite's packages as released" >&2
        fi
        if [[ -n "$extra" ]]; then
            log "base $name: apt-get install $extra" >&2
            # shellcheck disable=SC2086  # a package list
            DEBIAN_FRONTEND=noninteractive chroot "$dir" apt-get -y -q --no-install-recommends \
                install $extra >>"$dir.log" 2>&1 || ok=x
        fi
        umount "$dir/proc"
        : >"$dir/etc/resolv.conf"
        if [[ "$ok" == x ]]; then
            tail -n 20 "$dir.log" >&2; rm -rf "$dir"; hgq_die "apt-get install $extra failed"
        fi
    fi
    # Smaller: no package lists, caches, man pages or docs (the copyright files stay).
    rm -rf "$dir"/var/lib/apt/lists/* "$dir"/var/cache/apt/*.bin "$dir"/var/cache/apt/archives/*.deb \
        "$dir"/usr/share/man "$dir"/usr/share/info "$dir"/var/log/*.log
    find "$dir/usr/share/doc" -type f ! -name copyright -delete 2>/dev/null || true
    tar -C "$dir" --numeric-owner -c . |
        eng import --change 'CMD ["/bin/bash"]' \
            --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
            - "$name" >/dev/null || { rm -rf "$dir"; hgq_die "import of $name failed"; }
    rm -rf "$dir" "$dir.log"
    echo "$name"
}
# make_base, then also tag it hgq-base-KIND:SUITE (the Dockerfile's default BASE/RUN_BASE,
# for a plain `build` or compose's).
base_image() {  # base_image KIND PACKAGES MIRROR SECURITY [EXTRA]
    local name
    name="$(make_base "$@")"
    eng tag "$name" "hgq-base-$1:$suite" >&2
    echo "$name"
}

base="${HGQ_BASE:-}"
run_base="${HGQ_RUN_BASE:-}"
if [[ -z "$base" || -z "$run_base" ]]; then
    mirror="${HGQ_DEBIAN_MIRROR:-$(apt_mirror "$suite")}"
    [[ -n "$mirror" ]] || mirror="http://deb.debian.org/debian"
    security="${HGQ_DEBIAN_SECURITY:-$(apt_mirror "$suite-security")}"
    [[ -n "$base" ]] || base="$(base_image build "$build_pkgs" "$mirror" "$security" "$build_extra")"
    [[ -n "$run_base" ]] || run_base="$(base_image run "$run_pkgs" "$mirror" "$security")"
fi
log "bases: BASE=$base RUN_BASE=$run_base (inputs and bases: $((SECONDS - t_start)) s)"

# --- 3. the image, built with the network off -------------------------------------

t_build=$SECONDS
log "building $HGQ_IMAGE (network none)"
eng build --network none -f "$HGQ_DOCKER_DIR/Dockerfile" \
    --build-arg "BASE=$base" --build-arg "RUN_BASE=$run_base" \
    -t "$HGQ_IMAGE" "$@" "$HGQ_ROOT" || hgq_die "image build failed"
img_name="${HGQ_IMAGE%:*}"
img_tag=latest
[[ "$HGQ_IMAGE" == *:* ]] && img_tag="${HGQ_IMAGE##*:}"
cache_tag="$img_name-build-cache:$img_tag"
# The build stage as an image of its own (from the cache, seconds), so that pruning
# dangling images keeps its layers: the next build does not compile everything again.
eng build --network none -f "$HGQ_DOCKER_DIR/Dockerfile" \
    --build-arg "BASE=$base" --build-arg "RUN_BASE=$run_base" \
    --target build -t "$cache_tag" "$HGQ_ROOT" >/dev/null ||
    hgq_die "tagging the build stage failed"
size="$(eng image inspect --format '{{.Size}}' "$HGQ_IMAGE")"
log "built $HGQ_IMAGE: $((size / 1000000)) MB; image build $((SECONDS - t_build)) s, total $((SECONDS - t_start)) s"
