import json
import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from compass_perception.model.modeling_compassnet import CompassNet
from compass_perception.training.train import build_optimizer, clip_gradients, cosine_lambda, train
from compassnet_helpers import SyntheticScenes, collate_scenes, tiny_config

HELPERS = Path(__file__).resolve().parents[1] / "model"


def test_tiny_run_writes_model_log_curve_and_resumes(tiny_text_dir, tmp_path):
    """A 6-step run writes final/, metrics.jsonl, curve.png; --resume continues to a larger max_steps."""
    cfg = tiny_config(tiny_text_dir, train={"epochs": 3, "max_steps": 6, "checkpoint_every_steps": 2})
    data, val = SyntheticScenes(12, seed=0), SyntheticScenes(4, seed=1)
    final = train(cfg, data, val, tmp_path / "run", collate_scenes, progress=False)
    assert (final / "model.safetensors").is_file() and (final / "config.yaml").is_file()
    assert (tmp_path / "run" / "curve.png").stat().st_size > 1000
    rows = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    steps = [r["step"] for r in rows if r["kind"] == "train"]
    assert steps == [1, 2, 3, 4, 5, 6]
    assert any(r["kind"] == "val" and "val_loss" in r for r in rows)
    assert {"ici_lr", "bcr_lr", "backbone_lr", "loss", "gn_backbone"} <= set(rows[0])
    CompassNet.from_pretrained(final)
    cfg2 = tiny_config(tiny_text_dir, train={"epochs": 3, "max_steps": 8, "checkpoint_every_steps": 2})
    train(cfg2, data, val, tmp_path / "run", collate_scenes, resume=True, progress=False)
    rows = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if r["kind"] == "train"][-2:] == [7, 8]
    summary = json.loads((tmp_path / "run" / "train_summary.json").read_text())
    assert summary["steps"] == 8


def test_resume_reads_the_text_encoder_from_the_resumed_config(tiny_text_dir, tmp_path):
    """A run resumed with its text encoder in another directory (another machine, a rebuilt encoder) resumes.

    The checkpoint records the old path; the resuming config's path is the one that counts.
    """
    import shutil

    old = shutil.copytree(tiny_text_dir, tmp_path / "first_machine" / "tiny_bert")
    data = SyntheticScenes(12, seed=0)
    train(tiny_config(old, train={"epochs": 3, "max_steps": 2, "checkpoint_every_steps": 2}), data, None,
          tmp_path / "run", collate_scenes, progress=False)
    shutil.rmtree(old)
    cfg = tiny_config(tiny_text_dir, train={"epochs": 3, "max_steps": 4, "checkpoint_every_steps": 2})
    train(cfg, data, None, tmp_path / "run", collate_scenes, resume=True, progress=False)
    rows = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if r["kind"] == "train"] == [1, 2, 3, 4]


def test_category_match_run_warm_starts_the_intent_classifier(tiny_text_dir, tmp_path, capsys):
    """With head.match_categories a fresh run fits the intent classifier first, logged, with a bar.

    A resume does not, and a training set without intents() is refused with a message naming the fix.
    """
    head = {"intent_match": True, "match_categories": True, "match_instance_level": True}
    cfg = tiny_config(tiny_text_dir, train={"epochs": 1, "max_steps": 2, "intent_warm_start_steps": 50},
                      head=head, loss={"lambda_cat": 0.5})
    data = SyntheticScenes(8, seed=0)
    train(cfg, data, None, tmp_path / "run", collate_scenes, progress=True)
    err = capsys.readouterr().err
    assert re.search(r"intent classifier warm start: encoding \d+ distinct texts of 8 training intents", err)
    assert "encode intents: 100%" in err
    # (synthetic labels are the random target slot, so one text carries several: accuracy below 1)
    assert re.search(r"intent classifier warm start: 50 steps, training accuracy 0\.\d{3}", err)
    cfg2 = tiny_config(tiny_text_dir, train={"epochs": 2, "max_steps": 3, "intent_warm_start_steps": 50},
                       head=head, loss={"lambda_cat": 0.5})
    train(cfg2, data, None, tmp_path / "run", collate_scenes, resume=True, progress=False)
    assert "warm start" not in capsys.readouterr().err
    plain = torch.utils.data.Subset(data, range(8))
    with pytest.raises(ValueError, match="intent_warm_start_steps"):
        train(cfg, plain, None, tmp_path / "run2", collate_scenes, progress=False)


def test_a_frozen_intent_classifier_keeps_its_warm_start_fit(tiny_text_dir, tmp_path):
    """freeze_intent_classifier: training moves the other weights, not the warm-started text classifier."""
    head = {"intent_match": True, "match_categories": True, "match_instance_level": True}
    data = SyntheticScenes(8, seed=0)

    def run(name, steps, freeze):
        cfg = tiny_config(tiny_text_dir, head=head, loss={"lambda_cat": 0.5},
                          train={"epochs": 4, "max_steps": steps, "intent_warm_start_steps": 20,
                                 "freeze_intent_classifier": freeze})
        return CompassNet.from_pretrained(train(cfg, data, None, tmp_path / name, collate_scenes, progress=False))

    one, three, moved = run("one", 1, True), run("three", 3, True), run("moved", 3, False)
    w = [m.match.text_category.weight for m in (one, three, moved)]
    assert torch.equal(w[0], w[1]) and not torch.equal(w[1], w[2])
    first = next(iter(one.point_encoder.state_dict()))  # the point encoder's first tensor did move
    assert not torch.equal(one.point_encoder.state_dict()[first], three.point_encoder.state_dict()[first])
    with pytest.raises(ValueError, match="freeze_intent_classifier needs"):
        train(tiny_config(tiny_text_dir, train={"max_steps": 1, "freeze_intent_classifier": True}), data, None,
              tmp_path / "plain", collate_scenes, progress=False)


def test_same_seed_same_weights(tiny_text_dir, tmp_path):
    """Two runs with the same seed and data give identical weights."""
    cfg = tiny_config(tiny_text_dir, train={"epochs": 1, "max_steps": 3})
    data = SyntheticScenes(12, seed=0)
    a = CompassNet.from_pretrained(train(cfg, data, None, tmp_path / "a", collate_scenes, progress=False))
    b = CompassNet.from_pretrained(train(cfg, data, None, tmp_path / "b", collate_scenes, progress=False))
    for (ka, va), (_, vb) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        assert torch.equal(va, vb), ka


def test_optimizer_groups_and_clipping(tiny_text_dir):
    """Module-specific learning rates; backbone clipped at 1.0 and auxiliary modules at 5.0."""
    cfg = tiny_config(tiny_text_dir)
    model = CompassNet(cfg.model)
    opt = build_optimizer(model, cfg)
    lrs = {g["name"]: g["lr"] for g in opt.param_groups}
    assert lrs == {"backbone": 3e-4, "ici": 3e-4, "bcr": 1e-4}
    for p in model.parameters():
        p.grad = torch.full_like(p, 10.0)
    clip_gradients(model, cfg)
    groups = model.parameter_groups()
    norm = lambda ps: float(torch.norm(torch.stack([p.grad.norm() for p in ps])))  # noqa: E731
    assert abs(norm(groups["backbone"]) - 1.0) < 1e-4
    assert abs(norm(groups["ici"] + groups["bcr"]) - 5.0) < 1e-4
    f = cosine_lambda(100, 10)
    assert f(0) == 0.1 and f(9) == 1.0 and abs(f(100)) < 1e-9


DDP_SCRIPT = """
import sys
sys.path.insert(0, {helpers!r})
import torch
torch.set_num_threads(1)
from pathlib import Path
from compassnet_helpers import SyntheticScenes, collate_scenes, tiny_config
from compass_perception.training.train import train
cfg = tiny_config(Path({text!r}), train={{"epochs": 2, "max_steps": 3, "batch_size": 2}})
train(cfg, SyntheticScenes(8, seed=0), None, Path({out!r}), collate_scenes, progress=False)
"""


def test_ddp_two_processes_gloo(tiny_text_dir, tmp_path):
    """Torchrun with 2 CPU processes (gloo) trains without code changes and writes one final model."""
    script = tmp_path / "ddp_run.py"
    script.write_text(DDP_SCRIPT.format(helpers=str(HELPERS), text=str(tiny_text_dir), out=str(tmp_path / "run")))
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    with socket.socket() as sock:  # a free port for the rendezvous (port 0 hangs torchrun)
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    cmd = [
        sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
        "--master_addr", "127.0.0.1", "--master_port", str(port), str(script),
    ]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((tmp_path / "run" / "train_summary.json").read_text())
    assert summary["world_size"] == 2 and summary["steps"] == 3
    CompassNet.from_pretrained(tmp_path / "run" / "final")


def test_composition_queries_collate(tmp_path):
    """CompositionQueries + collate_multi on a generated tiny benchmark: one point draw, Q GT rows."""
    import pytest
    from compass_perception.training.multiquery import CompositionQueries, collate_multi

    root = Path(__file__).resolve().parents[3] / "data" / "tiny"
    if not (root / "manifest.json").is_file():
        pytest.skip("data/tiny not generated (compass-dataset generate --size tiny --seed 0 --out data/tiny)")
    ds = CompositionQueries(root, "train", points_per_object=64, queries=3)
    batch = collate_multi([ds[0], ds[1]])
    q = len(batch["text"])
    assert batch["points"].shape[0] == 2 and batch["affordance"].shape == (q, batch["points"].shape[1])
    assert batch["scene_index"].tolist() == [0] * (q // 2) + [1] * (q - q // 2)
    assert ((batch["affordance"].sum(1) == 0) == batch["negative"]).all()
    assert batch["instance_category"].shape[0] == 2  # one row per scene, not per query
