from setuptools import find_packages, setup

package_name = "arm_experiments"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "matplotlib", "tqdm", "pyyaml",
                      "rosbags", "arm_model", "arm_controller", "arm_tools"],
    extras_require={"dask": ["dask[distributed]"], "video": ["imageio", "imageio-ffmpeg"]},
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Experiments on the arm: closed-loop episodes and sweeps (local or Dask), the "
    "robustness benchmark and leaderboard, paper reproductions, bag summaries, plots and "
    "animations, and their armctl verbs",
    license="Apache-2.0",
    entry_points={
        "armctl.verbs": [
            "episode = arm_experiments.episode_cli:register_episode",
            "sweep = arm_experiments.episode_cli:register_sweep",
            "plan = arm_experiments.plan_cli:register_plan",
            "benchmark = arm_experiments.benchmark_cli:register_benchmark",
        ],
        "armctl.bag_verbs": [
            "report = arm_experiments.bag_report_cli:add_report",
            "animate = arm_experiments.bag_animate:add_animate",
        ],
        "armctl.reproducers": [
            "lai2011 = arm_experiments.reproduce_lai2011:main",
            "torque_limited = arm_experiments.reproduce_torque_limited:main",
        ],
    },
)
