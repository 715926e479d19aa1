# The hgq node suite, built offline from vendored inputs.
#
#   docker/build.sh          # makes docker/.ctx (crates, wheels, toolchain) and the bases, then
#   docker build --network none -f docker/Dockerfile --build-arg BASE=... --build-arg RUN_BASE=... -t hgq .
#   docker/run.sh            # the mission on paper_2d in a private network namespace
#
# Nothing here downloads: the build runs with the network off. Its inputs are in the
# context under docker/.ctx, made by docker/build.sh on the host:
#   rust/               the host's Rust toolchain (cargo, rustc, std for the host triple)
#   vendor/             `cargo vendor --locked` of Cargo.lock
#   cargo-config.toml   the source replacement that points cargo at /ctx/vendor
#   wheels/             the wheelhouse of tests/requirements.txt (rclpy & co., cp311)
#   rust-inputs.txt, py-inputs.txt   digests of the above, COPY'd so that a change of
#                       the inputs busts the layer cache (they are read through bind
#                       mounts, which podman 4.3 leaves out of its cache keys)
#
# BASE (build stage) needs gcc, g++, libc6-dev, pkg-config, libfontconfig-dev.
# RUN_BASE (run stage) needs Python 3.11 with venv (the ros-jazzy-* wheels are cp311),
# iproute2, libfontconfig1, bash. docker/build.sh makes both with debootstrap (Debian
# bookworm) unless HGQ_BASE / HGQ_RUN_BASE name others.
ARG BASE=hgq-base-build:bookworm
ARG RUN_BASE=hgq-base-run:bookworm

FROM ${BASE} AS build
ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
WORKDIR /src
COPY Cargo.toml Cargo.lock /src/
COPY crates /src/crates
COPY msgs /src/msgs
# hgq_cli embeds the paper scenarios (include_str!).
COPY launch_scripts /src/launch_scripts
COPY docker/.ctx/rust-inputs.txt /src/docker/rust-inputs.txt
# The release binaries the image runs: the four nodes, hgq_monitor and the hgq command.
# debug = 0: the workspace's release profile keeps line tables (debug = 1); the image
# does without them (smaller binaries, faster link); symbols stay for backtraces.
RUN --mount=type=bind,source=docker/.ctx,target=/ctx \
    set -eu; \
    export PATH="/ctx/rust/bin:$PATH" CARGO_HOME=/tmp/cargo-home CARGO_TARGET_DIR=/tmp/target \
           CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_TERM_PROGRESS_WHEN=never; \
    mkdir -p "$CARGO_HOME"; cp /ctx/cargo-config.toml "$CARGO_HOME/config.toml"; \
    cargo -V; rustc -V; \
    cargo build --release --locked --offline \
        --bin auv_sim --bin obstacle_sensor --bin block_planner --bin path_selector \
        --bin hgq_monitor --bin hgq; \
    mkdir -p /out; \
    for b in auv_sim obstacle_sensor block_planner path_selector hgq_monitor hgq; do \
        cp "$CARGO_TARGET_DIR/release/$b" /out/; \
    done; \
    rm -rf "$CARGO_TARGET_DIR" "$CARGO_HOME"

FROM ${RUN_BASE} AS run
# rclpy and the message packages from the wheelhouse, in a venv (no ROS install).
ENV PATH=/opt/hgq/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    AMENT_PREFIX_PATH=/opt/hgq/venv \
    RMW_IMPLEMENTATION=rmw_fastrtps_cpp \
    ROS_DISTRO=jazzy \
    PYTHONDONTWRITEBYTECODE=1
COPY tests/requirements.txt /opt/hgq/requirements.txt
COPY docker/.ctx/py-inputs.txt /opt/hgq/py-inputs.txt
RUN --mount=type=bind,source=docker/.ctx/wheels,target=/wheels \
    set -eu; \
    python3 -m venv /opt/hgq/venv; \
    /opt/hgq/venv/bin/pip install --no-index --find-links /wheels --no-cache-dir \
        --disable-pip-version-check --quiet -r /opt/hgq/requirements.txt; \
    /opt/hgq/venv/bin/python -c 'import rclpy, rclpy.serialization, nav_msgs.msg; print("rclpy ok")'
WORKDIR /hgq
COPY --from=build /out/ /hgq/target/release/
COPY launch_scripts /hgq/launch_scripts
COPY docker/entrypoint.sh docker/echo_path.py /hgq/docker/
# sim.sh finds the prebuilt binaries and skips cargo; the binaries are commands too
# (`hgq plan ...`, `hgq_monitor`).
ENV HGQ_PREBUILT=1 \
    PATH=/hgq/target/release:/opt/hgq/venv/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
# The entrypoint enables multicast on the loopback of a private network namespace
# (--network none; needs --cap-add NET_ADMIN), then runs the command.
ENTRYPOINT ["/hgq/docker/entrypoint.sh"]
CMD ["/hgq/launch_scripts/sim.sh"]
