"""The house rule: the ROS-free core never imports rclpy or message packages."""

import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
BLOCKED = ("rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "visualization_msgs", "compass_msgs")


def _core_modules() -> list[str]:
    modules = []
    for pkg in ("compass_common", "compass_perception", "compass_grasp", "compass_bringup"):
        root = SRC / pkg / pkg
        for path in sorted(root.rglob("*.py")):
            rel = path.relative_to(root.parent).with_suffix("")
            if "ros" in rel.parts[1:] or path.name.startswith("_fake"):
                continue
            modules.append(".".join(rel.parts).removesuffix(".__init__"))
    return modules


def test_core_modules_import_without_ros():
    """Every core module imports in a process where rclpy and *_msgs cannot be imported."""
    modules = _core_modules()
    assert len(modules) > 10
    code = (
        "import sys, importlib, importlib.abc, traceback\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        f"        if name.split('.')[0] in {BLOCKED!r}:\n"
        "            raise ImportError(f'core module imported ROS package {name}')\n"
        "sys.meta_path.insert(0, Block())\n"
        "bad = []\n"
        f"for m in {modules!r}:\n"
        "    try:\n"
        "        importlib.import_module(m)\n"
        "    except Exception as exc:\n"
        "        bad.append(f'{m}: {exc!r}')\n"
        "print('\\n'.join(bad))\n"
        "sys.exit(1 if bad else 0)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]


def test_interfaces_import():
    """The compass_msgs messages and the service type import from the venv."""
    from compass_msgs.msg import AffordanceCloud, GraspCandidateArray, GraspResult, ObjectCloudArray  # noqa: F401
    from compass_msgs.srv import GetGrasp

    assert GraspResult.NO_TARGET != GraspResult.OK and hasattr(GetGrasp, "Request")
