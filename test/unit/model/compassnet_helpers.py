"""Test helpers: a tiny real transformers text model saved to disk, tiny configs and synthetic scenes.

Synthetic scenes have the benchmark's sample keys (docs/DEVELOPING.md) so the model and training code
run before (and independently of) the benchmark generator.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from compass_perception.benchmark.dataset import pad_categories
from compass_perception.benchmark.vocabulary import CATEGORIES
from compass_perception.model.configuration_compassnet import CompassNetConfig, ExperimentConfig, config_from_dict


def make_tiny_bert(directory: Path) -> Path:
    """Save a tiny random BertModel + the MiniLM tokenizer (bert-base-uncased vocab) to `directory`."""
    from compass_perception.model.text_encoder import minilm_path
    from transformers import AutoTokenizer, BertConfig, BertModel

    torch.manual_seed(0)
    cfg = BertConfig(
        vocab_size=30522, hidden_size=16, num_hidden_layers=1, num_attention_heads=2,
        intermediate_size=32, max_position_embeddings=64,
    )
    BertModel(cfg).save_pretrained(directory)
    AutoTokenizer.from_pretrained(str(minilm_path()), local_files_only=True).save_pretrained(directory)
    return directory


def _byte_chars() -> list[str]:
    """The 256 printable stand-ins byte-level BPE uses for bytes (GPT-2 convention)."""
    bs = list(range(ord("!"), ord("~") + 1)) + list(range(ord("¡"), ord("¬") + 1)) + list(range(ord("®"), ord("ÿ") + 1))
    cs, n = bs[:], 0
    for b in range(256):
        if b not in bs:
            bs.append(b)
            cs.append(256 + n)
            n += 1
    return [chr(c) for c in cs]


def make_tiny_roberta(directory: Path) -> Path:
    """Save a tiny random RobertaModel with a byte-level tokenizer (no merges) to `directory`."""
    from transformers import RobertaConfig, RobertaModel, RobertaTokenizer

    torch.manual_seed(0)
    vocab = {t: i for i, t in enumerate(["<s>", "<pad>", "</s>", "<unk>", "<mask>", *_byte_chars()])}
    RobertaTokenizer(vocab=vocab, merges=[]).save_pretrained(directory)
    cfg = RobertaConfig(
        vocab_size=len(vocab), hidden_size=16, num_hidden_layers=1, num_attention_heads=2,
        intermediate_size=32, max_position_embeddings=80,
    )
    RobertaModel(cfg).save_pretrained(directory)
    return directory


def tiny_model_dict(text_dir: Path, **sections: dict) -> dict:
    """Model section of a tiny config (fast on 1 thread) using the text model at `text_dir`."""
    model = {
        "encoder": {"dim": 32, "num_centres": [16, 8], "group_sizes": [8, 4], "sa_dims": [16, 32], "ref_points": 64},
        "text": {"kind": "hf", "path": str(text_dir)},
        "ici": {"num_regions": 4, "group_size": 8, "group_ref_points": 64, "num_heads": 2},
        "bcr": {"dim": 8, "num_pos": 8, "num_neg": 8},
        "head": {"hidden": 16},
    }
    for key, val in sections.items():
        model.setdefault(key, {})
        if isinstance(val, dict):
            model[key].update(val)
        else:
            model[key] = val
    return model


def tiny_config(text_dir: Path, train: dict | None = None, **sections: dict) -> ExperimentConfig:
    """Tiny ExperimentConfig for tests."""
    t = {"batch_size": 4, "points_per_object": 64, "log_every": 1, "warmup_steps": 2}
    t.update(train or {})
    return config_from_dict({"model": tiny_model_dict(text_dir, **sections), "train": t})


def tiny_model_config(text_dir: Path, **sections: dict) -> CompassNetConfig:
    """Tiny CompassNetConfig for tests."""
    return tiny_config(text_dir, **sections).model


TEXTS = ["I want to cut paper", "something to pour water with", "I want to play music"]


def synthetic_sample(rng: np.random.Generator, n_obj: int = 3, points: int = 64, negative: bool = False) -> dict:
    """One scene: `n_obj` blobs on a line; the target's upper half carries the affordance."""
    pts, inst = [], []
    for k in range(n_obj):
        pts.append(rng.normal(size=(points, 3)).astype(np.float32) * 0.03 + np.array([0.2 * k, 0, 0], np.float32))
        inst.append(np.full(points, k, np.int64))
    p, i = np.concatenate(pts), np.concatenate(inst)
    target = -1 if negative else int(rng.integers(n_obj))
    aff = ((i == target) & (p[:, 2] > 0)).astype(np.float32)
    return {
        "points": p, "instance": i, "affordance": aff,
        "text": TEXTS[2] if negative else TEXTS[int(rng.integers(2))],
        "target_instance": target, "negative": negative, "affordance_name": "none" if negative else "cut",
        "query_id": "q", "composition_id": "c", "pair": "p",
    }


class SyntheticScenes(torch.utils.data.Dataset):
    """A deterministic list of synthetic samples (every 4th one negative)."""

    def __init__(self, n: int, seed: int = 0, points: int = 64, n_obj: int = 3):
        rng = np.random.default_rng(seed)
        self.samples = [synthetic_sample(rng, n_obj, points, negative=(j % 4 == 3)) for j in range(n)]

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, i: int) -> dict:
        return self.samples[i]

    def intents(self) -> tuple[list[str], list[int]]:
        """Texts and intent categories (collate_scenes' rule), for the intent-classifier warm start."""
        return ([s["text"] for s in self.samples],
                [len(CATEGORIES) if s["negative"] else s["target_instance"] for s in self.samples])


def collate_scenes(samples: list[dict]) -> dict:
    """Pad to the longest N with the benchmark's collate contract (instance -1 = padding)."""
    n = max(len(s["points"]) for s in samples)
    b = len(samples)
    points = torch.zeros(b, n, 3)
    inst = torch.full((b, n), -1, dtype=torch.long)
    aff = torch.zeros(b, n)
    for j, s in enumerate(samples):
        m = len(s["points"])
        points[j, :m] = torch.from_numpy(s["points"])
        inst[j, :m] = torch.from_numpy(s["instance"])
        aff[j, :m] = torch.from_numpy(s["affordance"])
    return {
        "points": points, "instance": inst, "affordance": aff,
        "lengths": torch.tensor([len(s["points"]) for s in samples]),
        "text": [s["text"] for s in samples],
        "target_instance": torch.tensor([s["target_instance"] for s in samples]),
        "negative": torch.tensor([s["negative"] for s in samples]),
        "affordance_name": [s["affordance_name"] for s in samples],
        # blob k of every synthetic scene stands for category k (the auxiliary category loss's labels)
        "instance_category": pad_categories([np.arange(int(s["instance"].max()) + 1) for s in samples]),
        # ... so a positive asks for its target's category, a negative for "none" (the last class)
        "intent_category": torch.tensor([len(CATEGORIES) if s["negative"] else s["target_instance"] for s in samples]),
    }
