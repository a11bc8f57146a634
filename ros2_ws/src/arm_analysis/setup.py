from setuptools import find_packages, setup

package_name = "arm_analysis"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "sympy", "control", "matplotlib",
                      "pyyaml", "arm_model"],
    zip_safe=True,
    maintainer="arm maintainers",
    maintainer_email="maintainers@example.org",
    description="Controllability of underactuated rigid and flexible arms (Chen 2007)",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["controllability_server = arm_analysis.server_node:main"],
        "armctl.verbs": ["analyze = arm_analysis.cli:register"],
        "armctl.reproducers": ["chen2007 = arm_analysis.reproduce:main"],
    },
)
