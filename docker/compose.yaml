# docker compose -f docker/compose.yaml up --build
# Runs the swing-up graph once on ROS 2 Jazzy; bag, summary.json and plots land in out/docker/.
services:
  swingup:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: arm-graph:jazzy
    environment:
      RMW_IMPLEMENTATION: rmw_cyclonedds_cpp
      ROS_DOMAIN_ID: "42"
      # Loopback inside the container. For other hosts: mount your own file and change this.
      CYCLONEDDS_URI: file:///ws/src/arm_tools/arm_tools/config/cyclonedds-loopback.xml
    volumes:
      - ../out/docker:/out
