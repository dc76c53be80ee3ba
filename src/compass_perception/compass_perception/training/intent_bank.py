"""Written training intents: people-style phrasings swapped in for the benchmark's generated query texts.

The benchmark's queries come from templates and purpose lists; a robot user speaks otherwise ("My guests
arrive in ten minutes and the cheese board still needs slicing", "hand me the scissors", "where do I hold
it to pour?"). A bank file (the form of benchmark/training_intents.json) holds intents written per
(category, affordance) in several styles, plus negatives nothing in the library affords. With
train.intents set, each training query's text is replaced, with probability train.intent_rate, by a
random bank intent with the same meaning:
- a positive query: an intent of its (target category, affordance);
- a negative whose purpose names an absent category: an intent of that (category, affordance), which is
  just as absent;
- any other negative: a bank negative.
Queries without a matching bank entry keep their text. Labels never change. The bank's texts also join
the intent classifier's warm start. Evaluation intents (benchmark/people_intents.json) are a different
file, by different writers, and a bank that repeats one of them is refused.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from compass_perception.benchmark.vocabulary import CATEGORIES, CATEGORY_INDEX

EVALUATION_INTENTS = Path(__file__).resolve().parents[1] / "benchmark" / "people_intents.json"


def _normal(text: str) -> str:
    return " ".join("".join(ch for ch in text.lower() if ch.isalnum() or ch.isspace()).split())


def load_intents(path: str | Path) -> list[dict]:
    """The `intents` list of an intent file, checked against the vocabulary."""
    doc = json.loads(Path(path).read_text())
    out = []
    for e in doc["intents"]:
        if e["style"] != "negative":
            cat = CATEGORIES.get(e["category"])
            if cat is None or e["affordance"] not in cat.affordances:
                raise ValueError(f"{path}: intent {e['text']!r} has category {e['category']!r} / affordance "
                                 f"{e['affordance']!r}, which the vocabulary does not have")
        out.append(e)
    return out


class IntentBank:
    """Training intents by (category, affordance), plus negatives; `rate` is the swap probability."""

    def __init__(self, path: str | Path, rate: float = 0.5, evaluation: str | Path | None = EVALUATION_INTENTS):
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"intent swap rate must be in [0, 1], got {rate}")
        self.rate = rate
        entries = load_intents(path)
        if evaluation is not None and Path(evaluation).is_file():
            held = {_normal(e["text"]) for e in load_intents(evaluation)}
            clash = [e["text"] for e in entries if _normal(e["text"]) in held]
            if clash:
                raise ValueError(f"{path} repeats {len(clash)} evaluation intents (e.g. {clash[0]!r}); "
                                 "evaluation intents are never trained on")
        self.by_key: dict[tuple[str, str], list[dict]] = {}
        self.negatives: list[dict] = []
        for e in entries:
            if e["style"] == "negative":
                self.negatives.append(e)
            else:
                self.by_key.setdefault((e["category"], e["affordance"]), []).append(e)

    def __len__(self) -> int:
        return sum(map(len, self.by_key.values())) + len(self.negatives)

    def pool(self, query: dict) -> list[dict]:
        """The bank entries (text, category, affordance, style) that mean what `query` means (maybe none)."""
        if query["kind"] == "positive":
            return self.by_key.get((query["target_category"], query["affordance"]), [])
        if query.get("purpose_category"):
            return self.by_key.get((query["purpose_category"], query["affordance"]), [])
        return self.negatives

    def text(self, query: dict, rng: np.random.Generator) -> str:
        """`query`'s text, or with probability `rate` a bank intent of the same meaning."""
        pool = self.pool(query)
        if not pool or rng.random() >= self.rate:
            return query["text"]
        return pool[int(rng.integers(len(pool)))]["text"]

    def intents(self) -> tuple[list[str], list[int]]:
        """Every bank text with its intent_category (the intent classifier's warm start)."""
        texts, labels = [], []
        for (cat, _), pool in self.by_key.items():
            texts += [e["text"] for e in pool]
            labels += [CATEGORY_INDEX[cat]] * len(pool)
        texts += [e["text"] for e in self.negatives]
        labels += [len(CATEGORY_INDEX)] * len(self.negatives)
        return texts, labels
