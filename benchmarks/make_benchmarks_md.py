"""Write BENCHMARKS.md from the stored evaluation JSONs of CompassNet, the baseline and the ablations.

    # 1. copy run outputs into the repo (benchmarks/results/compassnet/), 2. render BENCHMARKS.md
    .venv/bin/python benchmarks/make_benchmarks_md.py \
        --collect-main compassnet=runs/compassnet_main global_baseline=runs/global_main \
        --collect-ablations runs/ablations
    .venv/bin/python benchmarks/make_benchmarks_md.py          # re-render from the stored JSONs only

Each run directory holds eval_test_seen.json / eval_test_unseen.json (compass-eval --json --out),
eval_val_calibration.json, train_summary.json and final/config.yaml. Latency and parameter counts come
from benchmarks/results/compassnet/latency.json (benchmarks/bench_compassnet.py --out).
"""

from __future__ import annotations

import argparse
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import yaml
from compass_perception.benchmark.vocabulary import CATEGORIES, EXTRA_PURPOSES

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results" / "compassnet"
FILES = (
    "eval_test_seen.json", "eval_test_unseen.json", "eval_val_calibration.json", "train_summary.json", "row.json",
    # read by the sweep table, the targets table and the findings where a run has them
    "sweep_test_unseen.json", "sweep_test_unseen_full.json", "eval_val_calibration_floor.json",
    "eval_val_calibration_templates.json", "eval_val_calibration_purposes.json",
)
ROW_LABELS = {
    "full": "CompassNet (ICI + BCR)",
    "no_ici": "without ICI (global fusion, BCR kept)",
    "no_background": "without background token",
    "no_group_loss": "without group loss L_grp",
    "no_gated_propagation": "without gated propagation",
    "no_bcr": "without BCR",
    "no_tg_softmax": "without TG-Softmax",
    "no_tp_hardneg": "without TP-HardNeg",
    "global_baseline": "global-fusion baseline (without ICI and BCR)",
    "intent_match_bilinear": "with bilinear intent matching (project addition, earlier config/compassnet.yaml)",
    "intent_match": "with category-factorised intent matching, object level from the match (config/compassnet.yaml)",
}
@dataclass(frozen=True)
class MainRow:
    """A main-table row: its label, the baseline its unseen aIoU is held against, the run it resumed."""

    label: str
    baseline: str | None = None  # same-budget baseline row for the aIoU-ratio target (None: baseline rows)
    continues: str | None = None  # budget-B rows: the budget-A row whose checkpoint they resumed
    ours: bool = True  # a CompassNet row (checked against the targets)


def _pair(key: str, label: str, budget_b: bool = True) -> dict[str, MainRow]:
    """A budget-A row and, when run, its budget-B continuation (key + '_long')."""
    rows = {key: MainRow(f"{label}, budget A", "global_baseline")}
    if budget_b:
        rows[key + "_long"] = MainRow(f"{label}, budget B", "global_baseline_long", continues=key)
    return rows


MPNET_FT = ("CompassNet + category-factorised intent matching, object level from the match, training-only "
            "purposes, all-mpnet-base-v2 fine-tuned on the training intents (mpnet-intents)")
TPL0 = ("CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
        "and templates from step 0, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents "
        "with the training-only templates too, without the calibration purposes (mpnet-intents-held-tpl)")
MORE0 = ("CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
         "of both rounds from step 0, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents "
         "with both rounds too, without the calibration purposes (mpnet-intents-held-more)")
MAIN_ROWS: dict[str, MainRow] = {
    "compassnet": MainRow("CompassNet (ICI + BCR), budget A", "global_baseline"),
    "global_baseline": MainRow("Global-fusion baseline (PointRefer-style), budget A", ours=False),
    "compassnet_long": MainRow("CompassNet (ICI + BCR), budget B", "global_baseline_long", continues="compassnet"),
    "global_baseline_long": MainRow("Global-fusion baseline (PointRefer-style), budget B", continues="global_baseline",
                                    ours=False),
    "compassnet_longer": MainRow("CompassNet (ICI + BCR), budget C (no baseline at this budget)",
                                 continues="compassnet_long"),
    **_pair("match", "CompassNet + bilinear intent matching"),
    **_pair("match_noise", "CompassNet + bilinear intent matching + sentence noise (head.match_noise 1.0)"),
    **_pair("category", "CompassNet + category-factorised intent matching", budget_b=False),
    **_pair("category_level", "CompassNet + category-factorised intent matching, object level from the match"),
    **_pair("category_level_mpnet", "CompassNet + category-factorised intent matching, object level from the match, "
            "all-mpnet-base-v2 text encoder"),
    **_pair("category_holdout", "CompassNet + category-factorised intent matching, object level from the match, "
            "calibration hold-out (train.calibration_holdout)"),
    **_pair("category_level_extra", "CompassNet + category-factorised intent matching, object level from the "
            "match, training-only purposes (train.extra_purposes)"),
    **_pair("category_level_mpnet_ft", MPNET_FT),
    "category_level_mpnet_ft_longer": MainRow(f"{MPNET_FT}, budget C (no baseline at this budget)",
                                              continues="category_level_mpnet_ft_long"),
    # budget A of this run trained but was not evaluated: its train_summary.json alone is stored
    "category_holdout_mpnet_ft_long": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes, "
        "calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the calibration "
        "purposes (mpnet-intents-held), budget B", "global_baseline_long", continues="category_holdout_mpnet_ft"),
    "category_holdout_mpnet_ft_longer": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes, "
        "calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the calibration "
        "purposes (mpnet-intents-held), budget C (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_long"),
    "category_holdout_mpnet_ft_longest": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes, "
        "calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the calibration "
        "purposes (mpnet-intents-held), budget D (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_longer"),
    # budget C of the same recipe plus train.extra_templates, resumed from the same step-1600 checkpoint
    "category_holdout_mpnet_ft_tpl_longer": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
        "and templates, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the "
        "calibration purposes (mpnet-intents-held), budget C (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_long"),
    # the same recipe with training-only templates from step 0 and in the encoder's fine-tune
    **_pair("category_holdout_mpnet_ft_tpl0", TPL0),
    "category_holdout_mpnet_ft_tpl0_longer": MainRow(f"{TPL0}, budget C (no baseline at this budget)",
                                                     continues="category_holdout_mpnet_ft_tpl0_long"),
    # budget C of the budget-C recipe plus train.more_purposes, resumed from the same step-1600 checkpoint
    "category_holdout_mpnet_ft_more_longer": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
        "of both rounds, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the "
        "calibration purposes (mpnet-intents-held), budget C (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_long"),
    # a second training of that recipe by the same command: the pre-registered test of --calibration-purposes
    "category_holdout_mpnet_ft_more_longer_2": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
        "of both rounds, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the "
        "calibration purposes (mpnet-intents-held), second training, budget C (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_long"),
    "category_holdout_mpnet_ft_more_longest_2": MainRow(
        "CompassNet + category-factorised intent matching, object level from the match, training-only purposes "
        "of both rounds, calibration hold-out, all-mpnet-base-v2 fine-tuned on the training intents without the "
        "calibration purposes (mpnet-intents-held), second training, budget D (no baseline at this budget)",
        continues="category_holdout_mpnet_ft_more_longer_2"),
    # the same recipe with both rounds of training-only purposes from step 0 and in the encoder's fine-tune
    **_pair("category_holdout_mpnet_ft_more0", MORE0),
    "category_holdout_mpnet_ft_more0_longer": MainRow(f"{MORE0}, budget C (no baseline at this budget)",
                                                      continues="category_holdout_mpnet_ft_more0_long"),
}

PAPER_MAIN = [
    ("PointRefer (LASO)", 10.52, 79.3, 0.260, 0.079, 8.47, 75.8, 0.232, 0.082),
    ("GLANCE", 14.18, 87.5, 0.296, 0.077, 11.82, 85.2, 0.268, 0.075),
    ("CompassNet", 18.20, 89.2, 0.368, 0.061, 15.36, 87.4, 0.339, 0.059),
]
PAPER_ABLATION = {
    "full": 18.20, "no_ici": 15.24, "no_background": 17.58, "no_group_loss": 17.26, "no_gated_propagation": 16.93,
    "no_bcr": 16.70, "no_tg_softmax": 17.28, "no_tp_hardneg": 17.62, "global_baseline": 13.80,
}


def collect(src: Path, dst: Path) -> None:
    """Copy a run's result files (not its weights) into the repo."""
    dst.mkdir(parents=True, exist_ok=True)
    for name in FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, dst / name)
    if (src / "final" / "config.yaml").is_file():
        shutil.copy2(src / "final" / "config.yaml", dst / "config.yaml")


def load(d: Path, name: str) -> dict | None:
    """JSON file or None."""
    p = d / name
    return json.loads(p.read_text()) if p.is_file() else None


def pct(x: float | None) -> str:
    """Fraction as a percentage with 2 decimals."""
    return "n/a" if x is None else f"{100 * x:.2f}"


def num(x: float | None, nd: int = 3) -> str:
    """Number with nd decimals."""
    return "n/a" if x is None else f"{x:.{nd}f}"


def budget(d: Path) -> str:
    """'steps x batch at points/object' from the stored config and summary (two phases for budget B)."""
    summ, cfg = load(d, "train_summary.json"), d / "config.yaml"
    if summ is None or not cfg.is_file():
        return "n/a"
    t = yaml.safe_load(cfg.read_text())["train"]
    first_key = MAIN_ROWS[d.name].continues if d.name in MAIN_ROWS else None
    if first_key:  # resumed from the budget-A run with multi-query batches
        first = load(d.parent / first_key, "train_summary.json")
        if first is None:
            return "n/a"
        extra = summ["steps"] - first["steps"]
        q = t["queries_per_composition"]
        return (f"{first_key}'s budget ({first['steps']} steps), then {extra} steps x {t['batch_size']} "
                f"compositions x {q} queries ({extra * t['batch_size'] * q} query samples, warm restart of the "
                "cosine schedule)")
    samples = summ["steps"] * t["batch_size"]
    return f"{summ['steps']} steps x batch {t['batch_size']} ({samples} samples), {t['points_per_object']} pts/object"


def n_eval(d: Path) -> str:
    """Samples evaluated per test split."""
    s, u = load(d, "eval_test_seen.json"), load(d, "eval_test_unseen.json")
    if not s or not u:
        return "n/a"
    return f"{s['n_positive'] + s['n_negative']} seen / {u['n_positive'] + u['n_negative']} unseen"


def main_table(lines: list[str]) -> dict:
    """Paper-style main table; returns the unseen figures for the targets section."""
    lines += [
        "| method | seen aIoU | AUC | SIM | MAE | seen target acc. | unseen aIoU | AUC | SIM | MAE "
        "| unseen target-instance acc. | unseen choice acc. | unseen abstention acc. | unseen false activation |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    out = {}
    for key, row in MAIN_ROWS.items():
        label = row.label
        d = RESULTS / "main" / key
        s, u = load(d, "eval_test_seen.json"), load(d, "eval_test_unseen.json")
        if not s or not u:
            lines.append(f"| {label} | not run | | | | | | | | | | | | |")
            continue
        out[key] = {"seen": s, "unseen": u}
        shipped = load(SHIPPED, "metrics.json") or {}
        if shipped.get("row") == key:
            label += " **(shipped checkpoint)**"
        lines.append(
            f"| {label} | {pct(s['aiou'])} | {pct(s['auc'])} | {num(s['sim'])} | {num(s['mae'])} | "
            f"{pct(s['target_instance_accuracy'])} | "
            f"{pct(u['aiou'])} | {pct(u['auc'])} | {num(u['sim'])} | {num(u['mae'])} | "
            f"{pct(u['target_instance_accuracy'])} | {pct(u.get('choice_accuracy'))} | "
            f"{pct(u['abstention_accuracy'])} | {num(u['false_activation'])} |"
        )
    lines.append("")
    for key, row in MAIN_ROWS.items():
        d = RESULTS / "main" / key
        if (d / "config.yaml").is_file():
            cal = load(d, "eval_val_calibration.json") or {}
            on = "val's held-out-purpose queries" if cal.get("calibration_queries") == "held-out purposes" else "val"
            lines.append(
                f"- {row.label}: budget {budget(d)}; evaluated on {n_eval(d)} samples at 2048 pts/object; "
                f"abstention threshold {cal.get('abstain_threshold', 'n/a')} chosen on {on}."
            )
    return out


def targets(lines: list[str], main: dict) -> None:
    """Issue targets, measured."""
    if "compassnet" not in main:
        lines.append("No CompassNet evaluation stored yet.")
        return
    rows = []
    for key, row in MAIN_ROWS.items():
        base = row.baseline
        if key in main and base in main and main[base]["unseen"]["aiou"]:
            ratio = main[key]["unseen"]["aiou"] / main[base]["unseen"]["aiou"]
            name, budget_name = row.label.rsplit(", budget ", 1)
            rows.append((f"budget {budget_name}: {name} unseen aIoU / baseline unseen aIoU >= 1.28", f"{ratio:.2f}x",
                         ratio >= 1.28))
    for key, row in MAIN_ROWS.items():
        if key not in main or not row.ours:
            continue
        u = main[key]["unseen"]
        rows.append((f"{row.label}: target-instance accuracy (unseen positives) >= 90%",
                     pct(u["target_instance_accuracy"]) + "%", (u["target_instance_accuracy"] or 0) >= 0.9))
        rows.append((f"{row.label}: abstention accuracy (unseen negatives) >= 90%",
                     pct(u["abstention_accuracy"]) + "%", (u["abstention_accuracy"] or 0) >= 0.9))
        # the same run's val thresholds read off its test_unseen sweeps: the 1000 samples (the balanced rule's
        # point is the two rows above) and, where swept, the whole split
        d = RESULTS / "main" / key
        for name, rule in (("eval_val_calibration.json", "the balanced rule (`--calibrate`)"),
                           ("eval_val_calibration_floor.json", "`--min-abstention 0.9`"),
                           ("eval_val_calibration_templates.json", "`--min-abstention 0.9 --calibration-templates`"),
                           ("eval_val_calibration_purposes.json", "`--min-abstention 0.9 --calibration-templates "
                            "--calibration-purposes` " + _rule_status(key))):
            for sweep, where in (("sweep_test_unseen.json", ""), ("sweep_test_unseen_full.json", ", whole split")):
                if sweep == "sweep_test_unseen.json" and name == "eval_val_calibration.json":
                    continue
                cal, at = _calibration_point(d, name, sweep)
                if at:
                    rows.append((f"{row.label}, val threshold by {rule} ({cal['abstain_threshold']}){where}: "
                                 "target-instance / abstention accuracy (unseen) >= 90% / 90%",
                                 f"{pct(at['target_accuracy'])}% / {pct(at['abstention_accuracy'])}%",
                                 _meets90(at)))
    lat = load(RESULTS, "latency.json")
    if lat:
        p50 = lat["latency_ms"]["4x2048"]["with_bcr/cached_intent"]["p50"]
        rows.append(("inference p50, 4 x 2048 points, 2 threads <= 100 ms", f"{p50:.1f} ms", p50 <= 100))
    big = load(RESULTS, "latency_mpnet.json")
    if big:
        p50 = big["latency_ms"]["4x2048"]["with_bcr/new_intent"]["p50"]
        rows.append((f"inference p50, 4 x 2048 points, 2 threads <= 100 ms, {big['checkpoint']}, a new intent "
                     "(all-mpnet-base-v2 runs)", f"{p50:.1f} ms", p50 <= 100))
    lines += ["| target | measured | met |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {'yes' if c else 'NO'} |" for a, b, c in rows]
    sampling_error(lines, main)


def sampling_error(lines: list[str], main: dict) -> None:
    """How far a 90% accuracy on the 1000-sample test_unseen evaluation can move by sampling alone."""
    counts = {(m["unseen"].get("n_positive"), m["unseen"].get("n_negative")) for m in main.values()}
    if len(counts) != 1:  # said only of one sample shared by every row
        return
    (n_pos, n_neg), = counts
    if not (n_pos and n_neg):
        return
    lines += [
        "",
        f"Each 1000-sample test_unseen evaluation holds {n_pos} positives and {n_neg} negatives, "
        f"so at 90% the standard error is {100 * (0.09 / n_pos) ** 0.5:.1f} points for target-instance accuracy and "
        f"{100 * (0.09 / n_neg) ** 0.5:.1f} points for abstention accuracy (binomial, sqrt(0.9 x 0.1 / n)): "
        "a row within a",
        "point of 90% / 90% is not told apart from it by these samples. So where a run was also swept on the whole",
        "split (the rows marked whole split), a val threshold meets the 90% / 90% target only if it passes on both.",
    ]


def paper_ablation(row: str) -> str:
    """The paper's seen aIoU for an ablation row ('-' for rows the paper does not have)."""
    return f"{PAPER_ABLATION[row]:.2f}" if row in PAPER_ABLATION else "-"


def ablation_table(lines: list[str]) -> None:
    """Ablation rows with one reduced budget."""
    lines += [
        "| row | seen aIoU | unseen aIoU | unseen AUC | unseen SIM | unseen target acc. | unseen abstention "
        "| paper seen aIoU (their data) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    budgets, missing = set(), []
    for row, label in ROW_LABELS.items():
        d = RESULTS / "ablations" / row
        s, u = load(d, "eval_test_seen.json"), load(d, "eval_test_unseen.json")
        if not s or not u:
            missing.append(label)
            lines.append(f"| {label} | not run | | | | | | {paper_ablation(row)} |")
            continue
        budgets.add(budget(d) + f"; eval {n_eval(d)}")
        lines.append(
            f"| {label} | {pct(s['aiou'])} | {pct(u['aiou'])} | {pct(u['auc'])} | {num(u['sim'])} | "
            f"{pct(u['target_instance_accuracy'])} | {pct(u['abstention_accuracy'])} | {paper_ablation(row)} |"
        )
    lines.append("")
    for b in sorted(budgets):
        lines.append(f"- Budget of every ablation row: {b}.")
    if missing:
        lines.append(f"- Not run in the time available: {', '.join(missing)}.")


def _meets90(point: dict | None) -> bool:
    """Whether an operating point (a sweep row) reaches the issue's 90% target-instance and 90% abstention."""
    return bool(point) and point["target_accuracy"] >= 0.9 and point["abstention_accuracy"] >= 0.9


def _reaches(best: dict | None) -> str:
    """'reaches' or 'stays below', for an operating point against the issue's 90% / 90%."""
    return "reaches" if _meets90(best) else "stays below"


def text_ceiling(lines: list[str]) -> None:
    """The text-only probe's figures (benchmarks/probe_text_ceiling.py)."""
    probe = load(RESULTS, "text_ceiling.json")
    if not probe:
        lines.append("Not measured yet (run benchmarks/probe_text_ceiling.py).")
        return
    lines += [
        "`benchmarks/probe_text_ceiling.py` gives a probe the scene's object categories (perfect recognition)",
        "and lets it choose from the intent's frozen MiniLM sentence embedding alone. What it reaches on",
        "test_unseen is a rough ceiling for a model that reads intents through that embedding (a probe, not a proof):",
        "",
        "| split | positives | kNN over training queries | linear probe | chance |",
        "|---|---|---|---|---|",
    ]
    for split, r in probe["splits"].items():
        lines.append(f"| {split} | {r['n_positive']} | {pct(r['knn_accuracy'])} | {pct(r['linear_accuracy'])} | "
                     f"{pct(r['chance'])} |")
    ab = probe.get("abstaining")
    if not ab:
        return
    at, best = ab["unseen_at_val_threshold"], ab["unseen_best_with_abstention_90"]
    lines += [
        "",
        f"With abstention (a linear softmax over all {ab['classes'] - 1} library categories plus \"none\", trained on",
        "every training query, again with perfect recognition; the score is the best present category's",
        "probability, what head.match_categories computes):",
        "",
        "| threshold | test_unseen target-instance acc. | test_unseen abstention acc. |",
        "|---|---|---|",
        f"| {ab['val_threshold']} (compass-eval's rule on val) | {pct(at['target_accuracy'])} | "
        f"{pct(at['abstention_accuracy'])} |",
    ]
    if best:
        lines.append(f"| {best['threshold']} (oracle: best on test_unseen itself with abstention >= 90%) | "
                     f"{pct(best['target_accuracy'])} | {pct(best['abstention_accuracy'])} |")
    hold = probe.get("abstaining_holdout")
    if hold:
        hat, hbest = hold["unseen_at_val_threshold"], hold["unseen_best_with_abstention_90"]
        lines.append(f"| {hold['val_threshold']} (train.calibration_holdout: trained on {hold['n_train_queries']} "
                     "queries without the calibration purposes, threshold by the same rule on val's queries with "
                     f"them) | {pct(hat['target_accuracy'])} | {pct(hat['abstention_accuracy'])} |")
        if hbest:
            lines.append(f"| {hbest['threshold']} (oracle for that probe) | {pct(hbest['target_accuracy'])} | "
                         f"{pct(hbest['abstention_accuracy'])} |")
    lines += [
        "",
        f"Choice accuracy of this probe on test_unseen: {pct(ab['unseen_choice_accuracy'])}%. With perfect",
        "object recognition and a threshold picked on the test split, reading held-out phrasings through this",
        f"embedding {_reaches(best)} the issue's 90% target-instance accuracy at 90% abstention.",
    ]
    big = load(RESULTS, "text_ceiling_mpnet.json")
    if big:
        u, bab = big["splits"]["test_unseen"], big["abstaining"]
        bat, bbest = bab["unseen_at_val_threshold"], bab["unseen_best_with_abstention_90"]
        lines += [
            "",
            "The same probes over a larger sentence encoder, all-mpnet-base-v2 (`--text-path`, 110M parameters",
            "against MiniLM's 23M; docs/compassnet.md says how to get it): test_unseen choice "
            f"{pct(u['linear_accuracy'])}% (linear),",
            f"{pct(bat['target_accuracy'])}% target at {pct(bat['abstention_accuracy'])}% abstention at the val "
            "threshold, "
            f"{pct(bbest['target_accuracy'])}% at",
            f"{pct(bbest['abstention_accuracy'])}% with the oracle one: a stronger text encoder moves the ceiling "
            f"and {_reaches(bbest)} 90% on both.",
        ]
        bh = big.get("abstaining_holdout")
        if bh:
            at_h = bh["unseen_at_val_threshold"]
            lines.append(f"With the calibration hold-out it gets {pct(at_h['target_accuracy'])}% at "
                         f"{pct(at_h['abstention_accuracy'])}% (threshold {bh['val_threshold']}).")
    phrasing_variety(lines, [("MiniLM", probe), ("all-mpnet-base-v2", big)])
    finetuned(lines, [("MiniLM", probe, load(RESULTS, "text_ceiling_finetuned.json")),
                      ("all-mpnet-base-v2", big, load(RESULTS, "text_ceiling_finetuned_mpnet.json"))])


def _probe_cell(r: dict) -> str:
    """An abstaining probe's test_unseen 'best target accuracy with abstention >= 90% / choice accuracy'."""
    best = r["unseen_best_with_abstention_90"]
    return f"{pct(best and best['target_accuracy'])} / {pct(r['unseen_choice_accuracy'])}"


def phrasing_variety(lines: list[str], probes: list[tuple[str, dict | None]]) -> None:
    """The abstaining probe trained on fewer seen purposes (probe_text_ceiling.py's phrasing_variety)."""
    variety = [(name, p["phrasing_variety"]) for name, p in probes if p and p.get("phrasing_variety")]
    if not variety:
        return
    counts = [r["purposes_per_list"] for r in variety[0][1]["rows"]]
    lines += [
        "",
        "Would more varied training phrasings close the gap? The abstaining probe trained on the queries of only",
        "the first k seen purposes of every (category, affordance) (and the same share of the seen negative",
        "purposes); each cell is test_unseen target-instance accuracy at the best threshold with at least 90%",
        "abstention (oracle threshold) / choice accuracy:",
        "",
        "| text encoder | " + " | ".join(f"k = {k}" for k in counts) + " | fit per log(k) | k for 90% (extrapolated) |",
        "|---|" + "---|" * (len(counts) + 2),
    ]
    for name, pv in variety:
        cells = [f"{pct(r['unseen_best_target_accuracy_with_abstention_90'])} / {pct(r['unseen_choice_accuracy'])}"
                 for r in pv["rows"]]
        need = pv["fit"]["extrapolated_purposes_for_90"]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {100 * pv['fit']['slope_per_log_purpose']:+.1f} | "
                     f"{'n/a' if need is None else f'{need:.0f}'} |")
    lines += [
        "",
        "A straight line in log(k) through these points, extended beyond the data (an extrapolation, not a",
        "measurement), puts 90% at about " + " and ".join(
            f"{pv['fit']['extrapolated_purposes_for_90']:.0f} ({name})"
            for name, pv in variety if pv["fit"]["extrapolated_purposes_for_90"] is not None)
        + " seen purposes per",
        f"(category, affordance), against the benchmark's {max(counts)}, for a probe with perfect object recognition.",
    ]
    measured = [(name, p) for name, p in probes if p and p.get("extra_purposes")]
    if not measured:
        return
    n_lists = len(EXTRA_PURPOSES)
    per_list = (sum(len(v) for v in EXTRA_PURPOSES.values()) + sum(
        len(p.seen) for c in CATEGORIES.values() for p in c.purposes.values())) / n_lists
    lines += [
        "",
        f"Measured instead of extrapolated: the same probe trained on the training queries plus 2 rephrasings of each "
        f"with the training-only purposes (`vocabulary.EXTRA_PURPOSES`, {per_list:.0f} phrasings per list on average; "
        "what `train.extra_purposes` gives CompassNet):",
        "",
        "| text encoder | k = 4 | with training-only purposes | at val's threshold, k = 4 "
        "| with training-only purposes |",
        "|---|---|---|---|---|",
    ]
    for name, probe in measured:
        base, ab = probe["abstaining"], probe["extra_purposes"]
        cell = [_probe_cell(r) for r in (base, ab)]
        thr = [f"{pct(r['unseen_at_val_threshold']['target_accuracy'])} / "
               f"{pct(r['unseen_at_val_threshold']['abstention_accuracy'])}" for r in (base, ab)]
        lines.append(f"| {name} | {cell[0]} | {cell[1]} | {thr[0]} | {thr[1]} |")
    lines += [
        "",
        "(best target accuracy with abstention >= 90% / choice accuracy; then target / abstention accuracy at the",
        "threshold compass-eval's rule picks on val.) Five times the phrasings do not buy what the line promised:",
        "the held-out phrasings need knowledge the sentence embedding lacks (docs/compassnet.md).",
    ]


def finetuned(lines: list[str], probes: list[tuple[str, dict | None, dict | None]]) -> None:
    """The abstaining probe on a fine-tuned encoder (benchmarks/probe_text_finetune.py) beside the frozen one."""
    rows = [(name, frozen, ft) for name, frozen, ft in probes if frozen and ft and frozen.get("extra_purposes")]
    if not rows:
        return

    lines += [
        "",
        "Or fine-tune the encoder itself (`benchmarks/probe_text_finetune.py`): every layer trained as an intent",
        "classifier (library category or none) on the training queries and their rephrasings with the",
        "training-only purposes, then the same probe on its embeddings. Cells as above (best target accuracy with",
        "abstention >= 90%, oracle threshold / choice accuracy, test_unseen):",
        "",
        "| text encoder | fine-tuning | frozen | frozen, with training-only purposes | fine-tuned "
        "| fine-tuned, with training-only purposes |",
        "|---|---|---|---|---|---|",
    ]
    for name, frozen, ft in rows:
        lines.append(f"| {name} | {ft['epochs']:g} epoch of {ft['finetune_queries']} queries, "
                     f"{ft['finetune_minutes']:.0f} min | {_probe_cell(frozen['abstaining'])} | "
                     f"{_probe_cell(frozen['extra_purposes'])} | {_probe_cell(ft['abstaining'])} | "
                     f"{_probe_cell(ft['extra_purposes'])} |")
    scored = [(ft[k]["unseen_best_with_abstention_90"], ft[k]["unseen_at_val_threshold"], name)
              for name, _, ft in rows for k in ("abstaining", "extra_purposes")
              if ft[k]["unseen_best_with_abstention_90"]]
    if not scored:
        return
    best, at, name = max(scored, key=lambda r: r[0]["target_accuracy"])
    lines += [
        "",
        f"With the encoder's own weights fitted to the training intents the probe {_reaches(best)} 90% target "
        f"accuracy at 90% abstention: best {pct(best['target_accuracy'])}% at {pct(best['abstention_accuracy'])}% "
        f"({name}), with perfect object recognition and a threshold chosen on test_unseen, so a ceiling, not a "
        f"result; at the threshold val picks it is {pct(at['target_accuracy'])}% at "
        f"{pct(at['abstention_accuracy'])}%. CompassNet trained on such an encoder: the rows marked mpnet-intents.",
    ]


#: (label, stored `compass-eval --sweep --split test_unseen` JSON) for the operating-point table
SWEEPS = (
    ("shipped, full views", RESULTS / "main" / "category_level_long" / "sweep_test_unseen.json"),
    ("shipped, partial views (the stack's)", RESULTS / "camera_views" / "sweep_test_unseen_partial.json"),
    ("calibration hold-out, full views", RESULTS / "main" / "category_holdout_long" / "sweep_test_unseen.json"),
    ("training-only purposes, full views",
     RESULTS / "main" / "category_level_extra_long" / "sweep_test_unseen.json"),
    ("all-mpnet-base-v2 text encoder, full views",
     RESULTS / "main" / "category_level_mpnet_long" / "sweep_test_unseen.json"),
    ("all-mpnet-base-v2 text encoder, partial views",
     RESULTS / "camera_views" / "sweep_test_unseen_partial_mpnet.json"),
    ("fine-tuned all-mpnet-base-v2 (mpnet-intents) + training-only purposes, full views",
     RESULTS / "main" / "category_level_mpnet_ft_long" / "sweep_test_unseen.json"),
    ("fine-tuned all-mpnet-base-v2 (mpnet-intents) + training-only purposes, partial views",
     RESULTS / "camera_views" / "sweep_test_unseen_partial_mpnet_ft.json"),
    ("mpnet-intents + training-only purposes, budget C, full views",
     RESULTS / "main" / "category_level_mpnet_ft_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes + calibration hold-out, full views",
     RESULTS / "main" / "category_holdout_mpnet_ft_long" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes + calibration hold-out, budget C, full views",
     RESULTS / "main" / "category_holdout_mpnet_ft_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes + calibration hold-out, budget D, full views",
     RESULTS / "main" / "category_holdout_mpnet_ft_longest" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes and templates + calibration hold-out, budget C, full views",
     RESULTS / "main" / "category_holdout_mpnet_ft_tpl_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held-tpl + training-only purposes and templates from step 0 + calibration hold-out, budget C, "
     "full views", RESULTS / "main" / "category_holdout_mpnet_ft_tpl0_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes of both rounds + calibration hold-out, budget C, full views",
     RESULTS / "main" / "category_holdout_mpnet_ft_more_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held-more + training-only purposes of both rounds from step 0 + calibration hold-out, "
     "budget C, full views", RESULTS / "main" / "category_holdout_mpnet_ft_more0_longer" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes of both rounds + calibration hold-out, budget C, second training, "
     "full views", RESULTS / "main" / "category_holdout_mpnet_ft_more_longer_2" / "sweep_test_unseen.json"),
    ("mpnet-intents-held + training-only purposes of both rounds + calibration hold-out, budget D, second training, "
     "full views", RESULTS / "main" / "category_holdout_mpnet_ft_more_longest_2" / "sweep_test_unseen.json"),
)


def operating_points(lines: list[str]) -> None:
    """Target-instance vs abstention accuracy on test_unseen over thresholds (compass-eval --sweep)."""
    found = [(label, load(path.parent, path.name)) for label, path in SWEEPS]
    found = [(label, sw) for label, sw in found if sw]
    if not found:
        lines.append("Not measured yet (compass-eval --sweep).")
        return
    shown = [0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.2, 0.22, 0.24, 0.26, 0.28, 0.3]
    lines += [
        "`compass-eval --sweep --split test_unseen --max-samples 1000` scores one evaluation at every threshold",
        "of the calibration grid. It describes the trade-off on held-out phrasings. It does not choose the",
        "shipped thresholds, which come from val. Each cell is target-instance accuracy / abstention accuracy,",
        "and the marked cell is the checkpoint's own threshold.",
        "",
        "| threshold | " + " | ".join(label for label, _ in found) + " |",
        "|---|" + "---|" * len(found),
    ]
    for t in shown:
        cells = []
        for _, sw in found:
            row = _at(sw, t)
            cell = "n/a" if row is None else f"{pct(row['target_accuracy'])} / {pct(row['abstention_accuracy'])}"
            cells.append(f"**{cell}**" if abs(sw["checkpoint_threshold"] - t) < 1e-9 else cell)
        lines.append(f"| {t:.2f} | " + " | ".join(cells) + " |")
    lines.append("")
    for label, sw in found:
        best = _best90(sw)
        if best:
            lines.append(f"- {label}: with abstention >= 90%, the best target accuracy is "
                         f"{pct(best['target_accuracy'])}% (threshold {best['threshold']:.2f}, abstention "
                         f"{pct(best['abstention_accuracy'])}%); {sw['n_samples']} samples.")


def latency(lines: list[str]) -> None:
    """Latency and parameter counts."""
    lat = load(RESULTS, "latency.json")
    if not lat:
        lines.append("Not measured yet (run benchmarks/bench_compassnet.py).")
        return
    lines += [
        f"Measured by `benchmarks/bench_compassnet.py --threads {lat['threads']}` through CompassPredictor.predict, "
        f"{lat['reps']} calls per cell, on a machine with {lat['cpus_visible']} visible CPUs and 1-min load average "
        f"{lat['load_average_1min']:.1f} -> {lat['load_average_1min_after']:.1f}.",
        "",
        "| scene | p50 ms (cached intent) | p95 ms | p50 ms (new intent, MiniLM runs) | p95 ms "
        "| p50 ms without BCR (cached) |",
        "|---|---|---|---|---|---|",
    ]
    def rows(result: dict, suffix: str = "") -> list[str]:
        out = []
        for scene, row in result["latency_ms"].items():
            a, b, c = row["with_bcr/cached_intent"], row["with_bcr/new_intent"], row["without_bcr/cached_intent"]
            cells = [a["p50"], a["p95"], b["p50"], b["p95"], c["p50"]]
            out.append(f"| {scene}{suffix} | " + " | ".join(f"{v:.1f}" for v in cells) + " |")
        return out

    lines += rows(lat)
    big = load(RESULTS, "latency_mpnet.json")
    if big:
        lines += rows(big, f", {big['checkpoint']} (all-mpnet-base-v2 runs for a new intent)")
        lines += ["", f"The all-mpnet-base-v2 rows: `benchmarks/bench_compassnet.py --threads {big['threads']} "
                  f"--checkpoint {big['checkpoint']} --text-path DIR/all-mpnet-base-v2`, a separate run "
                  f"(1-min load average {big['load_average_1min']:.1f} -> {big['load_average_1min_after']:.1f})."]
    w, wo = lat["parameters_with_bcr"], lat["parameters_without_bcr"]
    lines += [
        "",
        "| parameters | model trained with BCR | model trained without BCR |",
        "|---|---|---|",
    ]
    for key in ("point_encoder", "fusion_and_heads", "inference_without_text_backbone", "text_backbone",
                "inference_total", "training_only_heads"):
        lines.append(f"| {key} | {w[key]:,} | {wo[key]:,} |")
    lines.append("")
    lines.append("BCR's heads exist only during training: `predict` never runs them, so the inference parameter "
                 "count and code path are the same with and without BCR. training_only_heads counts them (and, "
                 "for bilinear intent matching only, its training-only category head; category-factorised "
                 "matching uses that head at inference).")


def _at(sweep: dict | None, threshold: float) -> dict | None:
    """The `compass-eval --sweep` row at one threshold, or None."""
    rows = (sweep or {}).get("sweep", [])
    return next((r for r in rows if abs(r["threshold"] - threshold) < 1e-9), None)


def _best90(sweep: dict | None) -> dict | None:
    """The sweep row with the best target accuracy among those with abstention >= 90%."""
    ok = [r for r in (sweep or {}).get("sweep", []) if r["abstention_accuracy"] >= 0.9]
    return max(ok, key=lambda r: r["target_accuracy"]) if ok else None


def _floor_points(d: Path) -> tuple[dict | None, dict | None, dict | None]:
    """(floor calibration, sweep row at its threshold, oracle sweep row) of a stored run, None where absent.

    The floor calibration is `compass-eval --calibrate --min-abstention 0.9` on val; the oracle row is the
    test_unseen sweep's best target accuracy with >= 90% abstention.
    """
    return (*_calibration_point(d, "eval_val_calibration_floor.json"), _best90(load(d, "sweep_test_unseen.json")))


def _calibration_point(d: Path, name: str, sweep: str = "sweep_test_unseen.json") -> tuple[dict | None, dict | None]:
    """(calibration JSON `name`, the row of sweep `sweep` at its threshold) of a stored run, None where absent."""
    cal = load(d, name)
    return cal, (_at(load(d, sweep), cal["abstain_threshold"]) if cal else None)


def _p0(x: float) -> str:
    """Fraction as a whole percentage."""
    return f"{100 * x:.0f}%"


def _p1(x: float) -> str:
    """Fraction as a percentage with one decimal."""
    return f"{100 * x:.1f}%"


def findings(lines: list[str], main: dict) -> None:
    """What the main table says, every figure read from the stored JSONs (none typed in here)."""
    lines += [
        "Budget A = one query per batch item; budget B continues budget A with multi-query batches",
        "(`train.queries_per_composition`): several queries of one composition on one point draw, so each step",
        "shows the same objects under competing intents. The shipped checkpoint was chosen between the",
        "CompassNet rows by balanced abstention/target accuracy on val, never on a test split.",
        "Target-instance accuracy counts a positive as correct",
        "only when the model does not abstain and picks the right instance, so it falls when the val-calibrated",
        "threshold is high. Choice accuracy asks only which object: the top-scoring instance is the target,",
        "abstention aside (n/a: evaluated before this metric existed). The val split shares the training",
        "phrasings, so longer training and val-based choices favour seen phrasings; held-out phrasings and",
        "verbs (test_unseen) are where these short CPU budgets fall short.",
    ]
    need = ("compassnet_long", "match_long", "category", "category_level", "category_level_long")
    if not all(k in main for k in need):
        return
    seen = {k: main[k]["seen"] for k in main}
    unseen = {k: main[k]["unseen"] for k in main}
    ship = "category_level_long"
    cal = load(RESULTS / "main" / ship, "eval_val_calibration.json") or {}
    sweep = load(RESULTS / "main" / ship, "sweep_test_unseen.json")
    probe = load(RESULTS, "text_ceiling.json") or {}
    cat_rows = [k for k in ("category", "category_level", "category_level_long") if k in unseen]
    choices = [unseen[k]["choice_accuracy"] for k in cat_rows]
    lines += [
        "",
        "Intent matching (a project addition, docs/compassnet.md: a sentence-level match between the intent's",
        "MiniLM sentence embedding and each instance) is what moved target choice: test_seen target accuracy",
        f"at budget B from {_p0(seen['compassnet_long']['target_instance_accuracy'])} without it to "
        f"{_p0(seen['match_long']['target_instance_accuracy'])}. In its first, bilinear form it picked the right",
        f"object on {_p0(unseen['match_long']['choice_accuracy'])} of test_unseen but abstained on most held-out "
        f"positives (target accuracy {_p0(unseen['match_long']['target_instance_accuracy'])} at budget B).",
        "",
        "Category-factorised matching (head.match_categories; the match logit is the log-probability that the",
        "instance is the object category the intent asks for, with the intent classifier warm-started as the",
        "text probe below is fitted) carries the choice to held-out phrasings: test_unseen choice accuracy",
        f"{_p0(min(choices))}-{_p0(max(choices))} across its rows"
        + (f", against the probe's {_p0(probe['splits']['test_unseen']['linear_accuracy'])} with perfect "
           "recognition." if probe else "."),
        "Taking the object level from the match alone (head.match_instance_level) keeps ICI's token attention",
        "from overriding that choice (budget A: unseen target accuracy "
        f"{_p0(unseen['category_level']['target_instance_accuracy'])} with it, "
        f"{_p0(unseen['category']['target_instance_accuracy'])} without) at some cost in unseen aIoU "
        f"({100 * unseen['category_level']['aiou']:.1f} against {100 * unseen['category']['aiou']:.1f}).",
    ]
    if cal.get("tied_thresholds"):
        tied = cal["tied_thresholds"]
        low = _at(sweep, tied[0])
        lines += [
            f"The shipped checkpoint is that model at budget B. Its val balanced accuracy is "
            f"{cal['balanced_accuracy']:.3f}, tied from threshold {tied[0]:.2f} to {tied[-1]:.2f}; the middle,",
            f"{cal['abstain_threshold']:.2f}, gives test_unseen target accuracy "
            f"{_p1(unseen[ship]['target_instance_accuracy'])} at {_p1(unseen[ship]['abstention_accuracy'])} "
            "abstention"
            + (f", the lowest tied threshold (the rule before) {_p1(low['target_accuracy'])} at "
               f"{_p1(low['abstention_accuracy'])}" if low else "")
            + ": on held-out phrasings the scores of right choices and of intents nothing here affords overlap.",
        ]
    best = _best90(sweep)
    ab = (probe.get("abstaining") or {}).get("unseen_best_with_abstention_90")
    if best:
        lines.append(f"At its best threshold with at least 90% abstention it gets {_p1(best['target_accuracy'])} "
                     f"target accuracy at {_p1(best['abstention_accuracy'])}"
                     + (f"; the probe with perfect recognition and a threshold chosen on test_unseen itself reaches "
                        f"{_p1(ab['target_accuracy'])} at {_p1(ab['abstention_accuracy'])}: the rest is beyond this "
                        "text encoder." if ab else "."))
    hold = "category_holdout_long"
    hcal = load(RESULTS / "main" / hold, "eval_val_calibration.json") or {}
    if hold in unseen and hcal.get("sweep"):
        row = next(r for r in hcal["sweep"] if abs(r[0] - hcal["abstain_threshold"]) < 1e-9)
        hp = probe.get("abstaining_holdout") or {}
        n_held = (probe["abstaining"]["n_train_queries"] - hp["n_train_queries"]) if hp else None
        lines += [
            "",
            "Calibrating on held-out phrasings (train.calibration_holdout, the rows marked calibration hold-out):",
            "training leaves out a quarter of the seen purposes"
            + (f" ({n_held:,} of {probe['abstaining']['n_train_queries']:,} training queries)" if n_held else "")
            + " and the threshold is chosen on val's queries with those purposes.",
            f"Its threshold ({hcal['abstain_threshold']:.2f}) gives test_unseen target accuracy "
            f"{_p1(unseen[hold]['target_instance_accuracy'])} at {_p1(unseen[hold]['abstention_accuracy'])} "
            f"abstention at budget B, where val's held-out queries promised {_p1(row[1])} at {_p1(row[2])}:",
            "test_unseen's new templates and negative purposes are harder still. The hold-out costs phrasings to",
            f"learn from, too: choice accuracy {_p1(unseen[hold]['choice_accuracy'])} against "
            f"{_p1(unseen[ship]['choice_accuracy'])}. The operating-point table below compares the two models",
            "threshold by threshold; the shipped checkpoints train on every purpose and keep val's threshold, and",
            "the node's `abstain_threshold` parameter moves the operating point.",
        ]
    big = "category_level_mpnet_long"
    if big in unseen:
        bbest = _best90(load(RESULTS / "main" / big, "sweep_test_unseen.json"))
        lines += [
            "",
            "The text encoder is the lever. The same recipe with all-mpnet-base-v2 (`model.text.kind: hf`,",
            "110M parameters, not installable from the declared dependencies, so not shipped; rows marked",
            f"all-mpnet-base-v2) picks the right object on {_p1(unseen[big]['choice_accuracy'])} of test_unseen at "
            f"budget B against {_p1(unseen[ship]['choice_accuracy'])}. At its val threshold it reaches",
            f"{_p1(unseen[big]['target_instance_accuracy'])} target accuracy at "
            f"{_p1(unseen[big]['abstention_accuracy'])} abstention, and its unseen aIoU is "
            f"{100 * unseen[big]['aiou']:.1f} against {100 * unseen[ship]['aiou']:.1f}."
            + (f" Its best operating point with at least 90% abstention is {_p1(bbest['target_accuracy'])} at "
               f"{_p1(bbest['abstention_accuracy'])}." if bbest else ""),
        ]
    extra = "category_level_extra_long"
    if extra in unseen:
        ebest, sbest = _best90(load(RESULTS / "main" / extra, "sweep_test_unseen.json")), _best90(sweep)
        lines += [
            "",
            "More phrasings to learn from (train.extra_purposes, rows marked training-only purposes; the same",
            "recipe, MiniLM): every training query's purpose is swapped for one of its list's seen and",
            "training-only purposes (about 20 a list, none sharing a word with an unseen purpose;",
            "docs/compassnet.md). At budget B its test_unseen aIoU is "
            f"{100 * unseen[extra]['aiou']:.1f} against {100 * unseen[ship]['aiou']:.1f}, target accuracy at its val "
            f"threshold {_p1(unseen[extra]['target_instance_accuracy'])} at "
            f"{_p1(unseen[extra]['abstention_accuracy'])} abstention against "
            f"{_p1(unseen[ship]['target_instance_accuracy'])} at {_p1(unseen[ship]['abstention_accuracy'])}, "
            f"choice accuracy {_p1(unseen[extra]['choice_accuracy'])} against {_p1(unseen[ship]['choice_accuracy'])}"
            + (f", and its best operating point with at least 90% abstention {_p1(ebest['target_accuracy'])} at "
               f"{_p1(ebest['abstention_accuracy'])} against {_p1(sbest['target_accuracy'])} at "
               f"{_p1(sbest['abstention_accuracy'])}" if ebest and sbest else "")
            + f". test_seen aIoU falls from {100 * seen[ship]['aiou']:.1f} to {100 * seen[extra]['aiou']:.1f}: the "
            "benchmark's own phrasings are now about a fifth of what training reads. The object choice, not",
            "the part map, is what held-out phrasings need, and it moves by "
            f"{100 * (unseen[extra]['choice_accuracy'] - unseen[ship]['choice_accuracy']):+.1f} points: as the "
            "text probe measured, more phrasings of the same kind do not carry this encoder to the 90% target.",
        ]
    ft = "category_level_mpnet_ft_long"
    if ft in unseen and big in unseen:
        fbest = _best90(load(RESULTS / "main" / ft, "sweep_test_unseen.json"))
        bbest = _best90(load(RESULTS / "main" / big, "sweep_test_unseen.json"))
        fprobe = ((load(RESULTS, "text_ceiling_finetuned_mpnet.json") or {}).get("extra_purposes") or {}).get(
            "unseen_best_with_abstention_90")
        lines += [
            "",
            "A text encoder fine-tuned on the training intents (rows marked mpnet-intents; the optional checkpoint",
            "compassnet_small_mpnet_intents): `compass-finetune-text-encoder` trains every layer of",
            "all-mpnet-base-v2 for half an epoch as an intent classifier (library category or none) on the",
            "training queries and their training-only rephrasings, and the same recipe as above, with",
            "train.extra_purposes, then trains on it frozen. No val or test query is read in either step. At",
            f"budget B it picks the right object on {_p1(unseen[ft]['choice_accuracy'])} of test_unseen against "
            f"{_p1(unseen[big]['choice_accuracy'])} with the frozen all-mpnet-base-v2, and at its val threshold it "
            f"reaches {_p1(unseen[ft]['target_instance_accuracy'])} target accuracy at "
            f"{_p1(unseen[ft]['abstention_accuracy'])} abstention (against "
            f"{_p1(unseen[big]['target_instance_accuracy'])} at {_p1(unseen[big]['abstention_accuracy'])}); "
            f"unseen aIoU {100 * unseen[ft]['aiou']:.1f} against "
            f"{100 * unseen[big]['aiou']:.1f}, test_seen aIoU {100 * seen[ft]['aiou']:.1f} against "
            f"{100 * seen[big]['aiou']:.1f}."
            + (f" Its best operating point with at least 90% abstention is {_p1(fbest['target_accuracy'])} at "
               f"{_p1(fbest['abstention_accuracy'])} (threshold {fbest['threshold']:.2f}, chosen on test_unseen)"
               + (f", against {_p1(bbest['target_accuracy'])} at {_p1(bbest['abstention_accuracy'])}" if bbest else "")
               if fbest else "")
            + (f"; the text probe on an encoder fine-tuned the same way, with perfect recognition, reaches "
               f"{_p1(fprobe['target_accuracy'])} at {_p1(fprobe['abstention_accuracy'])}." if fprobe else "."),
            "Target accuracy cannot exceed choice accuracy, so the 90%/90% target needs both a choice above 90% and",
            "abstention that spares the right choices; here the first holds and the second falls short by a",
            "few points.",
        ]
    longer = "category_level_mpnet_ft_longer"
    if longer in unseen and ft in unseen:
        cal = load(RESULTS / "main" / longer, "eval_val_calibration.json") or {}
        lbest = _best90(load(RESULTS / "main" / longer, "sweep_test_unseen.json"))
        tied = cal.get("tied_thresholds") or []
        lines += [
            "",
            "Budget C (`scripts/train_budget_c.sh`: the mpnet-intents budget-B run resumed for 1600 more multi-query",
            f"steps, no baseline at this budget) picks the right object on {_p1(unseen[longer]['choice_accuracy'])} "
            f"of test_unseen (budget B {_p1(unseen[ft]['choice_accuracy'])}); unseen aIoU "
            f"{100 * unseen[longer]['aiou']:.1f} ({100 * unseen[ft]['aiou']:.1f}), test_seen aIoU "
            f"{100 * seen[longer]['aiou']:.1f} ({100 * seen[ft]['aiou']:.1f}). Val no longer says where to abstain:",
            (f"every threshold from {tied[0]:.2f} to {tied[-1]:.2f} scores it alike, " if tied else "")
            + f"and the middle one, {cal.get('abstain_threshold')}, gives "
            f"{_p1(unseen[longer]['target_instance_accuracy'])} target accuracy at "
            f"{_p1(unseen[longer]['abstention_accuracy'])} abstention on held-out phrasings."
            + (f" Its best operating point with at least 90% abstention is {_p1(lbest['target_accuracy'])} at "
               f"{_p1(lbest['abstention_accuracy'])} (threshold {lbest['threshold']:.2f}, chosen on test_unseen: an "
               "oracle, not a result"
               + (", though it is also the lowest of val's tied thresholds" if tied and lbest["threshold"] == tied[0]
                  else "") + ")." if lbest else ""),
            "Choosing that threshold honestly needs held-out phrasings at calibration time: train.calibration_holdout",
            "with an encoder fine-tuned without the same purposes (`compass-finetune-text-encoder",
            "--calibration-holdout`).",
        ]
    held = "category_holdout_mpnet_ft_long"
    if held in unseen and ft in unseen:
        d = RESULTS / "main" / held
        floor, at, hbest = _floor_points(d)
        lines += [
            "",
            "Calibrating on held-out phrasings with that encoder (the row marked mpnet-intents-held, budget B):",
            "`compass-finetune-text-encoder --calibration-holdout` and train.calibration_holdout leave the",
            "calibration purposes out of both trainings, and compass-eval calibrates on val's queries with them.",
            f"The balanced rule picks {(load(d, 'eval_val_calibration.json') or {}).get('abstain_threshold')}: "
            f"{_p1(unseen[held]['target_instance_accuracy'])} target accuracy at "
            f"{_p1(unseen[held]['abstention_accuracy'])} abstention on test_unseen, choice "
            f"{_p1(unseen[held]['choice_accuracy'])}, aIoU {100 * unseen[held]['aiou']:.1f}."
            + (f" `--min-abstention 0.9` (eval_val_calibration_floor.json) picks {floor['abstain_threshold']}: "
               f"{_p1(at['target_accuracy'])} at {_p1(at['abstention_accuracy'])}, a threshold chosen without "
               "test data." if at else "")
            + (f" Its oracle point with at least 90% abstention is {_p1(hbest['target_accuracy'])} at "
               f"{_p1(hbest['abstention_accuracy'])} (threshold {hbest['threshold']:.2f})." if hbest else ""),
        ]
    # budgets C and D of that recipe, each against the budget it continues
    for prev, key, budget, script in ((held, "category_holdout_mpnet_ft_longer", "C", "train_budget_c.sh"),
                                      ("category_holdout_mpnet_ft_longer", "category_holdout_mpnet_ft_longest",
                                       "D", "train_budget_d.sh")):
        if key not in unseen or prev not in unseen:
            continue
        d = RESULTS / "main" / key
        floor, at, best = _floor_points(d)
        whole_sweep = load(d, "sweep_test_unseen_full.json")
        whole = _at(whole_sweep, floor["abstain_threshold"]) if floor else None
        lines += [
            "",
            f"Budget {budget} of that recipe (`scripts/{script}`, the row marked mpnet-intents-held, budget {budget})",
            f"picks the right object on {_p1(unseen[key]['choice_accuracy'])} of test_unseen (budget "
            f"{chr(ord(budget) - 1)} {_p1(unseen[prev]['choice_accuracy'])}); unseen aIoU "
            f"{100 * unseen[key]['aiou']:.1f} ({100 * unseen[prev]['aiou']:.1f}), test_seen aIoU "
            f"{100 * seen[key]['aiou']:.1f} ({100 * seen[prev]['aiou']:.1f})."
            + (f" Calibrated on val's held-out purposes with `--min-abstention 0.9` it abstains above "
               f"{floor['abstain_threshold']}: {_p1(at['target_accuracy'])} target accuracy at "
               f"{_p1(at['abstention_accuracy'])} abstention on test_unseen, so it {_reaches(at)} the issue's 90% / "
               "90% with a threshold chosen without test data." if at else "")
            + (f" On the whole test_unseen split ({whole_sweep['n_samples']} samples, sweep_test_unseen_full.json) "
               f"the same threshold gives {_p1(whole['target_accuracy'])} at {_p1(whole['abstention_accuracy'])}."
               if whole else "")
            + (f" The balanced rule picks {(load(d, 'eval_val_calibration.json') or {}).get('abstain_threshold')}: "
               f"{_p1(unseen[key]['target_instance_accuracy'])} at {_p1(unseen[key]['abstention_accuracy'])}.")
            + (f" Oracle point with at least 90% abstention: {_p1(best['target_accuracy'])} at "
               f"{_p1(best['abstention_accuracy'])} (threshold {best['threshold']:.2f})." if best else ""),
        ]
    template_calibration(lines)
    template_training(lines, unseen, seen)
    purpose_calibration(lines)


def _operating_summary(key: str, prev: str) -> str:
    """Row `key`'s val-chosen and oracle operating points on test_unseen, and its curve's gap to row `prev`."""
    d = RESULTS / "main" / key
    points = []
    for name, rule in (("eval_val_calibration_floor.json", "`--min-abstention 0.9`"),
                       ("eval_val_calibration_templates.json", "`--min-abstention 0.9 --calibration-templates`")):
        cal, at = _calibration_point(d, name)
        whole = _calibration_point(d, name, "sweep_test_unseen_full.json")[1]
        if at:
            points.append(f"{rule} picks {cal['abstain_threshold']}: {_p1(at['target_accuracy'])} target accuracy at "
                          f"{_p1(at['abstention_accuracy'])} abstention on test_unseen"
                          + (f" (whole split {_p1(whole['target_accuracy'])} at {_p1(whole['abstention_accuracy'])})"
                             if whole else ""))
    ours, theirs = load(d, "sweep_test_unseen.json"), load(RESULTS / "main" / prev, "sweep_test_unseen.json")
    best = _best90(ours)
    grid = [0.06 + 0.02 * i for i in range(9)]
    diff = [100 * (_at(ours, t)["target_accuracy"] - _at(theirs, t)["target_accuracy"]) for t in grid]
    lo, hi = min(diff), max(diff)
    if hi < 0 or lo > 0:  # one side at every threshold
        gap = f"{min(abs(lo), abs(hi)):.1f} to {max(abs(lo), abs(hi)):.1f} points {'below' if hi < 0 else 'above'}"
    else:
        gap = f"within {max(-lo, hi):.1f} points of"
    return ("; ".join(points) + "."
            + (f" Oracle point with at least 90% abstention: {_p1(best['target_accuracy'])} at "
               f"{_p1(best['abstention_accuracy'])} (threshold {best['threshold']:.2f})." if best else "")
            + f" Its test_unseen target accuracy is {gap} budget C's at every threshold "
            f"from {grid[0]:.2f} to {grid[-1]:.2f} (the same 1000 samples).")


def _against(key: str, prev: str, unseen: dict, seen: dict) -> str:
    """Row `key`'s object choice and aIoU on test_unseen and test_seen, row `prev`'s in brackets."""
    return (f"It picks the right object on {_p1(unseen[key]['choice_accuracy'])} of test_unseen (budget C without "
            f"{_p1(unseen[prev]['choice_accuracy'])}); unseen aIoU {100 * unseen[key]['aiou']:.1f} "
            f"({100 * unseen[prev]['aiou']:.1f}), test_seen aIoU {100 * seen[key]['aiou']:.1f} "
            f"({100 * seen[prev]['aiou']:.1f}). ")


#: The phrasing runs held against budget C: row, the paragraph's prose, whether it ends with _window's sentence.
PHRASING_RUNS = (
    ("category_holdout_mpnet_ft_tpl_longer", (
        "Budget C with training-only templates (the row marked training-only purposes and templates:",
        "`scripts/train_budget_c.sh` with `--set train.extra_templates=true` added) resumes the same step-1600",
        "checkpoint as budget C, and its training queries are re-rendered with the seen templates plus 20",
        "training-only ones (queries.TRAINING_TEMPLATES). That checkpoint is a second training of budget B by",
        "the same command, not the run whose figures the budget-B row shows (training on this CPU is not",
        "bit-reproducible), so budgets C and D continue it too."), False),
    ("category_holdout_mpnet_ft_tpl0_longer", (
        "The same templates from step 0 (the rows marked mpnet-intents-held-tpl): the encoder is fine-tuned",
        "on rephrasings that use them too (`compass-finetune-text-encoder --calibration-holdout",
        "--extra-templates`), and budgets A, B and C are trained anew on it (`scripts/train_shipped.sh`, then",
        "`scripts/train_budget_c.sh`, each with `--set train.extra_templates=true`), so the intent",
        "classifier's warm start reads them as well."), False),
    ("category_holdout_mpnet_ft_more_longer", (
        "Budget C with the second round of training-only purposes (the row marked both rounds:",
        "`scripts/train_budget_c.sh` with `--set train.more_purposes=true` added) resumes the same step-1600",
        "checkpoint, and its training queries draw their purposes from about 30 a list instead of about 16",
        "(benchmark/training_purposes_2.json). The encoder is mpnet-intents-held, fine-tuned on the first",
        "round only, and frozen, so the new purposes reach the model through its intent classifier and",
        "its point side."), True),
    ("category_holdout_mpnet_ft_more0_longer", (
        "Both rounds from step 0 (the rows marked mpnet-intents-held-more): the encoder is fine-tuned on them",
        "too (`compass-finetune-text-encoder --calibration-holdout --more-purposes`), and budgets A, B and C",
        "are trained anew on it (`scripts/train_shipped.sh`, then `scripts/train_budget_c.sh`, each with",
        "`--set train.extra_purposes=true --set train.more_purposes=true`)."), True),
)


def template_training(lines: list[str], unseen: dict, seen: dict) -> None:
    """The PHRASING_RUNS paragraphs, each run held against budget C.

    Budget C resumed with the training-only templates or the second round of purposes; the templates from step 0.
    """
    prev = "category_holdout_mpnet_ft_longer"
    for key, prose, window in PHRASING_RUNS:
        if key in unseen and prev in unseen:
            lines += ["", *prose, _against(key, prev, unseen, seen) + _operating_summary(key, prev)
                      + (" " + _window(key) if window else "")]


def _window(key: str) -> str:
    """Where row `key`'s test_unseen sweeps reach 90% / 90%, and which side of that the val floor threshold is."""
    d = RESULTS / "main" / key
    floor = load(d, "eval_val_calibration_floor.json")["abstain_threshold"]
    spans = []
    for name, what in (("sweep_test_unseen.json", "the 1000 samples"),
                       ("sweep_test_unseen_full.json", "the whole split")):
        sweep = load(d, name)
        if sweep:
            spans.append((what, [r["threshold"] for r in sweep["sweep"] if _meets90(r)]))
    text = " and ".join((f"at {' and '.join(f'{t:.2f}' for t in ok)}" if ok else "at no threshold") + f" on {what}"
                        for what, ok in spans)
    every = sorted({t for _, ok in spans for t in ok})
    side = ("inside" if floor in every else "below" if every and floor < every[0] else
            "above" if every and floor > every[-1] else "outside")
    return f"On test_unseen, 90% / 90% is reached {text}; the val floor threshold ({floor}) is {side} them."


#: The calibration hold-out rows calibrated on val beyond its stored phrasings: (row, its budget as the tables say it)
HOLDOUT_RUNS = (
    ("category_holdout_mpnet_ft_long", "B"), ("category_holdout_mpnet_ft_longer", "C"),
    ("category_holdout_mpnet_ft_longest", "D"),
    ("category_holdout_mpnet_ft_tpl_longer", "C, training-only templates"),
    ("category_holdout_mpnet_ft_tpl0_longer", "C, training-only templates from step 0"),
    ("category_holdout_mpnet_ft_more_longer", "C, both rounds of training-only purposes"),
    ("category_holdout_mpnet_ft_more0_longer", "C, both rounds of training-only purposes from step 0"),
    ("category_holdout_mpnet_ft_more_longer_2", "C, both rounds of training-only purposes, second training"),
    ("category_holdout_mpnet_ft_more_longest_2", "D, both rounds of training-only purposes, second training"),
)
#: Rows on which the calibration-only purposes rule was written down before the run trained: (when, the already
#: read row the run repeats or continues, or None).
PREREGISTERED = {
    "category_holdout_mpnet_ft_more_longer_2": (
        "written down on 2026-12-15 before this run's budget C started, with benchmark/calibration_purposes.json "
        "as of commit 6da353b, unchanged since", "category_holdout_mpnet_ft_more_longer"),
    # a model nobody had read: budget D continues the run above, and no run of this recipe had reached budget D
    "category_holdout_mpnet_ft_more_longest_2": (
        "written down on 2026-12-15 before this run's budget D started, after the budget-C row above turned out "
        "to repeat a read run; no run of this recipe had been trained to budget D; benchmark/calibration_purposes"
        ".json as of commit 6da353b, unchanged since", None),
}


def template_calibration(lines: list[str]) -> None:
    """The hold-out rows calibrated on held-out purposes in new phrasings (eval_val_calibration_templates.json)."""
    found = []
    for key, budget in HOLDOUT_RUNS:
        d = RESULTS / "main" / key
        tpl, at = _calibration_point(d, "eval_val_calibration_templates.json")
        if at:
            found.append((budget, tpl, at, _calibration_point(d, "eval_val_calibration_templates.json",
                                                              "sweep_test_unseen_full.json")[1]))
    if not found:
        return
    lines += [
        "",
        "Those thresholds come from val queries whose purposes training never saw but whose templates, prefixes",
        "and suffixes it did; test_unseen's phrasings are new in both. `compass-eval --calibration-templates`",
        "rewrites the same val queries (same purposes, scenes and labels) in a third phrasing partition,",
        "queries.py's calibration templates, which no split uses (none is a test_unseen template).",
        f"`scripts/calibrate_floor.sh` runs it with `--min-abstention 0.9` on all {found[0][1]['n_samples']} such "
        "val queries:",
        "",
        "| budget | threshold (val ties) | test_unseen, 1000 samples | whole test_unseen split | 90% / 90% |",
        "|---|---|---|---|---|",
    ]
    for budget, tpl, at, whole in found:
        ties = tpl.get("tied_thresholds") or [tpl["abstain_threshold"]]
        points = [p for p in (at, whole) if p]
        tied = f" ({min(ties)} to {max(ties)})" if len(ties) > 1 else " (no tie)"
        lines.append(
            f"| {budget} | {tpl['abstain_threshold']}{tied} | {_p1(at['target_accuracy'])} / "
            f"{_p1(at['abstention_accuracy'])} | "
            + (f"{_p1(whole['target_accuracy'])} / {_p1(whole['abstention_accuracy'])}" if whole else "not run")
            + f" | {'both' if all(map(_meets90, points)) else 'no'} |")
    budget, tpl, at, _ = next(f for f in found if f[0] == "C")  # the budget the other rows are held against
    val = next(r for r in tpl["sweep"] if abs(r[0] - tpl["abstain_threshold"]) < 1e-9)
    lines += [
        "",
        f"On val the rewritten queries fall the way test_unseen's do (budget {budget}: target accuracy "
        f"{_p1(tpl['sweep'][0][1])} at threshold {tpl['sweep'][0][0]}, {_p1(val[1])} at {val[0]}),",
        "so the floor rule now takes the lowest threshold that abstains on 90% of val's negatives",
        "instead of the middle of a wide tie.",
        f"But val's rewritten negatives are easier to abstain on ({_p1(val[2])} at {val[0]}) than test_unseen's",
        f"({_p1(at['abstention_accuracy'])}), so this rule lands below test_unseen's 90% / 90% window where the",
        "stored phrasings land above it.",
    ]


def _abstention_gap(cal: dict, whole: dict) -> tuple[float, float]:
    """(least, most) points by which a val calibration's abstention exceeds the whole test_unseen split's, 0.06-0.24."""
    gaps = [100 * (na - _at(whole, t)["abstention_accuracy"]) for t, _, na in cal["sweep"]
            if 0.05 < t < 0.25 and _at(whole, t)]
    return min(gaps), max(gaps)


def purpose_calibration(lines: list[str]) -> None:
    """The budget-C runs calibrated on calibration-only purposes (eval_val_calibration_purposes.json)."""
    found = []
    for key, budget in HOLDOUT_RUNS:
        d = RESULTS / "main" / key
        cal, at = _calibration_point(d, "eval_val_calibration_purposes.json")
        whole = load(d, "sweep_test_unseen_full.json")
        if at and whole:
            whole_at = _at(whole, cal["abstain_threshold"])
            found.append((key, budget, cal, at, whole_at, _meets90(at) and _meets90(whole_at),
                          _abstention_gap(load(d, "eval_val_calibration_floor.json"), whole),
                          _abstention_gap(cal, whole)))
    if not found:
        return
    lines += [
        "",
        "Calibration-only purposes (`compass-eval --calibration-templates --calibration-purposes`, the third",
        "calibration of `scripts/calibrate_floor.sh`): the same val queries, with each held-out purpose swapped",
        "for one of its list's in benchmark/calibration_purposes.json, which other writers wrote for it and no",
        "training reads. This rule was made after the test figures of the first three runs below were read, so",
        "their rows here and in the targets table are post hoc, not a test of it; a row marked pre-registered is",
        "its test. Abstention gap: how many points more often val's negatives abstain than the whole test_unseen",
        "split's, at thresholds 0.06 to 0.24.",
        "",
        "| budget | threshold (val ties) | test_unseen, 1000 samples | whole test_unseen split | 90% / 90% "
        "| abstention gap, stored phrasings (400 samples) | abstention gap, calibration-only purposes |",
        "|---|---|---|---|---|---|---|",
    ]
    for key, budget, cal, at, whole, passed, stored, new in found:
        budget += " (pre-registered)" if key in PREREGISTERED else ""
        ties = cal.get("tied_thresholds") or [cal["abstain_threshold"]]
        tied = f" ({min(ties)} to {max(ties)})" if len(ties) > 1 else " (no tie)"
        lines.append(
            f"| {budget} | "
            f"{cal['abstain_threshold']}{tied} | {pct(at['target_accuracy'])}% / {pct(at['abstention_accuracy'])}% | "
            f"{pct(whole['target_accuracy'])}% / {pct(whole['abstention_accuracy'])}% | "
            f"{'both' if passed else 'no'} | "
            f"{stored[0]:.1f} to {stored[1]:.1f} | {new[0]:.1f} to {new[1]:.1f} |")
    for key, budget, cal, at, whole, passed, _, _ in found:
        if key in PREREGISTERED:
            when, same_as = PREREGISTERED[key]
            lines += [
                "",
                f"The pre-registered test (budget {budget}; {when}): the threshold is the one "
                "`scripts/calibrate_floor.sh` stores in eval_val_calibration_purposes.json, and the run passes only "
                "if test_unseen reaches 90% target-instance accuracy and 90% abstention at it on both the 1000 "
                "samples and the whole split; nothing else decides it. "
                f"Threshold {cal['abstain_threshold']}: {pct(at['target_accuracy'])}% / "
                f"{pct(at['abstention_accuracy'])}% on the 1000 samples, {pct(whole['target_accuracy'])}% / "
                f"{pct(whole['abstention_accuracy'])}% on the whole split: **{'PASS' if passed else 'FAIL'}**."
                + (" " + _repeats(key, same_as) if same_as else ""),
            ]


def _rule_status(key: str) -> str:
    """How the calibration-only purposes rule stands on row `key`: post hoc, pre-registered, or a repeat."""
    if key not in PREREGISTERED:
        return "(post hoc)"
    same_as = PREREGISTERED[key][1]
    same, n = _sweep_match(key, same_as) if same_as else (0, 0)
    return "(pre-registered, a repeat of a read run)" if n and same == n else "(pre-registered)"


def _sweep_match(key: str, other: str) -> tuple[int, int]:
    """(how many thresholds from 0.06 to 0.24 rows `key` and `other` sweep alike on 1000 samples, how many compared)."""
    a, b = (load(RESULTS / "main" / k, "sweep_test_unseen.json") for k in (key, other))
    pairs = [(r, _at(a, r["threshold"])) for r in (b or {}).get("sweep", []) if 0.05 < r["threshold"] < 0.25]
    pairs = [(r, q) for r, q in pairs if q]
    return sum(r["target_accuracy"] == q["target_accuracy"] and r["abstention_accuracy"] == q["abstention_accuracy"]
               for r, q in pairs), len(pairs)


def _repeats(key: str, other: str) -> str:
    """How closely row `key`'s test_unseen sweep (1000 samples) repeats row `other`'s, read before `key` trained."""
    same, n = _sweep_match(key, other)
    if not n:
        return ""
    text = (f"Its 1000-sample sweep equals that of the row it repeats ({MAIN_ROWS[other].label}) at {same} of the "
            f"{n} thresholds from 0.06 to 0.24")
    if same == n:
        return text + (": the same command on this CPU trained the same model up to float rounding, so this result "
                       "repeats figures read before the rule was made and is not independent evidence for it.")
    return text + "."


def render() -> str:
    """The whole BENCHMARKS.md text."""
    lines = [
        "# Benchmarks",
        "",
        "Generated by `benchmarks/make_benchmarks_md.py` from the JSON files in `benchmarks/results/compassnet/`",
        "(written by `compass-eval --json --out` and `benchmarks/bench_compassnet.py`). Do not edit by hand.",
        "",
        "Data: the project's procedural CompassAD-style benchmark, size `small`",
        "(`compass-dataset generate --size small --seed 0`), full surface samples.",
        "Metrics: `compass_perception.metrics` (LASO/IAGNet definitions; aIoU and AUC in percent).",
        "All rows: seed 0, trained at 512 points/object, evaluated at 2048 points/object, on the CPU of this",
        "machine (2 cores shared with other jobs), so budgets are far below the paper's 15 epochs.",
        "",
        "## Main table (test_seen / test_unseen)",
        "",
    ]
    main = main_table(lines)
    lines.append("")
    findings(lines, main)
    lines += ["", "## Targets (issue 7)", ""]
    targets(lines, main)
    lines += ["", "## Camera views (the stack's checkpoint)", ""]
    camera_views(lines)
    lines += ["", "## How far the text encoder carries held-out phrasings", ""]
    text_ceiling(lines)
    lines += ["", "## Operating points on held-out phrasings (the abstention threshold)", ""]
    operating_points(lines)
    lines += ["", "## Ablations (same reduced budget for every row)", ""]
    ablation_table(lines)
    lines += ["", "## Inference latency and parameters", ""]
    latency(lines)
    lines += [
        "",
        "## The paper's numbers (CompassAD, a different dataset: for reference only, not comparable)",
        "",
        "| method | seen aIoU | AUC | SIM | MAE | unseen aIoU | AUC | SIM | MAE |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += ["| " + " | ".join([r[0]] + [str(v) for v in r[1:]]) + " |" for r in PAPER_MAIN]
    return "\n".join(lines) + "\n"


SHIPPED = REPO / "src" / "compass_perception" / "compass_perception" / "checkpoints" / "compassnet_small"


SHIPPED_PARTIAL = SHIPPED.parent / "compassnet_small_partial"
SHIPPED_PARTIAL_MPNET = SHIPPED.parent / "compassnet_small_partial_mpnet"
SHIPPED_PARTIAL_MPNET_FT = SHIPPED.parent / "compassnet_small_partial_mpnet_intents"


#: The val calibration that set the threshold of each directory ship() may copy.
CALIBRATION_OF = {"final": "eval_val_calibration.json", "final_floor": "eval_val_calibration_floor.json",
                  "final_templates": "eval_val_calibration_templates.json",
                  "final_purposes": "eval_val_calibration_purposes.json"}


def ship(key: str, run: Path, dest: Path, view: str, copy: str = "final", trained_by: str | None = None) -> None:
    """Copy a run's final model + config into the package and write metrics.json from its eval JSONs.

    `copy`: the run's directory to copy, one of CALIBRATION_OF (final_purposes: the same weights with that
    calibration's threshold); `trained_by`: the commands, where they are not scripts/train_shipped.sh alone.
    """
    final = run / copy
    if not (final / "model.safetensors").is_file():
        raise SystemExit(f"{final} has no model.safetensors")
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(final / "model.safetensors", dest / "model.safetensors")
    cfg = yaml.safe_load((final / "config.yaml").read_text())
    text = cfg["model"]["text"]
    if text.get("kind") == "hf" and text.get("path"):
        # the training machine's path means nothing elsewhere: keep the model's name, the user gives the
        # directory (text_path, --text-path, the node's text_encoder_path)
        text["path"] = Path(text["path"]).name
    (dest / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    sets = " --set train.extra_purposes=true" if cfg["train"].get("extra_purposes") else ""
    if text.get("kind") == "hf":
        sets += f" --set model.text.kind=hf --set model.text.path=DIR/{text['path']}"
    metrics = {"row": key, "run": run.name, "view": view, "train_summary": load(run, "train_summary.json"),
               "trained_by": trained_by or f"scripts/train_shipped.sh NAME {view} data/small{sets} (this is "
               f"runs/{run.name})"}
    for key, name in (("val_calibration", CALIBRATION_OF[copy]), ("test_seen", "eval_test_seen.json"),
                      ("test_unseen", "eval_test_unseen.json")):
        data = load(run, name)
        if data is not None:
            data.pop("sweep", None)
        metrics[key] = data
    if copy != "final":
        # test_seen / test_unseen above were evaluated at final/'s threshold; the sweeps give the shipped one's
        threshold = metrics["val_calibration"]["abstain_threshold"]
        metrics["test_evaluated_at_threshold"] = load(run, "eval_val_calibration.json")["abstain_threshold"]
        metrics["test_unseen_at_shipped_threshold"] = {
            name: _at(load(run, name), threshold) for name in ("sweep_test_unseen.json", "sweep_test_unseen_full.json")}
    (dest / "metrics.json").write_text(json.dumps(metrics, indent=1))
    print(f"shipped {final} -> {dest}")


def camera_views(lines: list[str]) -> None:
    """The stack's checkpoint, trained and evaluated on the benchmark's partial camera views."""
    m = load(SHIPPED_PARTIAL, "metrics.json")
    if not m or "test_unseen" not in m or m.get("view") != "partial":
        lines.append("No partial-view checkpoint evaluation stored.")
        return
    lines += [
        f"`checkpoints/compassnet_small_partial` (config/stack.yaml's model; run `{m['run']}`, the same recipe",
        "as the main table's row of that name but trained and evaluated on the partial views a camera sees)",
        "and, where stored, the optional `compassnet_small_partial_mpnet` (the same with all-mpnet-base-v2 as",
        "text encoder) and `compassnet_small_partial_mpnet_intents` (with train.extra_purposes and that encoder",
        "fine-tuned on the training intents; docs/compassnet.md):",
        "",
        "| checkpoint | split (partial views) | aIoU | AUC | SIM | MAE | target-instance acc. | choice acc. "
        "| abstention acc. | false activation |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, metrics in (("compassnet_small_partial", m),
                          ("compassnet_small_partial_mpnet", load(SHIPPED_PARTIAL_MPNET, "metrics.json")),
                          ("compassnet_small_partial_mpnet_intents", load(SHIPPED_PARTIAL_MPNET_FT, "metrics.json"))):
        for split in ("test_seen", "test_unseen"):
            r = (metrics or {}).get(split)
            if not r:
                continue
            lines.append(f"| {name} (run {metrics['run']}) | {split} | {pct(r['aiou'])} | {pct(r['auc'])} | "
                         f"{num(r['sim'])} | {num(r['mae'])} | {pct(r['target_instance_accuracy'])} | "
                         f"{pct(r.get('choice_accuracy'))} | {pct(r['abstention_accuracy'])} | "
                         f"{num(r['false_activation'])} |")


def main() -> None:
    """Collect (optional), ship (optional) and render."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--collect-main", nargs="*", default=[], metavar="KEY=RUN_DIR")
    p.add_argument(
        "--collect-ablations", default=None, metavar="DIR", help="a compass_perception.training.ablations --out dir"
    )
    p.add_argument("--ship", nargs=3, action="append", default=[], metavar=("NAME", "KEY=RUN_DIR", "VIEW"),
                   help="copy a run's final into the package as checkpoints/NAME (view full or partial), with a "
                   "metrics.json naming main-table row KEY, e.g. compassnet_small_partial "
                   "category_level_long=runs/catwipv_b partial (repeatable)")
    p.add_argument("--ship-final", default="final", choices=tuple(CALIBRATION_OF),
                   help="which of the run's calibrated copies --ship copies (scripts/calibrate_floor.sh writes the "
                   "final_* ones)")
    p.add_argument("--ship-trained-by", default=None, metavar="TEXT",
                   help="the commands that trained it, for metrics.json (default: scripts/train_shipped.sh)")
    p.add_argument("--out", default=str(REPO / "BENCHMARKS.md"))
    args = p.parse_args()
    for name, item, view in args.ship:
        if view not in ("full", "partial"):
            raise SystemExit(f"--ship VIEW must be full or partial, got {view!r}")
        key, path = item.split("=", 1)
        ship(key, Path(path), SHIPPED.parent / name, view=view, copy=args.ship_final, trained_by=args.ship_trained_by)
    for item in args.collect_main:
        key, path = item.split("=", 1)
        if key not in MAIN_ROWS:
            raise SystemExit(f"unknown main row {key!r}; use {sorted(MAIN_ROWS)}")
        collect(Path(path), RESULTS / "main" / key)
    if args.collect_ablations:
        for d in sorted(Path(args.collect_ablations).iterdir()):
            if d.is_dir() and d.name in ROW_LABELS and (d / "eval_test_unseen.json").is_file():
                collect(d, RESULTS / "ablations" / d.name)
    Path(args.out).write_text(render())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
