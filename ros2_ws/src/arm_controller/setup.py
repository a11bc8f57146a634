from setuptools import find_packages, setup

package_name = "arm_controller"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed", "plans/*.npz"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "control", "tqdm", "arm_model",
                      "arm_tools"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Control laws of the arm (Lai 2011 swing-up + LQR balance, torque_limited), "
    "their registry, and the swingup node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["swingup = arm_controller.swingup_node:main"],
        # Controllers by name: a user's installed package adds one with an entry point here.
        "arm_controller.controllers": [
            "lai2011 = arm_controller.lai2011:Lai2011Controller",
            "torque_limited = arm_controller.torque_limited:TorqueLimitedController",
        ],
    },
)
