"""compass-finetune-text-encoder: the encoder's layers learn the intent classes, reproducibly; text.path loads it."""

import importlib
import json
import sys
from pathlib import Path

import pytest
import torch
from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
from compass_perception.model.configuration_compassnet import TextEncoderConfig
from compass_perception.model.fetch_text_encoder import sha256
from compass_perception.model.text_encoder import TextEncoder
from compass_perception.training import finetune_text as ft

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
encode_texts = importlib.import_module("probe_text_ceiling").encode_texts

CATS = sorted(CATEGORY_INDEX)[:2]
QUERIES = [{"text": f"{verb} the {thing}", "target_category": CATS[i % 2]}
           for i, (verb, thing) in enumerate([("slice", "bread"), ("pour", "tea"), ("cut", "cheese"),
                                              ("fill", "cup"), ("chop", "onion"), ("serve", "soup")])]
QUERIES.append({"text": "play some music"})  # no category: the "none" class


def _encoder(text_dir: Path) -> TextEncoder:
    torch.manual_seed(0)
    return TextEncoder(TextEncoderConfig(kind="hf", path=str(text_dir), freeze=False), out_dim=8)


def test_finetune_moves_every_layer_lowers_the_loss_and_repeats(tiny_text_dir, tmp_path):
    enc = _encoder(tiny_text_dir)
    before = {k: v.clone() for k, v in enc.backbone.state_dict().items()}
    losses = ft.finetune(enc, QUERIES, epochs=40, lr=1e-3, batch=4, seed=0, progress=False)
    assert len(losses) == 70  # 7 queries x 40 epochs / batch 4
    assert sum(losses[-10:]) / 10 < 0.5 * sum(losses[:10]) / 10
    changed = [k for k, v in enc.backbone.state_dict().items() if v.dtype.is_floating_point
               and not torch.equal(v, before[k])]
    assert any(".layer.0." in k for k in changed) and any("embeddings" in k for k in changed)
    assert not enc.backbone.training  # back in eval mode for the embeddings
    emb = encode_texts(enc, [q["text"] for q in QUERIES])
    assert all(abs(float(e.norm()) - 1) < 1e-5 for e in emb.values())
    again = _encoder(tiny_text_dir)
    assert ft.finetune(again, QUERIES, epochs=40, lr=1e-3, batch=4, seed=0, progress=False) == losses
    saved = TextEncoder(TextEncoderConfig(kind="hf", path=str(ft.save_encoder(enc, tmp_path / "ft"))), out_dim=8)
    again_emb = encode_texts(saved, [q["text"] for q in QUERIES])
    assert all(torch.allclose(again_emb[t], emb[t], atol=1e-5) for t in emb)  # what text.path would load


def test_cli_writes_a_loadable_encoder_with_its_record_and_repeats(tiny_bench, tiny_text_dir, tmp_path, capsys):
    args = ["--data", str(tiny_bench), "--text-path", str(tiny_text_dir), "--epochs", "0.1", "--batch", "8",
            "--no-progress"]
    assert ft.main([*args, "--out", str(tmp_path / "a")]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    record = json.loads((tmp_path / "a" / ft.RECORD_FILE).read_text())
    assert printed["weights_sha256"] == record["weights_sha256"] == sha256(tmp_path / "a" / "model.safetensors")
    assert record["base_sha256"] == sha256(tiny_text_dir / "model.safetensors")
    train, rephrased = ft.training_rows(ft.BenchmarkDir(tiny_bench))
    assert record["finetune_queries"] == len(train) + len(rephrased) > len(train) > 0
    assert record["steps"] == int(record["finetune_queries"] * 0.1 / 8)
    assert record["weights_sha256"] != record["base_sha256"]
    TextEncoder(TextEncoderConfig(kind="hf", path=str(tmp_path / "a")), out_dim=8)  # what text.path loads
    assert ft.main([*args, "--out", str(tmp_path / "b")]) == 0  # seeded: the same weights again
    assert json.loads((tmp_path / "b" / ft.RECORD_FILE).read_text())["weights_sha256"] == record["weights_sha256"]
    with pytest.raises(SystemExit):
        ft.main([*args, "--out", str(tmp_path / "a")])  # never overwrites
    assert "exists" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        ft.main([*args, "--epochs", "0", "--out", str(tmp_path / "c")])


def test_calibration_holdout_leaves_the_calibration_purposes_out(tiny_bench, tiny_text_dir, tmp_path):
    bench = ft.BenchmarkDir(tiny_bench)
    held = ft.calibration_purposes(0)
    train, rephrased = ft.training_rows(bench, held)
    every_train = [q for q in bench.queries if q["split"] == "train"]
    assert len(train) == sum(q.get("purpose") not in held for q in every_train) < len(every_train)
    assert not {q.get("purpose") for q in train + rephrased} & held  # neither read nor drawn by a rephrasing
    args = ["--data", str(tiny_bench), "--text-path", str(tiny_text_dir), "--epochs", "0.05", "--batch", "8",
            "--no-progress", "--calibration-holdout", "--out", str(tmp_path / "held")]
    assert ft.main(args) == 0
    record = json.loads((tmp_path / "held" / ft.RECORD_FILE).read_text())
    assert record["calibration_holdout"] is True and record["finetune_queries"] == len(train) + len(rephrased)


def _training_only_templates(rows):
    from compass_perception.benchmark.queries import TRAINING_TEMPLATES

    return {q["template"] for q in rows} & {t for ts in TRAINING_TEMPLATES.values() for t in ts}


def _second_round_purposes(rows):
    from compass_perception.benchmark.vocabulary import MORE_NEGATIVE_PURPOSES, MORE_PURPOSES

    return {q["purpose"] for q in rows} & ({p for v in MORE_PURPOSES.values() for p in v} | set(MORE_NEGATIVE_PURPOSES))


@pytest.mark.parametrize(("flag", "option", "new_in"), [
    ("--extra-templates", "templates", _training_only_templates),
    ("--more-purposes", "more", _second_round_purposes),
])
def test_rephrasing_options_draw_their_training_only_phrasings(tiny_bench, tiny_text_dir, tmp_path, flag, option,
                                                                new_in):
    """Each rephrasing option's additions appear in some rephrasings, in none without it, and in the record.

    --extra-templates adds the training-only templates, --more-purposes the second round of purposes.
    """
    bench = ft.BenchmarkDir(tiny_bench)
    plain, rows = ft.training_rows(bench)[1], ft.training_rows(bench, **{option: True})[1]
    assert len(plain) == len(rows)
    assert not new_in(plain) and new_in(rows)
    args = ["--data", str(tiny_bench), "--text-path", str(tiny_text_dir), "--epochs", "0.05", "--batch", "8",
            "--no-progress", flag, "--out", str(tmp_path / "out")]
    assert ft.main(args) == 0
    assert json.loads((tmp_path / "out" / ft.RECORD_FILE).read_text())[flag[2:].replace("-", "_")] is True
