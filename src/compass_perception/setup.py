"""ament_python / pip build of compass_perception."""

from setuptools import find_packages, setup

PACKAGE = "compass_perception"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["checkpoints/*/*", "data/*", "benchmark/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="Compass developers",
    maintainer_email="compass@example.org",
    description="Compass perception, CompassNet, benchmark, training and bring-up.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            # ROS nodes (ros2 run compass_perception <name>)
            "perception_node = compass_perception.ros.perception_node:main",
            "compassnet_node = compass_perception.ros.compassnet_node:main",
            # offline tools
            "compass-bag = compass_perception.ros.bag:main",
            "compass-dataset = compass_perception.benchmark.cli:main",
            "compass-train = compass_perception.training.train:main",
            "compass-eval = compass_perception.training.evaluate:main",
            "compass-infer = compass_perception.training.infer:main",
            "compass-perceive = compass_perception.perceive_cli:main",
            "compass-render-scene = compass_perception.render_scene:main",
            "compass-train-merge = compass_perception.segmentation.train_merge:main",
            "compass-train-boundary = compass_perception.segmentation.train_boundary:main",
            "compass-fit-shape-prior = compass_perception.training.fit_shape_prior:main",
        ],
    },
)
