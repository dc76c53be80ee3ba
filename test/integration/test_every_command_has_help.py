"""Every console script the packages declare is installed and answers --help with exit code 0."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent


def _commands() -> list[str]:
    names = []
    for setup in sorted((REPO / "src").glob("*/setup.py")):
        names += re.findall(r'"([\w-]+) = [\w.]+:main"', setup.read_text())
    return names


def test_the_packages_declare_their_commands():
    names = _commands()
    assert {"compass-train", "compass-eval", "compass-infer", "compassnet_node",
            "perception_node", "grasp_node", "compass-stack", "compass-demo"} <= set(names)


@pytest.mark.parametrize("name", _commands())
def test_help(name, ros_env):
    out = subprocess.run([str(BIN / name), "--help"], capture_output=True, text=True, timeout=120, env=ros_env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "usage" in out.stdout.lower() or "parameters" in out.stdout.lower(), out.stdout[:500]
