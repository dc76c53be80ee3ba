"""benchmarks/probe_text_finetune.py: the encoder's own layers learn the intent classes, reproducibly."""

import importlib
import sys
from pathlib import Path

import torch
from compass_perception.benchmark.vocabulary import CATEGORY_INDEX
from compass_perception.model.configuration_compassnet import TextEncoderConfig
from compass_perception.model.text_encoder import TextEncoder

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
probe = importlib.import_module("probe_text_finetune")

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
    losses = probe.finetune(enc, QUERIES, epochs=40, lr=1e-3, batch=4, seed=0, progress=False)
    assert len(losses) == 70  # 7 queries x 40 epochs / batch 4
    assert sum(losses[-10:]) / 10 < 0.5 * sum(losses[:10]) / 10
    changed = [k for k, v in enc.backbone.state_dict().items() if v.dtype.is_floating_point
               and not torch.equal(v, before[k])]
    assert any(".layer.0." in k for k in changed) and any("embeddings" in k for k in changed)
    assert not enc.backbone.training  # back in eval mode for the embeddings
    emb = probe.encode_texts(enc, [q["text"] for q in QUERIES])
    assert all(abs(float(e.norm()) - 1) < 1e-5 for e in emb.values())
    again = _encoder(tiny_text_dir)
    assert probe.finetune(again, QUERIES, epochs=40, lr=1e-3, batch=4, seed=0, progress=False) == losses
    saved = TextEncoder(TextEncoderConfig(kind="hf", path=str(probe.save_encoder(enc, tmp_path / "ft"))), out_dim=8)
    again_emb = probe.encode_texts(saved, [q["text"] for q in QUERIES])
    assert all(torch.allclose(again_emb[t], emb[t], atol=1e-5) for t in emb)  # what text.path would load
