# The suite plus a service that echoes the followed path, in ONE private network
# namespace: `hgq` has only a loopback (network_mode: none; NET_ADMIN lets its entrypoint
# enable multicast on it) and `echo` joins hgq's namespace. No DDS packet leaves it.
#
#   docker/build.sh                              # inputs in docker/.ctx, bases, the image
#   docker compose -f docker/compose.yaml up     # or podman-compose
#
# `build` works once docker/build.sh has made docker/.ctx and the bases (it tags them
# hgq-base-build:bookworm and hgq-base-run:bookworm, the Dockerfile's defaults).
services:
  hgq:
    image: hgq:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
      network: none
    network_mode: none
    cap_add: [NET_ADMIN]
    environment: {ROS_DOMAIN_ID: "7"}
    command: ["/hgq/launch_scripts/sim.sh", "--forever"]
  echo:
    image: hgq:latest
    depends_on: [hgq]
    network_mode: "service:hgq"
    environment: {ROS_DOMAIN_ID: "7"}
    # The path is transient local: echo gets the last one whenever it joins.
    entrypoint: ["python3", "/hgq/docker/echo_path.py", "--timeout", "120"]
