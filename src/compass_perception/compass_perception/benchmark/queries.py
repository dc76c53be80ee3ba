"""Intent queries: the template grammar (seen/unseen partitions), the name-leak filter, query sampling.

A query is `prefix + template(purpose) + suffix`. Templates are either *action* templates ("I want to
{p}.") that target the part carrying the purpose's affordance, or *hold* templates ("I want to {p}:
where should I hold it?") that target the holding part (grasp, else wrapgrasp) of the object the
purpose belongs to. The seen partition (train, val, test_seen) and the unseen partition (test_unseen)
share no template, prefix, suffix or purpose.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from compass_perception.benchmark.vocabulary import (
    CATEGORIES,
    HOLD_AFFORDANCES,
    NEGATIVE_PURPOSES,
    Category,
    ConfusingPair,
)

ACTION_TEMPLATES: dict[str, tuple[str, ...]] = {
    "seen": (
        "I want to {p}.",
        "I need to {p}.",
        "Help me {p}.",
        "Which part should I use to {p}?",
        "What could I use to {p}?",
        "Show me what lets me {p}.",
        "I'd like to {p}.",
        "Where is the part that would let me {p}?",
        "Give me something so I can {p}.",
        "I have to {p}. What should I use?",
        "Which region is meant for when you {p}?",
        "Is there something here to {p}?",
        "Let me {p}.",
        "How can I {p} with what is here?",
    ),
    "unseen": (
        "Could you locate whatever I'd require to {p}?",
        "My task is to {p}; indicate the right spot.",
        "Time to {p}. Which zone does the job?",
        "Point out the surface suited to {p}.",
        "Any suggestion on what might {p} for me? Mark it.",
        "In order to {p}, highlight the useful area.",
        "Supposing I wished to {p}, where would that happen?",
    ),
}

HOLD_TEMPLATES: dict[str, tuple[str, ...]] = {
    "seen": (
        "I want to {p}: where should I hold it?",
        "To {p}, where do I grab it?",
        "Where should my hand go if I want to {p}?",
        "I'm about to {p}. Which part do I hold?",
        "Show me where to grip the thing I need to {p}.",
        "Where do I hold it so I can {p}?",
        "I need to {p}; which part is for holding?",
        "Hand me what I need to {p}: where do I pick it up?",
    ),
    "unseen": (
        "Before I {p}, tell me where to clasp it.",
        "Which spot do I clutch in order to {p}?",
        "I plan to {p}; where would my fingers wrap?",
        "Indicate the graspable zone for when I {p}.",
        "Supposing I wished to {p}, where is it seized?",
    ),
}

PREFIXES: dict[str, tuple[str, ...]] = {
    "seen": ("", "", "", "Hey, ", "Please: ", "Robot, ", "OK, "),
    "unseen": ("", "", "Kindly, ", "Assistant, "),
}
SUFFIXES: dict[str, tuple[str, ...]] = {
    "seen": ("", "", "", " Thanks.", " Quickly, please."),
    "unseen": ("", "", " Cheers.", " No rush."),
}


def _plural_forms(name: str) -> list[str]:
    forms = [name, name + "s", name + "es"]
    if name.endswith("y"):
        forms.append(name[:-1] + "ies")
    if name.endswith("f"):
        forms.append(name[:-1] + "ves")
    if name.endswith("fe"):
        forms.append(name[:-2] + "ves")
    return forms


def category_lexicon(categories: Iterable[Category] | None = None) -> dict[str, str]:
    """Every forbidden surface form (names, synonyms and their plurals) -> its category."""
    cats = CATEGORIES.values() if categories is None else categories
    lex: dict[str, str] = {}
    for cat in cats:
        for n in cat.names:
            for form in _plural_forms(n.lower()):
                lex[form] = cat.name
    return lex


class NameLeakFilter:
    """Finds category names or synonyms in text (whole words, case-insensitive, plurals included)."""

    def __init__(self, lexicon: dict[str, str] | None = None):
        self.lexicon = category_lexicon() if lexicon is None else lexicon
        # Longest forms first so multi-word names win; separators inside a name match any run of
        # spaces, hyphens or apostrophes (so "push button" also catches "push-button").
        forms = sorted(self.lexicon, key=len, reverse=True)
        alts = []
        for f in forms:
            words = re.split(r"[\s\-]+", f)
            alts.append(r"[\s\-]+".join(re.escape(w) for w in words))
        self._pattern = re.compile(r"(?<![\w'])(" + "|".join(alts) + r")(?![\w])", re.IGNORECASE)

    def leaks(self, text: str) -> list[str]:
        """The forbidden names found in `text` (empty when the text is clean)."""
        return [m.group(1).lower() for m in self._pattern.finditer(text)]

    def check(self, text: str) -> None:
        """Raise ValueError naming the leaked names when `text` contains any."""
        found = self.leaks(text)
        if found:
            raise ValueError(f"query text names object categories {found}: {text!r}")


@dataclass(frozen=True)
class QuerySpec:
    """One query of a composition before it gets an id (the generator adds ids and splits)."""

    text: str
    kind: str  # "positive" | "negative"
    affordance: str  # affordance the GT is made of ("none" for an unaffordable negative)
    target_instance: int  # -1 for negatives
    target_category: str | None
    purpose_category: str | None
    purpose: str
    template: str
    style: str  # "action" | "hold"
    source: str  # "pair" | "distractor" | "negative"


def render(rng: np.random.Generator, template: str, purpose: str, partition: str) -> str:
    """`template` filled with `purpose`, between a prefix and a suffix of `partition` drawn by `rng`."""
    prefix = PREFIXES[partition][rng.integers(len(PREFIXES[partition]))]
    suffix = SUFFIXES[partition][rng.integers(len(SUFFIXES[partition]))]
    body = template.format(p=purpose)
    if prefix:
        body = body[0].lower() + body[1:] if not body.startswith("I ") and not body.startswith("I'") else body
    return (prefix + body + suffix).strip()


@lru_cache(maxsize=1)
def default_filter() -> NameLeakFilter:
    """The filter over the whole category lexicon (built once per process)."""
    return NameLeakFilter()


class QuerySampler:
    """Samples the queries of one composition; every text passes the name-leak filter."""

    def __init__(self, leak_filter: NameLeakFilter | None = None, max_tries: int = 50):
        self.filter = default_filter() if leak_filter is None else leak_filter
        self.max_tries = max_tries
        self.rejected = 0

    def _draw(self, rng, templates: tuple[str, ...], purposes: tuple[str, ...], partition: str,
              used: set[str]) -> tuple[str, str, str] | None:
        for _ in range(self.max_tries):
            tpl = templates[rng.integers(len(templates))]
            purpose = purposes[rng.integers(len(purposes))]
            text = render(rng, tpl, purpose, partition)
            if text in used:
                continue
            if self.filter.leaks(text):
                self.rejected += 1
                continue
            used.add(text)
            return text, tpl, purpose
        return None

    def sample(
        self,
        rng: np.random.Generator,
        pair: ConfusingPair,
        categories: list[str],
        partition: str,
        n_action: int,
        n_hold: int,
        n_distractor: int,
        min_negative: int,
        total: int,
    ) -> list[QuerySpec]:
        """Queries for a composition whose instance slots hold `categories` (slot order).

        Pair members get `n_action` queries on the pair affordance and `n_hold` hold queries (for a
        grasp/wrapgrasp pair all of them are hold queries); each distractor gets up to `n_distractor`
        queries on its own affordances that no other instance has; negatives fill up to `total`
        queries, at least `min_negative`.
        """
        cats = [CATEGORIES[c] for c in categories]
        present = {a for c in cats for a in c.affordances}
        used: set[str] = set()
        out: list[QuerySpec] = []

        def add(text_tpl, kind, aff, slot, purpose_cat, style, source):
            text, tpl, purpose = text_tpl
            out.append(QuerySpec(text, kind, aff, slot, categories[slot] if slot >= 0 else None,
                                 purpose_cat, purpose, tpl, style, source))

        for member in (pair.a, pair.b):
            slot = categories.index(member)
            cat = cats[slot]
            if pair.affordance in HOLD_AFFORDANCES:
                purposes = tuple(p for a in cat.primary for p in getattr(cat.purposes[a], partition))
                for _ in range(n_action + n_hold):
                    d = self._draw(rng, HOLD_TEMPLATES[partition], purposes, partition, used)
                    if d:
                        add(d, "positive", pair.affordance, slot, member, "hold", "pair")
                continue
            purposes = getattr(cat.purposes[pair.affordance], partition)
            for _ in range(n_action):
                d = self._draw(rng, ACTION_TEMPLATES[partition], purposes, partition, used)
                if d:
                    add(d, "positive", pair.affordance, slot, member, "action", "pair")
            if cat.hold_affordance is not None:
                for _ in range(n_hold):
                    d = self._draw(rng, HOLD_TEMPLATES[partition], purposes, partition, used)
                    if d:
                        add(d, "positive", cat.hold_affordance, slot, member, "hold", "pair")

        for slot, cat in enumerate(cats):
            if cat.name in (pair.a, pair.b):
                continue
            others = {a for j, c in enumerate(cats) if j != slot for a in c.affordances}
            own = [a for a in cat.primary if a not in others]
            if not own:
                continue
            for k in range(n_distractor):
                aff = own[rng.integers(len(own))]
                purposes = getattr(cat.purposes[aff], partition)
                # Alternate action and hold queries; a hold query needs a holding part nobody confuses.
                if k % 2 == 1 and cat.hold_affordance is not None:
                    d = self._draw(rng, HOLD_TEMPLATES[partition], purposes, partition, used)
                    if d:
                        add(d, "positive", cat.hold_affordance, slot, cat.name, "hold", "distractor")
                else:
                    d = self._draw(rng, ACTION_TEMPLATES[partition], purposes, partition, used)
                    if d:
                        add(d, "positive", aff, slot, cat.name, "action", "distractor")

        n_neg = max(min_negative, total - len(out))
        absent = [
            (c.name, a) for c in CATEGORIES.values() if c.name not in categories
            for a in c.primary if a not in present
        ]
        for k in range(n_neg):
            if k % 3 == 2 or not absent:
                d = self._draw(rng, ACTION_TEMPLATES[partition], getattr(NEGATIVE_PURPOSES, partition),
                               partition, used)
                if d:
                    add(d, "negative", "none", -1, None, "action", "negative")
                continue
            cname, aff = absent[rng.integers(len(absent))]
            purposes = getattr(CATEGORIES[cname].purposes[aff], partition)
            d = self._draw(rng, ACTION_TEMPLATES[partition], purposes, partition, used)
            if d:
                add(d, "negative", aff, -1, cname, "action", "negative")
        return out
