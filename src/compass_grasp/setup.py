"""ament_python / pip build of compass_grasp."""

from setuptools import find_packages, setup

PACKAGE = "compass_grasp"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Compass developers",
    maintainer_email="compass@example.org",
    description="AnyGrasp-style grasp candidates ranked by confidence x affordance.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "grasp_node = compass_grasp.ros.grasp_node:main",
            "compass-grasp-plan = compass_grasp.cli:main",
        ],
    },
)
