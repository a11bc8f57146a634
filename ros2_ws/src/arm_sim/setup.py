from setuptools import find_packages, setup

package_name = "arm_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "arm_model", "arm_tools"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Simulator node of the underactuated arm (fixed rate or lockstep)",
    license="Apache-2.0",
    entry_points={"console_scripts": ["sim_node = arm_sim.sim_node:main"]},
)
