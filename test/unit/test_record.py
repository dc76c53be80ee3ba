"""benchmarks/record.py stores a command's JSON result with its commit, command and load."""

import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
RECORD = REPO / "benchmarks" / "record.py"


def _record(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(RECORD), *args], capture_output=True, text=True, timeout=60)


def test_stdout_result_is_stored_with_its_provenance(tmp_path):
    out = tmp_path / "r.json"
    run = _record("--out", str(out), "--", sys.executable, "-c", "print('{\"p50_ms\": 12.5}')")
    assert run.returncode == 0, run.stderr
    stored = json.loads(out.read_text())
    assert stored["result"] == {"p50_ms": 12.5}
    p = stored["provenance"]
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    assert p["commit"] == head and "-c" in p["command"] and p["cpus"] >= 1
    assert p["load_average_1min"] >= 0 and isinstance(p["modified_files"], list)


def test_written_file_is_read_instead_of_stdout(tmp_path):
    written, out = tmp_path / "w.json", tmp_path / "r.json"
    code = f"import json; open({str(written)!r}, 'w').write(json.dumps([1, 2])); print('not json')"
    assert _record("--out", str(out), "--written", str(written), "--", sys.executable, "-c", code).returncode == 0
    assert json.loads(out.read_text())["result"] == [1, 2]


def test_a_failing_or_silent_command_writes_nothing(tmp_path):
    out = tmp_path / "r.json"
    failed = _record("--out", str(out), "--", sys.executable, "-c", "import sys; sys.exit(3)")
    assert failed.returncode == 3 and "exited with 3" in failed.stderr
    silent = _record("--out", str(out), "--", sys.executable, "-c", "print('hello')")
    assert silent.returncode == 2 and "no JSON result" in silent.stderr
    assert not out.exists()
