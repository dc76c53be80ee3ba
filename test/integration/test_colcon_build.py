"""The packages build with colcon, as on a full ROS 2 install (here the venv is the ament prefix)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)

pytestmark = pytest.mark.slow


@pytest.mark.skipif(shutil.which("colcon", path=str(VENV / "bin")) is None, reason="colcon is not installed")
def test_colcon_build_installs_nodes_and_interfaces(tmp_path):
    """Colcon build puts the node executables in install/<pkg>/lib/<pkg> and the launch/config files in share."""
    env = dict(os.environ, AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV),
               PATH=f"{VENV / 'bin'}{os.pathsep}{os.environ['PATH']}")
    cmd = [str(VENV / "bin" / "colcon"), "--log-base", str(tmp_path / "log"), "build",
           "--base-paths", str(REPO / "src"), "--build-base", str(tmp_path / "build"),
           "--install-base", str(tmp_path / "install"),
           "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}"]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    install = tmp_path / "install"
    for pkg, exe in (("compass_perception", "perception_node"), ("compass_perception", "compassnet_node"),
                     ("compass_grasp", "grasp_node"), ("compass_perception", "compass-bag")):
        assert (install / pkg / "lib" / pkg / exe).is_file(), exe
    for pkg, exe in (("compass_bringup", "compass-stack"), ("compass_bringup", "compass-grasp-frame")):
        assert (install / pkg / "lib" / pkg / exe).is_file(), exe
    share = install / "compass_bringup" / "share" / "compass_bringup"
    assert (share / "launch" / "compass.launch.py").is_file() and (share / "config" / "stack.yaml").is_file()
    assert list((install / "compass_msgs").rglob("_grasp_result.py"))
    assert list((install / "compass_common").rglob("compass_common/ros/node.py"))
