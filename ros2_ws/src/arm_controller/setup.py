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
    install_requires=["setuptools", "numpy", "scipy", "control", "matplotlib", "tqdm",
                      "pyyaml", "rosbags", "arm_model", "arm_tools"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Lai 2011 swing-up + LQR balance, torque-limited controller, episodes, sweeps",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["swingup = arm_controller.swingup_node:main"],
        "armctl.verbs": [
            "episode = arm_controller.cli:register_episode",
            "sweep = arm_controller.cli:register_sweep",
            "plan = arm_controller.plan_cli:register_plan",
            "benchmark = arm_controller.benchmark_cli:register_benchmark",
        ],
        # Controllers by name: a user's installed package adds one with an entry point here.
        "arm_controller.controllers": [
            "lai2011 = arm_controller.lai2011:Lai2011Controller",
            "torque_limited = arm_controller.torque_limited:TorqueLimitedController",
            "vibration_lqr = arm_controller.vibration_lqr:VibrationLQR",
            "vibration_lqr_rigid = arm_controller.vibration_lqr:VibrationLQRRigid",
        ],
        "armctl.bag_verbs": ["animate = arm_controller.bag_animate:add_animate"],
        "armctl.reproducers": [
            "lai2011 = arm_controller.reproduce:main",
            "torque_limited = arm_controller.torque_limited_report:main",
        ],
    },
)
