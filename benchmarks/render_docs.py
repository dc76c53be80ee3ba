"""Render BENCHMARKS.md, and the figures README.md and docs/*.md state, from the stored results.

    .venv/bin/python benchmarks/render_docs.py            # rewrite BENCHMARKS.md and every marked figure
    .venv/bin/python benchmarks/render_docs.py --check    # list what differs, exit 1 (test_docs_figures.py)

Inputs are the JSON files under benchmarks/results/ (written by compass-eval, training/ablations.py and the
benchmarks/bench_*.py scripts; each folder's provenance.json records commit, command and weights hash).
In the Markdown files a figure is `<!--fig:NAME-->TEXT<!--/fig-->` and a generated table or paragraph is
`<!--block:NAME-->` ... `<!--/block-->`; NAME is a key of figures() or blocks(). A shipped checkpoint's
folder benchmarks/results/compassnet/<checkpoint>/ holds eval_test_seen.json, eval_test_unseen.json,
eval_val_calibration.json, sweep_test_unseen.json, train_summary.json and provenance.json.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "benchmarks" / "results"
#: Procedural-benchmark checkpoints with stored test_seen / test_unseen results (keys of the figures): the
#: shipped procedural stage, and the full-view model of the same recipe the same-budget comparison uses
#: (trained by docs/compassnet.md's recipe, no longer shipped).
SHIPPED = {"partial": "compassnet_small_partial"}
FULL_VIEW = "compassnet_small"
#: The abstention goal on held-out phrasings (target-instance and abstention accuracy).
GOAL = 0.9
ABLATIONS = {
    "full": "CompassNet (ICI + BCR), the paper's model",
    "no_ici": "without ICI (global fusion, BCR kept)",
    "no_background": "without background token",
    "no_group_loss": "without group loss L_grp",
    "no_gated_propagation": "without gated propagation",
    "no_bcr": "without BCR",
    "no_tg_softmax": "without TG-Softmax",
    "no_tp_hardneg": "without TP-HardNeg",
    "global_baseline": "global-fusion baseline (without ICI and BCR)",
    "intent_match": "with the project's intent matching (config/compassnet.yaml)",
}
#: A marker in backticks is the syntax being described (docs/DEVELOPING.md), not a figure.
FIG = re.compile(r"(?<!`)<!--fig:([\w.]+)-->(.*?)<!--/fig-->", re.S)
BLOCK = re.compile(r"(?<!`)<!--block:([\w.]+)-->\n(.*?)<!--/block-->", re.S)


def _json(path: Path):
    return json.loads(path.read_text())


def _result(path: Path):
    """A bench script's stored figures: the "result" of a benchmarks/record.py file, or the file itself."""
    data = _json(path)
    return data["result"] if isinstance(data, dict) and "provenance" in data and "result" in data else data


def pct(x: float) -> str:
    """A fraction as a percentage with one decimal."""
    return f"{100 * x:.1f}%"


def p2(x: float) -> str:
    """A fraction as a percentage number with two decimals (table cells)."""
    return f"{100 * x:.2f}"


def best_at_floor(sweep: list[dict], floor: float = GOAL) -> dict | None:
    """The sweep row with the best target accuracy among those abstaining on >= `floor` of negatives."""
    rows = [r for r in sweep if r["abstention_accuracy"] >= floor]
    return max(rows, key=lambda r: (r["target_accuracy"], r["abstention_accuracy"])) if rows else None


def std_error(p: float, n: int) -> float:
    """Standard error of a proportion p measured on n samples."""
    return math.sqrt(p * (1 - p) / n)


def checkpoint_results(results: Path, name: str) -> dict:
    """The stored results of one shipped checkpoint (see the module docstring for the files)."""
    d = results / "compassnet" / name
    return {
        "seen": _json(d / "eval_test_seen.json"),
        "unseen": _json(d / "eval_test_unseen.json"),
        "calibration": _json(d / "eval_val_calibration.json"),
        "sweep": _json(d / "sweep_test_unseen.json"),
        "train": _json(d / "train_summary.json"),
        "provenance": _json(d / "provenance.json"),
    }


def _budget(dirs: list[Path]) -> str:
    """The training budget the result folders `dirs` share, from their config.yaml and train_summary.json."""
    import yaml

    budgets = set()
    for d in dirs:
        t = yaml.safe_load((d / "config.yaml").read_text())["train"]
        steps = _json(d / "train_summary.json")["steps"]
        q = t.get("queries_per_composition", 0)
        budgets.add(f"{steps} steps x {t['batch_size']} compositions x {q} queries" if q else
                    f"{steps} steps x batch {t['batch_size']}")
    return " / ".join(sorted(budgets))


def _ratio(a: float, b: float) -> str:
    return f"{a / b:.2f}x"


def figures(results: Path = RESULTS) -> dict[str, str]:
    """Every inline figure the Markdown files may cite, by name."""
    out: dict[str, str] = {"goal": f"{100 * GOAL:.0f}%"}
    for key, name in SHIPPED.items():
        r = checkpoint_results(results, name)
        s, u = r["seen"], r["unseen"]
        out[f"{key}.seen_target"] = pct(s["target_instance_accuracy"])
        out[f"{key}.seen_abstention"] = pct(s["abstention_accuracy"])
        out[f"{key}.unseen_choice"] = pct(u["choice_accuracy"])
        out[f"{key}.unseen_target"] = pct(u["target_instance_accuracy"])
        out[f"{key}.unseen_abstention"] = pct(u["abstention_accuracy"])
        out[f"{key}.threshold"] = f"{r['calibration']['abstain_threshold']:.2f}"
        best = best_at_floor(r["sweep"]["sweep"])
        out[f"{key}.best_at_goal"] = (
            f"{pct(best['target_accuracy'])} target accuracy at {pct(best['abstention_accuracy'])} abstention "
            f"(threshold {best['threshold']:.2f})" if best else f"no threshold reaching {out['goal']} abstention")
    ship = checkpoint_results(results, FULL_VIEW)["unseen"]["aiou"]
    base = results / "compassnet" / "baselines"
    glob = _json(base / "global_baseline" / "eval_test_unseen.json")["aiou"]
    paper = _json(base / "ici_bcr" / "eval_test_unseen.json")["aiou"]
    out["aiou.full_view_vs_baseline"] = _ratio(ship, glob)
    out["aiou.ici_bcr_vs_baseline"] = _ratio(paper, glob)
    lat = {m["mode"]: m for m in _result(results / "stack_latency.json")}
    for mode, tag in (("stack", "one"), ("processes", "three")):
        for rate in ("5Hz", "30Hz"):
            out[f"stack.p50_{rate}_{tag}"] = f"{lat[mode]['rates'][rate]['end_to_end_p50_ms']:.0f} ms"
    out.update(grounding_figures(results))
    agree = _result(results / "stack_agreement.json")
    out["agreement.decisions"] = f"{agree['decisions_correct']} of {agree['decisions']}"
    out["agreement.scenes"] = str(len(agree["scenes"]))
    out.update(sim_figures(results))
    return out


def _metric_row(label: str, r: dict, *extra: str) -> str:
    cells = [p2(r["aiou"]), p2(r["auc"]), f"{r['sim']:.3f}", f"{r['mae']:.3f}", p2(r["target_instance_accuracy"]),
             p2(r["choice_accuracy"]), p2(r["abstention_accuracy"]), f"{r['false_activation']:.3f}"]
    return "| " + " | ".join([label, *extra, *cells]) + " |"


def stack_latency_table(results: Path) -> str:
    """The end-to-end latency table of docs/stack.md (benchmarks/results/stack_latency.json)."""
    lines = ["| mode | rate | frames answered / dropped | perception p50 | CompassNet p50 | grasp p50 (p95) "
             "| image -> result p50 (p95) | 1-min load average |", "|---|---|---|---|---|---|---|---|"]
    names = {"stack": "compass-stack (one process)", "processes": "compass-stack --processes"}
    for m in _result(results / "stack_latency.json"):
        for rate, r in m["rates"].items():
            lines.append(
                f"| {names[m['mode']]} | {rate} | {r['results']} / {r['dropped']} | {r['perception_p50_ms']:.0f} ms | "
                f"{r['compassnet_p50_ms']:.0f} ms | {r['grasp_p50_ms']:.0f} ms ({r['grasp_p95_ms']:.0f}) | "
                f"{r['end_to_end_p50_ms']:.0f} ms ({r['end_to_end_p95_ms']:.0f}) | {m['load_average_1min']:.2f} |")
    return "\n".join(lines) + "\n"


def stack_soak(results: Path) -> str:
    """The memory figures of a soak run (benchmarks/results/stack_soak.json)."""
    s = _result(results / "stack_soak.json")[0]["soak"]
    return (f"resident memory of the stack {s['rss_first_mb']:.0f} MB at the start, {s['rss_last_mb']:.0f} MB at the "
            f"end (max {s['rss_max_mb']:.0f} MB) of {s['seconds']:.0f} s of 30 Hz replay, "
            f"{s['slope_mb_per_min_after_warmup']:.1f} MB/min after warm-up\n")


def stack_agreement_table(results: Path) -> str:
    """Per-seed decisions of the stack against ground truth (benchmarks/results/stack_agreement.json)."""
    a = _result(results / "stack_agreement.json")
    lines = [f"{a['decisions_correct']}/{a['decisions']} decisions right: {a['positive_correct']}/{a['positives']} "
             f"grasps on the intended object, {a['abstention_correct']}/{a['negatives']} abstentions, both pair "
             f"intents right in {a['scenes_with_both_pair_intents_right']}/{len(a['scenes'])} scenes "
             "(expected -> what the stack did):", "",
             "| seed | objects | pair intent 1 / pair intent 2 / abstention intent |", "|---|---|---|"]
    for s in a["scenes"]:
        cells = [f"{x['expected']}->{x['chosen']}" + ("" if x["correct"] else " (wrong)") for x in s["answers"]]
        lines.append(f"| {s['seed']} | {', '.join(s['objects'])} | {' / '.join(cells)} |")
    return "\n".join(lines) + "\n"


def completion_views_table(results: Path) -> str:
    """Single-view grasps against the true shape (benchmarks/results/completion_views.json)."""
    c = _result(results / "completion_views.json")
    lines = [f"| object | views with a grasp, of {c['views_per_object']} | grasps | deepest inside the true shape, mm "
             "| parts deeper than the limit | largest contact error, mm |", "|---|---|---|---|---|---|"]
    for name, o in c["objects"].items():
        lines.append(f"| {name} | {o['views_with_grasp']} | {o['grasps']} | {o['deepest_mm']:.1f} | "
                     f"{pct(o['share_of_parts_beyond_limit'])} (limit {o['limit_mm']} mm) | "
                     f"{o['largest_contact_error_mm']:.1f} |")
    return "\n".join(lines) + "\n"


def grasp_views(results: Path) -> str:
    """Grasp coverage over rendered scenes (benchmarks/results/grasp_views.json)."""
    g = _result(results / "grasp_views.json")
    c = g["settings"]["configured"]
    missing = ", ".join(f"{k} {v['with_grasp']}/{v['objects']}" for k, v in sorted(c["per_category"].items())
                        if v["with_grasp"] < v["objects"])
    reasons: dict[str, int] = {}
    for r in c["rows"]:
        if r["status"] != "ok":
            reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
    why = "; ".join(f"{n} {k}" for k, n in sorted(reasons.items(), key=lambda kv: -kv[1]))
    return (f"Over {g['scenes']} scenes: a grasp on {c['with_grasp']} of {c['objects']} segmented objects, the best "
            f"grasp with a finger within 1.5 cm of the true surface on {c['best_grasp_on_surface']}; plan_grasps "
            f"{c['plan_ms_p50']:.0f} ms per object at the median ({c['plan_ms_p95']:.0f} ms p95). Categories not "
            f"always grasped: {missing}. Why not: {why}.\n")


def grasp_speed(results: Path) -> str:
    """plan_grasps latency (benchmarks/results/grasp_speed.json, stored by benchmarks/record.py)."""
    stored = _json(results / "grasp_speed.json")
    g, p = stored["result"], stored["provenance"]
    lines = ["| target | wall p50 ms | wall p95 ms | CPU p50 ms | CPU p95 ms | calls |", "|---|---|---|---|---|---|"]
    for name in [*g["per_target"], "overall"]:
        w = g["overall"] if name == "overall" else g["per_target"][name]
        c = g["overall_cpu"] if name == "overall" else g["per_target_cpu"][name]
        lines.append(f"| {name} | {w['p50_ms']:.0f} | {w['p95_ms']:.0f} | {c['p50_ms']:.0f} | {c['p95_ms']:.0f} | "
                     f"{w['n']} |")
    met = "met" if g["overall"]["p50_ms"] <= g["target_p50_ms"] else "not met"
    cpu_met = "met" if g["overall_cpu"]["p50_ms"] <= g["target_p50_ms"] else "not met"
    lines += ["", f"{g['candidates_per_call']} candidates per call, {g['candidates_per_second']:.0f} candidates per "
              f"second, status ok in {pct(g['ok_share'])} of calls; goal p50 <= {g['target_p50_ms']:.0f} ms: {met} "
              f"on wall time, {cpu_met} on CPU time, at 1-min load average {p['load_average_1min']:.1f} on "
              f"{p['cpus']} CPUs (commit {p['commit'][:10]}; the wall time includes waiting for a core)."]
    return "\n".join(lines) + "\n"


def segmentation_clutter(results: Path) -> str:
    """The geometric segmenter on the frozen cluttered evaluation frames (segmentation_clutter.json, record.py)."""
    stored = _json(results / "segmentation_clutter.json")
    r, p = stored["result"], stored["provenance"]
    s = r["summary"]
    seeds = f"{r['first_seed']}-{r['first_seed'] + r['frames'] - 1}"
    lines = ["| frames (seeds) | objects | mean IoU of matched instances | objects found | frames with a merge "
             "| frames with a split | frames with neither | perception p50 / p90, wall (ms) | CPU time p50 / p90 (ms) "
             "| load (1 min) | commit |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    lines.append(f"| {s['frames']} ({seeds}) | {s['objects']} | **{s['mean_iou_matched']:.3f}** (>= 0.80) | "
                 f"**{s['objects_found']} ({pct(s['found_share'])})** (>= 90%) | {s['frames_with_merge']} | "
                 f"{s['frames_with_split']} | **{pct(s['clean_frame_share'])}** (>= 90%) | "
                 f"{s['perception_ms_p50']:.0f} / {s['perception_ms_p90']:.0f} (segmentation "
                 f"{s['segmentation_ms_p50']:.0f}) | {s['perception_cpu_ms_p50']:.0f} / "
                 f"{s['perception_cpu_ms_p90']:.0f} | {p['load_average_1min']:.1f} | {p['commit'][:7]} |")
    worst = [(name, c) for name, c in s["failures_by_object"].items() if c["missed"] + c["split"] + c["merged"]][:10]
    lines += ["", "Objects most often wrong (frames missed / split / merged, of frames visible): " + "; ".join(
        f"{name} {c['missed']}/{c['split']}/{c['merged']} of {c['visible']}" for name, c in worst) + ". "
        f"{r['mesh_files']} mesh files; masks on no object: {s['spurious_masks']}; mean IoU over all visible "
        f"objects, unmatched ones as 0: {s['mean_iou_all']:.3f}."]
    return "\n".join(lines) + "\n"


def segmentation_scenes(results: Path) -> str:
    """The geometric segmenter on compass-render-scene's separated scenes (segmentation.json, record.py)."""
    r = _result(results / "segmentation.json")
    c, o = r["settings"]["configured"], r["settings"]["overhang_height_0"]
    p = _json(results / "segmentation.json").get("provenance")
    split = {}
    for names in c["split"].values():
        for name in names:
            split[name] = split.get(name, 0) + 1
    first = r.get("first_scene", 0)
    return (f"Scenes {first}-{first + r['scenes'] - 1}: **{c['exact_scenes']} of {r['scenes']}** with exactly one mask "
            f"per visible object and no other mask; of {c['objects']} objects {c['objects_split']} split and "
            f"{c['objects_missed']} missed, {c['masks_over_two_objects']} masks over two objects, "
            f"{c['spurious_masks']} on no object; split most often: "
            + ", ".join(f"{n} {k}" for n, k in sorted(split.items(), key=lambda kv: -kv[1])[:6])
            + f". Without the overhang rule: {o['exact_scenes']} scenes."
            + (f" Commit {p['commit'][:7]}, load {p['load_average_1min']:.1f}." if p else "") + "\n")


SIM_RUNS = {"procedural": "sim_grasp_procedural.json", "real": "sim_grasp_real.json"}
#: Intent-success targets of the sim runs (grasp success given the right object: 85%, one trial: 10 s).
SIM_TARGETS = {"procedural": 0.8, "real": 0.7}
SIM_METHODS = {"compass": "compass (the stack)",
               "object_baseline": "object_baseline (chosen object, affordance ignored)",
               "scene_baseline": "scene_baseline (best grasp anywhere)"}


def _kn(r: dict, share: bool = False) -> str:
    return f"{r['k']}/{r['n']}" + (f" ({100 * r['rate']:.0f}%)" if share and r["n"] else "")


def sim_failures(doc: dict) -> dict[str, int]:
    """The stack's trials by outcome: the model's part (wrong object, abstained), the grasp's (right object)."""
    out = dict.fromkeys(("success", "abstained", "wrong_object", "no_grasp", "not_held", "knocked_other"), 0)
    for t in doc["trials_detail"]:
        m = t["methods"]["compass"]
        key = ("success" if m["success"] else "abstained" if m["chosen_object"] < 0 else "wrong_object"
               if not m["right_object"] else "no_grasp" if not m["has_grasp"] else "knocked_other"
               if m["lifted_intended"] else "not_held")
        out[key] += 1
    return out


def sim_section(results: Path, kind: str) -> str:
    """The methods table, the split of the stack's failures and its per-category figures of one stored sim run."""
    doc = _result(results / SIM_RUNS[kind])
    cols = ("right_object", "grasp_success_given_right_object", "intent_success", "grasp_on_affordance_region",
            "wrong_object_lifts", "knocked_others_off", "no_grasp")
    lines = ["| method | right object | grasp success given right object | intent success | grasp on the affordance "
             "region | wrong-object lifts | others knocked off | no grasp |", "|---|---|---|---|---|---|---|---|"]
    for m, label in SIM_METHODS.items():
        r = doc["overall"][m]
        cells = [_kn(r[c], c in ("grasp_success_given_right_object", "grasp_on_affordance_region")) for c in cols]
        cells[2] = f"**{cells[2]}**" if m == "compass" else cells[2]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    f = sim_failures(doc)
    lost = doc["trials"] - f["success"]
    lines += ["", f"The stack's {lost} failed trials: the model's part, {f['wrong_object']} wrong object and "
              f"{f['abstained']} abstained; the grasp's part (the right object chosen), {f['no_grasp']} with no "
              f"collision-free grasp, {f['not_held']} executed and not held, {f['knocked_other']} lifted but knocking "
              f"another object off.", ""]
    per = doc["per_category"]
    lines.append("By intended category, grasp success given the right object (right-object trials): " + ", ".join(
        f"{c.replace('_', ' ')} {_kn(v['compass']['grasp_success_given_right_object'])}" for c, v in per.items()
        if v["compass"]["grasp_success_given_right_object"]["n"]) + ".")
    return "\n".join(lines) + "\n"


def sim_sweep(results: Path, name: str = "sim_grasp_plates_tilt.json") -> str:
    """One setting swept on validation trials (bench_sim_grasp.py --sweep): each value's figures, its command."""
    stored = _json(results / name)
    doc, prov = stored["result"], stored["provenance"]
    setting = doc["sweep"].split(".")[-1]
    lines = [f"| `{setting}` | intent success | grasp success given right object | grasp on the affordance region "
             "| no grasp |", "|---|---|---|---|---|"]
    best = max(r["overall"]["compass"]["intent_success"]["k"] for r in doc["runs"])
    for r in doc["runs"]:
        c = r["overall"]["compass"]
        cell = _kn(c["intent_success"])
        lines.append(f"| {r['value']:g} | {f'**{cell}**' if c['intent_success']['k'] == best else cell} | "
                     f"{_kn(c['grasp_success_given_right_object'], True)} | "
                     f"{_kn(c['grasp_on_affordance_region'], True)} | {_kn(c['no_grasp'])} |")
    command = prov["command"]
    if doc["objects_folder"]:
        command = command.replace(str(doc["objects_folder"]), "MESHES")
    first_seed = doc["command"].split("--seed ")[1].split()[0] if "--seed " in doc["command"] else "0"
    lines += ["", f"`{command}` at commit {prov['commit'][:7]} ({doc['trials']} trials per value, "
              f"categories {', '.join(doc['categories'] or ['all'])}, scene seeds from {first_seed})."]
    return "\n".join(lines) + "\n"

def sim_figures(results: Path) -> dict[str, str]:
    """Inline figures of the stored sim runs (docs/simulation.md)."""
    out = {}
    for kind, name in SIM_RUNS.items():
        stored = _json(results / name)
        doc, prov = _result(results / name), stored.get("provenance", {})
        r = doc["overall"]["compass"]
        out[f"sim.{kind}.trials"] = str(doc["trials"])
        out[f"sim.{kind}.intent"] = _kn(r["intent_success"])
        out[f"sim.{kind}.right"] = _kn(r["right_object"])
        out[f"sim.{kind}.grasp"] = _kn(r["grasp_success_given_right_object"], True)
        out[f"sim.{kind}.objects"] = str(doc["distinct_intended_objects"])
        out[f"sim.{kind}.seconds"] = (f"{doc['seconds_per_trial']['mean']:.1f} s mean, "
                                      f"{doc['seconds_per_trial']['max']:.1f} s max")
        out[f"sim.{kind}.load"] = f"{prov.get('load_average_1min', doc['load_average_at_start'][0]):.1f}"
        out[f"sim.{kind}.checkpoint"] = f"{doc['checkpoint']} (weights sha256 {doc['checkpoint_hash']})"
        out[f"sim.{kind}.commit"] = str(prov.get("commit", doc["commit"]))[:7]
        out[f"sim.{kind}.intent_met"] = "yes" if r["intent_success"]["rate"] >= SIM_TARGETS[kind] else "no"
        out[f"sim.{kind}.grasp_met"] = "yes" if r["grasp_success_given_right_object"]["rate"] >= 0.85 else "no"
        s = doc["seconds_per_trial"]
        out[f"sim.{kind}.seconds_met"] = (f"mean {'yes' if s['mean'] <= 10 else 'no'}, "
                                          f"max {'yes' if s['max'] <= 10 else 'no'}")
    return out


def dataset_generation(results: Path) -> str:
    """Generated sizes, counts and generation time (benchmarks/results/dataset_generation.json)."""
    stored = _json(results / "dataset_generation.json")
    p = stored["provenance"]
    lines = ["| size | compositions | queries | negatives | disk | generation |", "|---|---|---|---|---|---|"]
    for r in stored["result"]:
        lines.append(f"| {r['size']} | {r['compositions']:,} | {r['queries']:,} | {r['negatives']:,} "
                     f"({pct(r['negatives'] / r['queries'])}) | {r['disk_mb']} MB | {r['seconds']} s with "
                     f"{r['workers']} workers |")
    lines += ["", f"At 1-min load average {p['load_average_1min']:.1f} on {p['cpus']} CPUs "
              f"(commit {p['commit'][:10]})."]
    return "\n".join(lines) + "\n"


#: benchmarks/bench_grounding.py's rows, in table order.
GROUNDING_ROWS = {
    "procedural": "procedural test_unseen (split of its own seed), one camera view",
    "procedural_people": "the same scenes, people's intents",
    "procedural_perceived": "the same scenes, one view as the stack perceives it",
    "procedural_perceived_people": "the same scenes, one view as the stack perceives it, people's intents",
    "real_full": "held-out real objects, full surfaces",
    "real_view": "held-out real objects, one noisy camera view",
    "real_people": "held-out real objects, one noisy view, people's intents",
    "real_perceived": "held-out real objects, one view as the stack perceives it",
    "real_perceived_people": "held-out real objects, one view as the stack perceives it, people's intents",
}
#: The row the targets are stated on: real held-out objects, one view as the stack sees it, people's words.
HEADLINE = "real_perceived_people"
#: The checkpoints with stored grounding rows (folders of benchmarks/results/grounding/), in table order.
GROUNDING_MODELS = {
    "compassnet": "`compassnet` (default)",
    "previous_default": "previous default (cbce0810: the network before the last stage, prior on two draws)",
    "compassnet_small_partial": "`compassnet_small_partial` (procedural stage)",
    "baseline_budget": "global-fusion baseline, same budget",
    "baseline_prior": "the same baseline with the default's shape prior",
}
#: The target of the real-world rows (target-instance accuracy at >= GOAL abstention) and of explicit names.
REAL_TARGET, NAMES_TARGET = 0.85, 0.95


def grounding(results: Path) -> dict[str, dict[str, dict]]:
    """Stored grounding rows: {model: {row: record file}} for every model folder present."""
    base = results / "grounding"
    out = {}
    for name in GROUNDING_MODELS:
        files = {row: base / name / f"{row}.json" for row in GROUNDING_ROWS}
        rows = {row: _json(f) for row, f in files.items() if f.is_file()}
        if rows:
            out[name] = rows
    return out


def _cell(r: dict) -> str:
    """A grounding table cell: target-instance accuracy / abstention accuracy / aIoU of one eval result."""
    return f"{p2(r['target_instance_accuracy'])} / {p2(r['abstention_accuracy'])} / {p2(r['aiou'])}"


def grounding_section(results: Path) -> list[str]:
    """BENCHMARKS.md's first section: the default checkpoint where a robot user meets it."""
    g = grounding(results)
    if not g:
        return []
    out = ["## Where a robot user meets it: real objects, one camera, people's words", "",
           "`benchmarks/bench_grounding.py` (each row one `compass-eval` run, evenly spaced samples, the checkpoint's",
           "own abstention threshold chosen on validation data). The held-out real objects (31 meshes, object- and",
           "shape-disjoint from training) and people's intents (590 positive and 120 negative, written blind and",
           "frozen before these runs) judged nothing that was chosen. \"One noisy camera view\" is the benchmark's",
           "rendered view with its depth-camera noise; \"as the stack perceives it\" is the same view without what",
           "the stack's perception stage removes (the table band and flying pixels: `--view perceived`), the",
           "clouds the nodes hand CompassNet. Cells: target-instance accuracy / abstention accuracy / aIoU, in",
           "percent. Targets: real held-out objects, one view as the stack perceives it, people's intents: "
           f"{pct(REAL_TARGET)} target at >= {pct(GOAL)} abstention; explicit object names: {pct(NAMES_TARGET)} "
           "right object.", "",
           "Data: `compass-dataset generate --size small --compositions 1000 --seed 2027 --out data/small_s2027`",
           "(procedural rows) and `compass-dataset generate --size small --compositions 400 --seed 101 --out",
           "data/real_heldout --real-meshes MESHES --real-split heldout --real-only` (real rows; docs/benchmark.md).",
           "The global-fusion baseline (`config/compassnet_default_baseline.yaml`: the default's data, written intents",
           "and heads, the frozen intent classifier included; PointRefer-style fusion over the whole cloud, no",
           "instance bounds, no BCR) had the default's budget: 5200 steps of 8 compositions x 6 queries, as four",
           "stages like the default's (1200 steps on `data/mixed_jit`'s raw views from scratch, the ablation table's",
           "baseline; 1600 more on its perceived views; 1200 more on `data/mixed_jit13`'s and 1200 more on",
           "`data/mixed_jit14`'s, the default's last two stages), against the default's 1600 procedural, 1200, 1200",
           "and 1200. Its prior (last column) is fitted by the default's command to the same three draws; each",
           "threshold was calibrated on val the same way.", "",
           "| rows | " + " | ".join(GROUNDING_MODELS[m] for m in g) + " |", "|---|" + "---|" * len(g)]
    for row, label in GROUNDING_ROWS.items():
        cells = []
        for rows in g.values():
            r = rows[row]["result"] if row in rows else None
            cells.append("-" if r is None else _cell(r))
        out.append(f"| {label} | " + " | ".join(cells) + " |")
    if all(HEADLINE in g.get(m, {}) for m in ("compassnet", "baseline_budget", "baseline_prior")):
        a, b, c = (g[m][HEADLINE]["result"]["aiou"] for m in ("compassnet", "baseline_budget", "baseline_prior"))
        out += ["", f"aIoU of the default over the baseline's on the headline row ({GROUNDING_ROWS[HEADLINE]}): "
                f"{a / c:.2f}x against the baseline with the same shape prior, the fair comparison (target 1.3x); "
                f"{a / b:.2f}x against the baseline without it."]
    out += ["", "Explicit object names (\"hand me the scissors\"; the `explicit` style of people's intents), right",
            "object (choice accuracy, abstention aside) / target-instance accuracy:", ""]
    for name, rows in g.items():
        parts = []
        for row in ("procedural_people", "real_people", HEADLINE):
            st = rows.get(row, {}).get("result", {}).get("per_style", {}).get("explicit")
            if st:
                parts.append(f"{GROUNDING_ROWS[row]}: {pct(st['choice_accuracy'])} / "
                             f"{pct(st['target_instance_accuracy'])} ({st['n_positive']} samples)")
        if parts:
            out.append(f"- {GROUNDING_MODELS[name]}: " + "; ".join(parts) + ".")
    lat_file = results / "grounding" / "compassnet" / "latency_1thread.json"
    if lat_file.is_file():
        lat = _json(lat_file)
        cell, prov = lat["result"]["latency_ms"]["4x2048"], lat["provenance"]
        out += ["", f"Inference of the default on one CPU thread, 4 objects x 2048 points (`{prov['command']}`, load "
                f"{prov['load_average_1min']:.1f}): p50 {cell['with_bcr/cached_intent']['p50']:.0f} ms with a cached "
                f"intent, {cell['with_bcr/new_intent']['p50']:.0f} ms with a new one (goal: 100 ms)."]
    out += ["", "Every row is one `compass_perception.training.evaluate --checkpoint CHECKPOINT --split test_unseen "
            "--max-samples 600 --json --no-progress` with the row's own arguments:", ""]
    args_of: dict[str, str] = {}
    for rows in g.values():
        for row, rec in rows.items():
            cmd = rec["provenance"]["command"].split(" -m ", 1)[-1].split()
            keep, i = [], 0
            while i < len(cmd):
                if cmd[i] in ("--data", "--view", "--intents"):
                    keep += [cmd[i], cmd[i + 1]]
                    i += 2
                else:
                    i += 1
            args_of.setdefault(row, " ".join(keep))
    out += [f"- {row}: `{args}`" for row, args in args_of.items()]
    out += ["", "Per model: checkpoint, weights sha256, threshold (chosen on val), and per row positives / negatives, "
            "the commit that stored it and the threads:", ""]
    for name, rows in g.items():
        first = next(iter(rows.values()))
        cmd = first["provenance"]["command"].split()
        ck = cmd[cmd.index("--checkpoint") + 1] if "--checkpoint" in cmd else "?"
        r = first["result"]
        cells = []
        for row, rec in rows.items():
            c = rec["provenance"]["command"].split()
            threads = c[c.index("--threads") + 1] if "--threads" in c else "?"
            cells.append(f"{row} {rec['result']['n_positive']}/{rec['result']['n_negative']} "
                         f"{rec['provenance']['commit'][:7]} {threads}t")
        out.append(f"- {GROUNDING_MODELS[name]}: `{ck}`, sha256 {r['checkpoint_sha256'][:16]}..., threshold "
                   f"{r['threshold']:.2f}; " + ", ".join(cells))
    return out + [""]


#: The default recipe's module ablation (config/default_ablations/), each trained from scratch with the
#: baseline's budget; folders of benchmarks/results/grounding/, in table order.
ABLATION_MODELS = {
    "baseline": "neither (global-fusion baseline)",
    "default_no_bcr": "ICI, no BCR",
    "default_full": "ICI + BCR",
    "ablation_neither_prior": "neither, with the shape prior",
    "default_no_bcr_prior": "ICI, no BCR, with the shape prior",
    "default_full_prior": "ICI + BCR, with the shape prior",
}
ABLATION_ROWS = ("real_full", "real_view", "real_people")


def ablation_section(results: Path) -> list[str]:
    """What ICI and BCR each add on the real held-out rows, at one training budget."""
    base = results / "grounding"
    rows = {m: {r: _json(base / m / f"{r}.json") for r in ABLATION_ROWS if (base / m / f"{r}.json").is_file()}
            for m in ABLATION_MODELS}
    rows = {m: v for m, v in rows.items() if len(v) == len(ABLATION_ROWS)}
    if not all(m in rows for m in list(ABLATION_MODELS)[:3]):
        return []
    out = ["## What ICI and BCR each add on real objects", "",
           "The default's recipe (data, written intents, heads, frozen intent classifier; the raw noisy views it used",
           "before the perceived view) trained from scratch for 1200 steps on its fine-tune data with and without the",
           "paper's two modules (`config/default_ablations/` and the baseline's config), at one budget and from one",
           "seed each (one standard error of a target accuracy there is about 2 points), each row's abstention",
           "threshold calibrated on val with the calibration intents (`compass-eval --calibrate --min-abstention",
           "0.9`), then `benchmarks/bench_grounding.py --rows",
           "real_full real_view real_people` once. The last three columns are the same three networks with the",
           "default's shape prior fitted to each (`compass-fit-shape-prior --data data/mixed_jit data/mixed_jit13",
           "--weight 1.0`, on each network's own training view), calibrated the same way and run once.",
           "Cells: target-instance accuracy / abstention accuracy / aIoU.", "",
           "| rows | " + " | ".join(ABLATION_MODELS.values()) + " |", "|---|" + "---|" * len(ABLATION_MODELS)]
    for row in ABLATION_ROWS:
        cells = [_cell(rows[m][row]["result"]) for m in ABLATION_MODELS]
        out.append(f"| {GROUNDING_ROWS[row]} | " + " | ".join(cells) + " |")
    out += ["", "Weights sha256 and thresholds: " + "; ".join(
        f"{label}: {rows[m][ABLATION_ROWS[0]]['result']['checkpoint_sha256'][:16]}..., "
        f"{rows[m][ABLATION_ROWS[0]]['result']['threshold']:.2f}" for m, label in ABLATION_MODELS.items()) + ".", ""]
    return out


def grounding_figures(results: Path) -> dict[str, str]:
    """Inline figures of the default checkpoint's grounding rows (README, docs/compassnet.md)."""
    out = {"goal.real": f"{100 * REAL_TARGET:.0f}%", "goal.names": f"{100 * NAMES_TARGET:.0f}%"}
    g = grounding(results)
    for row, rec in g.get("compassnet_small_partial", {}).items():  # the procedural stage, for comparison
        out[f"grounding.stage.{row}_target"] = pct(rec["result"]["target_instance_accuracy"])
    for row, rec in g.get("compassnet", {}).items():
        r = rec["result"]
        out[f"grounding.{row}_target"] = pct(r["target_instance_accuracy"])
        out[f"grounding.{row}_abstention"] = pct(r["abstention_accuracy"])
        out[f"grounding.{row}_choice"] = pct(r["choice_accuracy"])
        st = r.get("per_style", {}).get("explicit")
        if st:
            out[f"grounding.{row}_explicit"] = pct(st["choice_accuracy"])
    for other in sorted((results / "grounding" / "compassnet").glob("validation_candidate_*.json")):
        v = _json(other)["result"]  # a candidate the default was chosen over, on the same val
        name = other.stem.removeprefix("validation_candidate_")
        out[f"val.{name}_target"], out[f"val.{name}_abstention"] = (pct(v["target_instance_accuracy"]),
                                                                  pct(v["abstention_accuracy"]))
    val = results / "grounding" / "compassnet" / "validation_compassnet.json"
    prev_cal = results / "grounding" / "previous_default" / "eval_val_calibration.json"
    if val.is_file() and prev_cal.is_file():  # the choice between defaults, on val
        v = _json(val)["result"]
        out["val.default_target"], out["val.default_abstention"] = (pct(v["target_instance_accuracy"]),
                                                                    pct(v["abstention_accuracy"]))
        prev = _json(prev_cal)
        _, t, a = next(row for row in prev["sweep"] if abs(row[0] - prev["abstain_threshold"]) < 1e-9)
        out["val.previous_target"], out["val.previous_abstention"] = pct(t), pct(a)
    for key, name in (("neither", "ablation_neither_prior"), ("ici", "default_no_bcr_prior"),
                      ("ici_bcr", "default_full_prior")):  # the module ablation with the shape prior
        f = results / "grounding" / name / "real_people.json"
        if f.is_file():
            out[f"ablation.prior.{key}"] = pct(_json(f)["result"]["target_instance_accuracy"])
    transfer = results / "grounding" / "shape_prior_transfer.json"
    if transfer.is_file():  # the shape prior fitted on procedural shapes alone, on real training-split objects
        t = _json(transfer)["result"]
        for steps, rec in t["prior"].items():
            out[f"prior.transfer_{steps}"] = f"{100 * rec['mean']:.0f}%"
        out["prior.transfer_head"] = f"{100 * t['category_head']['accuracy']:.0f}%"
    for key, name in (("bend", "jit14"), ("nobend", "jit13")):  # the same, from a draw with / without --flat-bend
        f = results / "grounding" / f"shape_prior_transfer_{name}.json"
        if f.is_file():
            out[f"transfer.{key}"] = pct(_json(f)["result"]["prior"]["150"]["mean"])
    for row, rec in g.get("previous_default", {}).items():  # the default it replaced, same rows
        out[f"grounding.previous.{row}_target"] = pct(rec["result"]["target_instance_accuracy"])
        out[f"grounding.previous.{row}_abstention"] = pct(rec["result"]["abstention_accuracy"])
        st = rec["result"].get("per_style", {}).get("explicit")
        if st:
            out[f"grounding.previous.{row}_explicit"] = pct(st["choice_accuracy"])
    if HEADLINE in g.get("compassnet", {}):  # one standard error of the default's headline target accuracy
        r = g["compassnet"][HEADLINE]["result"]
        out["grounding.headline_se"] = f"{100 * std_error(r['target_instance_accuracy'], r['n_positive']):.1f} points"
    for name, key in (("baseline_budget", "baseline"), ("baseline_prior", "baseline_prior")):  # global fusion
        for row, rec in g.get(name, {}).items():
            out[f"grounding.{key}.{row}_target"] = pct(rec["result"]["target_instance_accuracy"])
            out[f"grounding.{key}.{row}_abstention"] = pct(rec["result"]["abstention_accuracy"])
            if row in g.get("compassnet", {}):
                out[f"grounding.{row}_aiou_vs_{key}"] = \
                    f"{g['compassnet'][row]['result']['aiou'] / rec['result']['aiou']:.2f}x"
    return out


def blocks(results: Path = RESULTS) -> dict[str, str]:
    """Every generated block the Markdown files may hold, by name."""
    return {"stack_latency": stack_latency_table(results), "stack_agreement": stack_agreement_table(results),
            "stack_soak": stack_soak(results), "completion_views": completion_views_table(results),
            "grasp_views": grasp_views(results), "grasp_speed": grasp_speed(results),
            "sim_procedural": sim_section(results, "procedural"), "sim_real": sim_section(results, "real"),
            "sim_plates_tilt": sim_sweep(results),
            "sim_confidence_exponent_real": sim_sweep(results, "sim_grasp_confidence_exponent_real.json"),
            "sim_confidence_exponent_procedural": sim_sweep(results, "sim_grasp_confidence_exponent_procedural.json"),
            "dataset_generation": dataset_generation(results),
            "segmentation_clutter": segmentation_clutter(results), "segmentation_scenes": segmentation_scenes(results)}


def benchmarks_md(results: Path = RESULTS) -> str:
    """The whole of BENCHMARKS.md."""
    cn = results / "compassnet"
    head = ("| checkpoint | split | aIoU | AUC | SIM | MAE | target-instance acc. | choice acc. | abstention acc. "
            "| false activation |")
    out = [
        "# Benchmarks", "",
        "Generated by `benchmarks/render_docs.py` from the JSON files under `benchmarks/results/compassnet/`; do not",
        "edit by hand (`test/unit/test_docs_figures.py` fails when this file and the stored results disagree).", "",
        "Data: the project's procedural CompassAD-style benchmark, size `small` (`compass-dataset generate --size",
        "small --seed 0`). Metrics: `compass_perception.metrics` (LASO/IAGNet definitions; aIoU, AUC and",
        "accuracies in percent). Evaluations: evenly spaced samples of each test split at 2048 points per object,",
        "on a 2-core CPU shared with other jobs. Each result folder's `provenance.json` names the commit that",
        "stored it, the commands and, for a shipped checkpoint, the sha256 of its weights.", "",
        *grounding_section(results),
        *ablation_section(results),
        "## The procedural stage on the procedural benchmark", "",
        "`compassnet_small_partial`, the default's starting point (shipped), on `small` (seed 0) partial views.",
        "test_seen uses the training phrasings on held-out scenes; test_unseen held-out",
        "phrasings and verbs. Target-instance accuracy counts a positive as right only when the model picks the",
        "right object and does not abstain; choice accuracy ignores abstention.", "",
        head, "|---|---|---|---|---|---|---|---|---|---|",
    ]
    cards = []
    for name in SHIPPED.values():
        r = checkpoint_results(results, name)
        for split in ("seen", "unseen"):
            out.append(_metric_row(name, r[split], f"test_{split}"))
        u, p, cal = r["unseen"], r["provenance"], r["calibration"]
        se = std_error(u["target_instance_accuracy"], u["n_positive"])
        cards.append(f"- `{name}`: abstain_threshold {cal['abstain_threshold']:.2f} (best balanced accuracy on "
                     f"val), {r['train']['steps']} training steps ({r['train']['wall_s'] / 60:.0f} min); test_unseen "
                     f"{u['n_positive']} positives / {u['n_negative']} negatives, so target accuracy is known to about "
                     f"+-{100 * se:.1f} points (one standard error); weights sha256 {p['weights_sha256'][:16]}..., "
                     f"stored at commit {p['commit'][:10]}.")
    out += ["", *cards, "", "## Operating points on held-out phrasings", "",
            "`compass-eval --sweep --split test_unseen --max-samples 1000` scores one evaluation at every threshold.",
            "It shows the trade-off the compassnet node's `abstain_threshold` parameter makes; the shipped thresholds",
            "(bold) come from val, and picking a threshold from this table would be picking it on the test split.",
            f"Cells: target-instance accuracy / abstention accuracy. The goal is {pct(GOAL)} on both.", ""]
    sweeps = {name: checkpoint_results(results, name) for name in SHIPPED.values()}
    out += ["| threshold | " + " | ".join(sweeps) + " |", "|---|" + "---|" * len(sweeps)]
    rows = {name: {round(r["threshold"], 2): r for r in s["sweep"]["sweep"]} for name, s in sweeps.items()}
    for t in [round(0.06 + 0.02 * i, 2) for i in range(13)]:
        cells = []
        for name, s in sweeps.items():
            r = rows[name][t]
            cell = f"{p2(r['target_accuracy'])} / {p2(r['abstention_accuracy'])}"
            cells.append(f"**{cell}**" if abs(t - s["calibration"]["abstain_threshold"]) < 1e-9 else cell)
        out.append(f"| {t:.2f} | " + " | ".join(cells) + " |")
    out.append("")
    for name, s in sweeps.items():
        best = best_at_floor(s["sweep"]["sweep"])
        out.append(f"- `{name}`: with abstention >= {pct(GOAL)}, the best target accuracy is "
                   + (f"{pct(best['target_accuracy'])} (threshold {best['threshold']:.2f}, abstention "
                      f"{pct(best['abstention_accuracy'])}): the {pct(GOAL)} / {pct(GOAL)} goal is "
                      + ("met." if best["target_accuracy"] >= GOAL else "not met.") if best else "not reachable."))
    base = cn / "baselines"
    def stored(row: str) -> dict:
        return {s: _json(base / row / f"eval_test_{s}.json") for s in ("seen", "unseen")}

    shipped = checkpoint_results(results, FULL_VIEW)
    comp = [("compassnet_small (ICI + BCR + the project's intent matching; full views)", shipped),
            ("ICI + BCR (the paper's model, no intent matching)", stored("ici_bcr")),
            ("global-fusion baseline (PointRefer-style)", stored("global_baseline"))]
    out += ["", "## Same budget, full views: the model against the paper's model and the baseline", "",
            f"{_budget([results / 'compassnet' / FULL_VIEW, base / 'ici_bcr', base / 'global_baseline'])} "
            "for every row (the procedural recipe, docs/compassnet.md, full views; `compassnet_small` is not",
            "shipped); the two comparison rows are stored under",
            "`baselines/` with the config that trained them.", "",
            "| model | seen aIoU | seen target acc. | unseen aIoU | unseen AUC | unseen target acc. "
            "| unseen abstention |",
            "|---|---|---|---|---|---|---|"]
    for label, r in comp:
        s, u = r["seen"], r["unseen"]
        out.append(f"| {label} | {p2(s['aiou'])} | {p2(s['target_instance_accuracy'])} | {p2(u['aiou'])} | "
                   f"{p2(u['auc'])} | {p2(u['target_instance_accuracy'])} | {p2(u['abstention_accuracy'])} |")
    figs = figures(results)
    out += ["", f"On test_unseen this model's aIoU is {figs['aiou.full_view_vs_baseline']} the baseline's; the "
            f"paper's model alone (ICI + BCR) reaches {figs['aiou.ici_bcr_vs_baseline']} of it at this budget.", ""]
    abl = cn / "ablations"
    paper = _json(cn / "paper_reference.json")
    rows = sorted(d for d in abl.iterdir() if d.is_dir())
    n = {_json(d / "eval_test_unseen.json")["n_positive"] + _json(d / "eval_test_unseen.json")["n_negative"]
         for d in rows}
    out += [f"## Ablations ({_budget(rows)} per row, {', '.join(map(str, sorted(n)))} samples per test split)",
            "", "A budget far below the paper's; the paper's column is its own dataset's, for orientation only.", "",
            "| row | seen aIoU | unseen aIoU | unseen AUC | unseen SIM | unseen target acc. | unseen abstention "
            "| paper seen aIoU |", "|---|---|---|---|---|---|---|---|"]
    for row, label in ABLATIONS.items():
        if not (abl / row).is_dir():
            continue
        s, u = _json(abl / row / "eval_test_seen.json"), _json(abl / row / "eval_test_unseen.json")
        ref = paper["ablation_seen_aiou"].get(row)
        out.append(f"| {label} | {p2(s['aiou'])} | {p2(u['aiou'])} | {p2(u['auc'])} | {u['sim']:.3f} | "
                   f"{p2(u['target_instance_accuracy'])} | {p2(u['abstention_accuracy'])} | "
                   f"{'-' if ref is None else f'{ref:.2f}'} |")
    lat = _result(cn / "latency.json")
    out += ["", "## Inference latency and parameters", "",
            f"`benchmarks/bench_compassnet.py --threads {lat['threads']}` through CompassPredictor.predict, "
            f"{lat['reps']} calls per cell, {lat['cpus_visible']} visible CPUs, 1-min load average "
            f"{lat['load_average_1min']:.1f} -> {lat['load_average_1min_after']:.1f}.", "",
            "| scene | p50 ms (cached intent) | p95 ms | p50 ms (new intent: the text encoder runs) | p95 ms |",
            "|---|---|---|---|---|"]
    for scene, cell in lat["latency_ms"].items():
        c, n = cell["with_bcr/cached_intent"], cell["with_bcr/new_intent"]
        out.append(f"| {scene} | {c['p50']:.1f} | {c['p95']:.1f} | {n['p50']:.1f} | {n['p95']:.1f} |")
    params = lat["parameters_with_bcr"]
    out += ["", "| parameters | count |", "|---|---|"]
    out += [f"| {k} | {v:,} |" for k, v in params.items()]
    out += ["", "BCR's heads (training_only_heads) run only in training; inference never runs them.", "",
            "## Perception: the geometric segmenter on rendered cluttered frames", "",
            "`benchmarks/bench_segmentation.py --clutter` (docs/perception.md has the frames, metrics and command): "
            "the frozen evaluation seeds, 4-8 touching objects each at 1280x720 with stereo-like depth noise; "
            "parameters were chosen on other seeds.", "",
            segmentation_clutter(results), "Separated objects (compass-render-scene, 640x480): "
            + segmentation_scenes(results),
            "## The paper's numbers (its own dataset: for reference, not comparable)", "",
            "| method | " + " | ".join(paper["columns"]) + " |", "|---|" + "---|" * len(paper["columns"])]
    out += ["| " + " | ".join([m, *map(str, v)]) + " |" for m, v in paper["main"].items()]
    return "\n".join(out) + "\n"


def render(text: str, figs: dict[str, str], blks: dict[str, str], where: str = "") -> str:
    """`text` with every figure and block marker filled from `figs` / `blks`; unknown names raise KeyError."""
    def fig(m: re.Match) -> str:
        if m.group(1) not in figs:
            raise KeyError(f"{where}: unknown figure {m.group(1)!r}")
        return f"<!--fig:{m.group(1)}-->{figs[m.group(1)]}<!--/fig-->"

    def block(m: re.Match) -> str:
        if m.group(1) not in blks:
            raise KeyError(f"{where}: unknown block {m.group(1)!r}")
        return f"<!--block:{m.group(1)}-->\n{blks[m.group(1)]}<!--/block-->"

    return BLOCK.sub(block, FIG.sub(fig, text))


def documents(repo: Path = REPO) -> list[Path]:
    """The Markdown files whose figures are rendered (BENCHMARKS.md is written whole)."""
    return [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]


def rendered(results: Path = RESULTS, repo: Path = REPO) -> dict[Path, str]:
    """What every rendered file should hold, by path."""
    figs, blks = figures(results), blocks(results)
    out = {repo / "BENCHMARKS.md": benchmarks_md(results)}
    for path in documents(repo):
        out[path] = render(path.read_text(), figs, blks, str(path.relative_to(repo)))
    return out


def check(results: Path = RESULTS, repo: Path = REPO) -> list[str]:
    """The rendered files whose text differs from what the stored results give (empty: all agree)."""
    return [str(p.relative_to(repo)) for p, text in rendered(results, repo).items()
            if not p.is_file() or p.read_text() != text]


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                epilog="Run from anywhere; paths are the repository's.")
    p.add_argument("--check", action="store_true", help="write nothing; list the files that differ and exit 1")
    p.add_argument("--results", default=str(RESULTS), help="results folder (default benchmarks/results)")
    args = p.parse_args(argv)
    results = Path(args.results)
    if args.check:
        bad = check(results)
        for name in bad:
            print(f"render_docs: {name} differs from the stored results (run benchmarks/render_docs.py)")
        return 1 if bad else 0
    for path, text in rendered(results).items():
        if path.read_text() != text if path.is_file() else True:
            path.write_text(text)
            print(f"wrote {path.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
