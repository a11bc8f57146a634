from setuptools import find_packages, setup

package_name = "arm_model"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["preset_data/*.yaml", "py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/presets", [
            "arm_model/preset_data/lai2011_table1.yaml",
            "arm_model/preset_data/lai2011_table2.yaml",
            "arm_model/preset_data/chen2007_table1.yaml",
            "arm_model/preset_data/lai2011_table1_flexible3.yaml",
        ]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pyyaml"],
    extras_require={"bench": ["mujoco"]},
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Planar N-link underactuated arm dynamics (rigid and flexible links)",
    license="Apache-2.0",
)
