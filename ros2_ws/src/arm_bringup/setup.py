from glob import glob

from setuptools import find_packages, setup

package_name = "arm_bringup"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/urdf", glob("urdf/*.urdf")),
        ("share/" + package_name + "/foxglove", glob("foxglove/*.json")),
    ],
    install_requires=["setuptools", "pyyaml", "arm_sim", "arm_controller", "arm_analysis",
                      "arm_experiments", "arm_tools"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Parameters, URDF, launch files, the launcher and the recorder of the arm graph",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["graph_recorder = arm_bringup.recorder_node:main",
                            "graph_container = arm_bringup.compose:main"],
        "armctl.verbs": ["launch = arm_bringup.launcher:register_launch",
                         "view = arm_bringup.view_cli:register_view"],
    },
)
