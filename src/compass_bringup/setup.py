"""ament_python / pip build of compass_bringup."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "compass_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.xml") + glob("config/*.rviz")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Compass developers",
    maintainer_email="compass@example.org",
    description="Compass bring-up: compass-stack, launch, configuration, demo and the offline pipeline.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "compass-stack = compass_bringup.ros.stack:main",
            "compass-demo = compass_bringup.ros.demo:main",
            "compass-grasp-frame = compass_bringup.pipeline_cli:main",
            "compass-sim-grasp = compass_bringup.sim.cli:main",
        ],
    },
)
