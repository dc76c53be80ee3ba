"""The grasp core never imports rclpy or message packages (only compass_grasp.ros may)."""

import pkgutil
import subprocess
import sys

import compass_grasp

CORE = sorted(
    m.name
    for m in pkgutil.walk_packages(compass_grasp.__path__, "compass_grasp.")
    if not m.name.startswith("compass_grasp.ros")
)

BLOCKER = """
import importlib.abc, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        root = name.split(".")[0]
        if root == "rclpy" or root.endswith("_msgs") or root.endswith("_srvs"):
            raise ImportError(f"core module imported {name}")
sys.meta_path.insert(0, Block())
import importlib
for name in sys.argv[1:]:
    importlib.import_module(name)
print("ok", len(sys.argv) - 1)
"""


def test_core_modules_import_without_ros():
    """Every core module imports in a process where rclpy and *_msgs cannot be imported."""
    assert "compass_grasp.planner" in CORE and "compass_grasp.antipodal" in CORE
    out = subprocess.run([sys.executable, "-c", BLOCKER, *CORE], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"ok {len(CORE)}"


def test_grasp_package_never_imports_the_model_package():
    """Every compass_grasp module, grasp_node included, imports with compass_perception (models, weights) blocked."""
    modules = sorted(m.name for m in pkgutil.walk_packages(compass_grasp.__path__, "compass_grasp."))
    assert "compass_grasp.ros.grasp_node" in modules
    blocker = BLOCKER.replace('root == "rclpy" or root.endswith("_msgs") or root.endswith("_srvs")',
                              'root == "compass_perception"')
    out = subprocess.run([sys.executable, "-c", blocker, *modules], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == f"ok {len(modules)}"
