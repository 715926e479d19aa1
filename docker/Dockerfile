# Multi-stage build of the hgq node suite.
#   docker build -f docker/Dockerfile -t hgq .
#   docker compose -f docker/compose.yaml up
# Stage 1 builds the release binaries with the same command the README uses;
# stage 2 runs them on ros:jazzy so `ros2 topic echo /hgq/path` works inside.
FROM rust:1-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked --workspace --bins

FROM ros:jazzy-ros-core AS run
RUN apt-get update && apt-get install -y --no-install-recommends \
      ros-jazzy-rmw-fastrtps-cpp ros-jazzy-common-interfaces iproute2 \
    && rm -rf /var/lib/apt/lists/*
ENV RMW_IMPLEMENTATION=rmw_fastrtps_cpp
WORKDIR /hgq
COPY --from=build /src/target/release/auv_sim /src/target/release/obstacle_sensor \
     /src/target/release/block_planner /src/target/release/path_selector \
     /src/target/release/hgq /src/target/release/hgq_monitor /hgq/target/release/
COPY launch_scripts /hgq/launch_scripts
# sim.sh finds the prebuilt binaries and skips cargo (HGQ_PREBUILT=1).
ENV HGQ_PREBUILT=1
CMD ["/hgq/launch_scripts/sim.sh", "--forever"]
