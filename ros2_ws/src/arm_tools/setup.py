from setuptools import find_packages, setup

package_name = "arm_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "pyyaml", "rosbags", "numpy"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="What the ROS 2 wheels lack, on rclpy and rosbags: rosbag2 tools, YAML <-> "
    "message, type lookup, the launcher and armctl (ros2-style verbs)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["armctl = arm_tools.cli:main"],
        "armctl.verbs": [
            "run = arm_tools.verbs.run:register",
            "topic = arm_tools.verbs.topic:register",
            "service = arm_tools.verbs.service:register",
            "node = arm_tools.verbs.node:register",
            "bag = arm_tools.verbs.bag:register",
            "param = arm_tools.verbs.param:register",
            "interface = arm_tools.verbs.interface:register",
        ],
    },
)
