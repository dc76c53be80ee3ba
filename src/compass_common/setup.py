"""ament_python / pip build of compass_common."""

from setuptools import find_packages, setup

PACKAGE = "compass_common"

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
    description="What every Compass package shares: camera model, topic names, plane fit, ROS node base.",
    license="Apache-2.0",
)
