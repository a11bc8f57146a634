# The arm node graph on ROS 2 Jazzy (apt's rclpy, Fast DDS, Jazzy's default RMW): builds the
# workspace with colcon and runs `ros2 launch arm_bringup swingup.launch.py`, writing the bag
# to /out/bag and the report beside it.
#   docker build -f docker/Dockerfile -t arm-graph:jazzy .      (from the repository root)
#   docker run --rm -v "$PWD/out/docker:/out" arm-graph:jazzy
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# ROS packages come from the distribution's current snapshot (apt versions of the ROS
# repository are replaced upstream, pins would stop building within weeks). numpy, scipy,
# matplotlib, PyYAML and sympy come from apt too: ROS's Python extensions are built against
# Ubuntu's numpy, so it must not be replaced by a newer one from PyPI.
# hadolint ignore=DL3008
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3-pip \
      python3-numpy \
      python3-scipy \
      python3-matplotlib \
      python3-yaml \
      python3-sympy \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY constraints.txt /ws/constraints.txt
# The remaining Python dependencies at the versions of constraints.txt (the one place where
# versions are written), minus what apt provides. The ROS wheels are not used here: apt's
# ROS 2 is the runtime.
# hadolint ignore=DL3013
RUN grep -vE '^(numpy|scipy|matplotlib|PyYAML|sympy)==' constraints.txt > /tmp/constraints.txt \
 && pip3 install --no-cache-dir --break-system-packages -c /tmp/constraints.txt \
      rosbags control tqdm \
 && rm /tmp/constraints.txt

COPY ros2_ws/src /ws/src
RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --base-paths src --event-handlers console_direct- \
 && rm -rf build log

# Discovery stays inside the container unless you say otherwise: to join a robot's network run
# with -e ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (or ROS_STATIC_PEERS=host1;host2, or a Fast DDS
# discovery server), the same ROS_DOMAIN_ID on every host, and --network host.
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    ROS_DOMAIN_ID=42

VOLUME ["/out"]
CMD ["bash", "-c", "source /ws/install/setup.bash && ros2 launch arm_bringup swingup.launch.py bag:=/out/bag && armctl bag report /out/bag --out /out"]
