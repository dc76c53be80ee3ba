"""BENCHMARKS.md is what benchmarks/make_benchmarks_md.py renders from the stored result JSONs."""

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def _module():
    spec = importlib.util.spec_from_file_location("make_benchmarks_md", REPO / "benchmarks" / "make_benchmarks_md.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


def test_committed_benchmarks_md_matches_the_stored_jsons():
    # a figure typed into BENCHMARKS.md by hand, or a JSON changed without re-rendering, fails here
    assert _module().render() == (REPO / "BENCHMARKS.md").read_text()


def test_operating_point_helpers_read_the_sweep():
    mod = _module()
    sweep = {"sweep": [{"threshold": 0.1, "target_accuracy": 0.8, "abstention_accuracy": 0.85},
                       {"threshold": 0.2, "target_accuracy": 0.7, "abstention_accuracy": 0.92},
                       {"threshold": 0.3, "target_accuracy": 0.5, "abstention_accuracy": 0.99}]}
    assert mod._best90(sweep)["threshold"] == 0.2
    assert mod._at(sweep, 0.3)["target_accuracy"] == 0.5
    assert mod._at(sweep, 0.4) is None and mod._best90({"sweep": []}) is None
    assert mod._reaches(mod._best90(sweep)) == "stays below"
    assert mod._reaches({"target_accuracy": 0.9, "abstention_accuracy": 0.95}) == "reaches"


def test_targets_hold_each_val_threshold_against_the_whole_split_too(tmp_path, monkeypatch):
    # a threshold that passes 90% / 90% on the 1000 samples but not on the whole split is not marked met there
    import json
    mod = _module()
    d = tmp_path / "main" / "compassnet"
    d.mkdir(parents=True)
    unseen = {"aiou": 0.2, "target_instance_accuracy": 0.91, "abstention_accuracy": 0.902, "n_positive": 775,
              "n_negative": 225}
    files = {"eval_val_calibration.json": {"abstain_threshold": 0.1},
             "sweep_test_unseen_full.json": {"sweep": [{"threshold": 0.1, "target_accuracy": 0.912,
                                                        "abstention_accuracy": 0.889}]}}
    for name, body in files.items():
        (d / name).write_text(json.dumps(body))
    monkeypatch.setattr(mod, "RESULTS", tmp_path)
    monkeypatch.setattr(mod, "MAIN_ROWS", {"compassnet": mod.MainRow("X")})
    lines: list[str] = []
    mod.targets(lines, {"compassnet": {"unseen": unseen, "seen": unseen}})
    rows = [line for line in lines if line.startswith("| X")]
    assert rows[0].endswith("| 91.00% | yes |") and rows[1].endswith("| 90.20% | yes |")
    assert rows[2] == ("| X, val threshold by the balanced rule (`--calibrate`) (0.1), whole split: target-instance"
                       " / abstention accuracy (unseen) >= 90% / 90% | 91.20% / 88.90% | NO |")
    assert len(rows) == 3  # no floor or templates calibration stored: no rows for them


def test_a_preregistered_row_is_labelled_so_and_decided_on_both_sample_sets(tmp_path, monkeypatch):
    # the calibration-only purposes rule is post hoc on the runs it was built from; on a PREREGISTERED row the
    # table says so and prints PASS only where the 1000 samples and the whole split both reach 90% / 90%
    import json
    mod = _module()
    cal_sweep = [[0.1, 0.0, 0.93], [0.12, 0.0, 0.95]]  # (threshold, target, abstention) rows of a calibration
    for key, whole_abstention in (("post", 0.905), ("pre", 0.899)):
        d = tmp_path / "main" / key
        d.mkdir(parents=True)
        files = {"eval_val_calibration_floor.json": {"abstain_threshold": 0.1, "sweep": cal_sweep},
                 "eval_val_calibration_purposes.json": {"abstain_threshold": 0.12, "sweep": cal_sweep},
                 "sweep_test_unseen.json": {"sweep": [{"threshold": 0.12, "target_accuracy": 0.91,
                                                       "abstention_accuracy": 0.92}]},
                 "sweep_test_unseen_full.json": {"sweep": [
                     {"threshold": t, "target_accuracy": 0.91, "abstention_accuracy": whole_abstention}
                     for t in (0.1, 0.12)]}}
        for name, body in files.items():
            (d / name).write_text(json.dumps(body))
    monkeypatch.setattr(mod, "RESULTS", tmp_path)
    monkeypatch.setattr(mod, "HOLDOUT_RUNS", (("post", "C"), ("pre", "C, again")))
    monkeypatch.setattr(mod, "PREREGISTERED", {"pre": ("written down first", "post")})
    monkeypatch.setattr(mod, "MAIN_ROWS", {"post": mod.MainRow("P"), "pre": mod.MainRow("Q")})
    lines: list[str] = []
    mod.purpose_calibration(lines)
    rows = [line for line in lines if line.startswith("| C")]
    assert rows[0].startswith("| C | 0.12 (no tie) | 91.00% / 92.00% | 91.00% / 90.50% | both |")
    assert rows[1].startswith("| C, again (pre-registered) | 0.12 (no tie) | 91.00% / 92.00% | 91.00% / 89.90% | no |")
    verdicts = [line for line in lines if line.startswith("The pre-registered test")]
    assert len(verdicts) == 1 and "written down first" in verdicts[0] and "**FAIL**." in verdicts[0]
    # its sweep is the repeated row's at every threshold: said so, and not called independent evidence
    assert "row it repeats (P) at 1 of the 1 thresholds" in verdicts[0]
    assert verdicts[0].endswith("is not independent evidence for it.")
    (tmp_path / "main" / "pre" / "sweep_test_unseen.json").write_text(json.dumps(
        {"sweep": [{"threshold": 0.12, "target_accuracy": 0.905, "abstention_accuracy": 0.92}]}))
    lines = []
    mod.purpose_calibration(lines)
    verdict = next(line for line in lines if line.startswith("The pre-registered test"))
    assert verdict.endswith("at 0 of the 1 thresholds from 0.06 to 0.24.")  # no claim of a repeat
