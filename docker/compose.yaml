# docker compose -f docker/compose.yaml up --build
# Runs the swing-up graph once on ROS 2 Jazzy; bag, summary.json and plots land in out/docker/.
services:
  swingup:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: arm-graph:jazzy
    environment:
      ROS_DOMAIN_ID: "42"
      # Discovery inside the container only. To reach other hosts: SUBNET (with
      # network_mode: host) or ROS_STATIC_PEERS.
      ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
    volumes:
      - ../out/docker:/out
