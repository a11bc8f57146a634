# The arm node graph on ROS 2 Jazzy with rmw_cyclonedds_cpp: builds the workspace with colcon
# and runs `ros2 launch arm_bringup swingup.launch.py`, writing the bag to /out/bag.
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
      ros-jazzy-rmw-cyclonedds-cpp \
      ros-jazzy-robot-state-publisher \
      python3-pip \
      python3-numpy \
      python3-scipy \
      python3-matplotlib \
      python3-yaml \
      python3-sympy \
 && rm -rf /var/lib/apt/lists/*

WORKDIR /ws
COPY constraints.txt /ws/constraints.txt
# The remaining Python dependencies, at the versions of constraints.txt (the only place where
# versions are written), minus the ones apt provides.
# hadolint ignore=DL3013
RUN grep -vE '^(numpy|scipy|matplotlib|PyYAML|sympy)==' constraints.txt > /tmp/constraints.txt \
 && pip3 install --no-cache-dir --break-system-packages -c /tmp/constraints.txt \
      rosbags control tqdm cyclonedds \
 && rm /tmp/constraints.txt

COPY ros2_ws/src /ws/src
RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --base-paths src --event-handlers console_direct- \
 && rm -rf build log

# Services between rclpy nodes and embedded-runtime processes need Cyclone on both sides.
# Inside one container the graph keeps DDS on loopback (the runtime's shipped file); to join
# a ROS system on other hosts, mount your own Cyclone file (your NIC, one <Peer> per host) and
# point CYCLONEDDS_URI at it (docs/node-graph.md, "Across machines").
ENV RMW_IMPLEMENTATION=rmw_cyclonedds_cpp \
    CYCLONEDDS_URI=file:///ws/src/arm_tools/arm_tools/config/cyclonedds-loopback.xml \
    ROS_DOMAIN_ID=42

VOLUME ["/out"]
CMD ["bash", "-c", "source /ws/install/setup.bash && ros2 launch arm_bringup swingup.launch.py bag:=/out/bag && ros2 run arm_tools armctl bag report /out/bag --out /out"]
