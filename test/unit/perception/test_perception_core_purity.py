"""The perception core imports without rclpy or message packages (only ros/ may use them)."""

from __future__ import annotations

import subprocess
import sys

CORE = [
    "compass_perception.perception", "compass_perception.backproject",
    "compass_perception.sync", "compass_perception.overlay", "compass_perception.perceive_cli",
    "compass_perception.segmentation.base", "compass_perception.segmentation.geometric",
    "compass_perception.segmentation.grounded_sam", "compass_perception.segmentation.weights",
    "compass_perception.depth.base", "compass_perception.depth.sensor", "compass_perception.depth.depth_anything",
]


def test_core_modules_import_with_rclpy_blocked():
    """Every perception core module imports while rclpy, sensor_msgs and compass_msgs are unimportable."""
    code = (
        "import sys\n"
        "for name in ('rclpy', 'sensor_msgs', 'std_msgs', 'geometry_msgs', 'compass_msgs'):\n"
        "    sys.modules[name] = None\n"
        f"import importlib\nfor m in {CORE!r}:\n    importlib.import_module(m)\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
