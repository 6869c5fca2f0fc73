"""docs/results.md and the README's headline table, rendered from the benchmarks' committed JSON.

The JSON files in ``benchmarks/results/`` are what the benchmark scripts wrote with ``--json FILE``
(the figures, the command line, the seeds, the machine and the code's commit); nothing here is typed
by hand. ``--check`` renders into memory and fails, naming the file, where docs/results.md or the
README's table (between its ``results`` markers) differs from what the JSON gives: a figure changed
in a JSON file, or edited in the docs, is caught by the test suite.

    python benchmarks/policy_seeds.py --recipe "" --json benchmarks/results/kitchen-9301.json
    python benchmarks/render_results.py [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
BEGIN, END = "<!-- results:begin (benchmarks/render_results.py) -->", "<!-- results:end -->"
RECIPE_ROW, BASELINE_ROW = "vis2plan-astar", "direct"
WORLD_NAMES = {"kitchen": "Kitchen", "libero": "LIBERO"}


def load(folder: Path) -> list[dict]:
    """Every result file of ``folder``, in name order, each with its ``file`` name; SystemExit with
    one line for a file that is not a benchmark's JSON."""
    out = []
    for path in sorted(folder.glob("*.json")):
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as e:
            raise SystemExit(f"{path}: not JSON ({e})") from None
        if isinstance(data, dict) and "benchmark" not in data and "pairs" in data:
            data["benchmark"] = "policy_ab"  # written before the benchmarks named themselves
        if not isinstance(data, dict) or data.get("benchmark") not in RENDER:
            raise SystemExit(f"{path}: not a result this script renders (benchmark: {sorted(RENDER)})")
        out.append({**data, "file": path.name})
    return out


def _mean(values) -> float:
    values = [v for v in values if v == v]
    return sum(values) / len(values) if values else float("nan")


def _sd(values) -> float:
    m = _mean(values)
    return (sum((v - m) ** 2 for v in values) / (len(values) - 1)) ** 0.5 if len(values) > 1 else float("nan")


def _command(r: dict) -> str:
    cmd = list(r["command"])
    if cmd and Path(cmd[0]).name.startswith("python"):
        cmd[0] = "python"
    return " ".join(a if a and " " not in a and '"' not in a else json.dumps(a) for a in cmd)


def _made(r: dict) -> str:
    m = r.get("machine", {})
    when = f"{r['date']}, " if r.get("date") else ""
    return (f"`{_command(r)}` (commit `{str(r.get('commit', '?'))[:12]}`, {when}"
            f"{m.get('cpus', '?')} cores{', ' + m['processor'] if m.get('processor') else ''})")


def _title(r: dict) -> str:
    recipe = r.get("recipe")
    recipe = "the run's own recipe" if recipe is None else (f"`{recipe}`" if recipe else "the default recipe")
    given = ", final goal images only" if r.get("goals") == "final" else ""
    return f"Kitchen, play seed {r.get('play_seed', '?')} ({r.get('episodes', '?')} episodes), {recipe}{given}"


def seeds_section(r: dict) -> str:
    """A policy_seeds.py result: Vis2Plan-A*'s success per task and training seed, the horizons'
    means beside the targets, the direct row."""
    seeds = [str(s) for s in r["seeds"]]
    rows = r["rows"]
    main = rows[RECIPE_ROW]
    lines = [f"## {_title(r)}", "",
             f"Vis2Plan-A* with the learned policy, {r['trials']} trials per task, the same trials for every seed.",
             "", "| task | " + " | ".join(f"seed {s}" for s in seeds) + " | mean |",
             "|---|" + "---:|" * (len(seeds) + 1)]
    for task in r["tasks"]:
        vals = [main[s]["per_task"][task] for s in seeds]
        lines.append(f"| {task} | " + " | ".join(f"{v:.2f}" for v in vals) + f" | {_mean(vals):.2f} |")
    for h, (target, each) in r["targets"].items():
        vals = [main[s][h] for s in seeds]
        lines.append(f"| **{h} average** | " + " | ".join(f"{v:.2f}" for v in vals) + f" | **{_mean(vals):.3f}** |")
    for row in [k for k in rows if k != RECIPE_ROW]:  # direct first, then the graph baselines
        for h in r["targets"]:
            vals = [rows[row][s][h] for s in seeds]
            lines.append(f"| {h} average, `{row}` | " + " | ".join(f"{v:.2f}" for v in vals)
                         + f" | {_mean(vals):.3f} |")
    lines.append("")
    for h, (target, each) in r["targets"].items():
        vals = [main[s][h] for s in seeds]
        met = _mean(vals) >= target and (each is None or min(vals) >= each)
        lines.append(f"- {h}: mean {_mean(vals):.3f}, sd over seeds {_sd(vals):.3f}; target mean >= {target:.2f}"
                     + (f", every seed >= {each:.2f}" if each is not None else "") + f": {'met' if met else 'not met'}")
        for row in [k for k in rows if k != RECIPE_ROW]:
            d = [main[s][h] - rows[row][s][h] for s in seeds]
            if len(d) < 2:
                continue
            margin = (r.get("margin") or {}).get(h) if row == BASELINE_ROW else None
            line = f"  - Vis2Plan-A* - `{row}`: {_mean(d):+.3f} (standard error {_sd(d) / len(d) ** 0.5:.3f})"
            if margin is not None:
                ok = _mean(d) >= margin and _mean(d) > _sd(d) / len(d) ** 0.5
                line += f"; target >= {margin:.2f}, above its standard error: {'met' if ok else 'not met'}"
            lines.append(line)
    lines += ["", f"Made by {_made(r)}.", ""]
    return "\n".join(lines)


def ab_section(r: dict) -> str:
    """A policy_ab.py result: every pair's figures, the paired differences and their standard errors."""
    a, b = " ".join(r["a"]) or "(the default recipe)", " ".join(r["b"]) or "(the default recipe)"
    lines = [f"## A/B: `{b}` against `{a}`", "",
             f"Vis2Plan-A*, {r['trials']} trials per task, the same trials for both recipes.", "",
             "| play | seed | short A | short B | long A | long B | long B - A |", "|---:|---:|---:|---:|---:|---:|---:|"]
    for p in r["pairs"]:
        lines.append(f"| {p['play_seed']} | {p['seed']} | {p['A']['short']:.2f} | {p['B']['short']:.2f} | "
                     f"{p['A']['long']:.2f} | {p['B']['long']:.2f} | {p['B']['long'] - p['A']['long']:+.2f} |")
    lines.append("")
    for scope, h in r["summary"].items():
        parts = [f"{k} B - A {v['diff']:+.3f} (se {v['se']:.3f})" for k, v in h.items()]
        lines.append(f"- {scope}: " + "; ".join(parts))
    lines += ["", f"Made by {_made(r)}." + (f" {r['note'][0].upper()}{r['note'][1:]}." if r.get("note") else ""), ""]
    return "\n".join(lines)


def success_section(r: dict) -> str:
    """A success.py result: every row's success per task (the mean over its policy seeds), the
    horizons' averages with each seed's, beside the paper's Table 1 where the world has it."""
    world = "LIBERO" if r.get("world") == "libero" else str(r.get("world", "?")).capitalize()
    seeds = [s for s in r["policy_seeds"]]
    who = (f"policy seeds {', '.join(map(str, seeds))}" if seeds != [None] else "the run's own policy")
    lines = []
    for goals, table in r["tables"].items():
        given = "final goal images only" if goals == "final" else "the stages' goal images in order"
        lines += [f"## {world}, play seed {r.get('play_seed', '?')} ({r.get('episodes', '?')} episodes), "
                  f"{_recipe_name(r.get('recipe', ''))}: the success table, {given}", "",
                  f"{r['trials']} trials per task (trial seed {r.get('trial_seed', 0)}), {who}; each cell the mean "
                  "over the policy seeds, each seed's average in brackets; `vis2plan-oracle` is the privileged "
                  "scripted controller following Vis2Plan-A*'s plans"
                  + ("; *paper*: the paper's Table 1 (LIBERO, mean over 5 seeds)." if r.get("paper") else "."), ""]
        rows, paper = r["rows"], r.get("paper") or {}
        lines += ["| task | " + " | ".join(f"`{n}`" for n in rows) + "".join(f" | *paper {p}*" for p in paper) + " |",
                  "|---|" + "---:|" * (len(rows) + len(paper))]

        def rate(n, s, task, key="success_rate"):
            return table[n][str(s)][task][key]

        for t in r["tasks"]:
            cells = [f"{_mean([rate(n, s, t['name']) for s in seeds]):.2f}" for n in rows]
            cells += [f"{p[t['name']]:.2f}" if t["name"] in p else "" for p in paper.values()]
            lines.append(f"| {t['name']} | " + " | ".join(cells) + " |")
        for h in ("short", "long"):
            names = [t["name"] for t in r["tasks"] if t["horizon"] == h]
            if not names:
                continue
            cells = []
            for n in rows:
                per_seed = [_mean([rate(n, s, task) for task in names]) for s in seeds if str(s) in table[n]]
                cells.append(f"**{_mean(per_seed):.3f}**" + (f" ({' / '.join(f'{v:.2f}' for v in per_seed)})"
                                                             if len(per_seed) > 1 else ""))
            for p in paper.values():
                vals = [p[x] for x in names if x in p]
                cells.append(f"{p[h]:.3f}" if h in p else f"{_mean(vals):.3f}" if len(vals) == len(names) else "")
            lines.append(f"| **{h} average** | " + " | ".join(cells) + " |")
        long = [t["name"] for t in r["tasks"] if t["horizon"] == "long"]
        if long:
            cells = [f"{_mean([rate(n, s, x, 'subgoal_rate') for s in seeds if str(s) in table[n] for x in long]):.2f}"
                     for n in rows]
            lines.append("| stages reached, long tasks | " + " | ".join(cells + [""] * len(paper)) + " |")
        lines += ["", f"Made by {_made(r)}.", ""]
    return "\n".join(lines)


def _recipe_name(recipe: str) -> str:
    return f"`{recipe}`" if recipe else "default recipe"


def skills_groups(results: list[dict]) -> dict:
    """The policy_skills results by (world, play seed, episodes), then by recipe: seed -> result."""
    groups: dict = {}
    for r in results:
        if r["benchmark"] == "policy_skills":
            key = (r.get("world", "?"), r.get("play_seed"), r.get("episodes"))
            runs = groups.setdefault(key, {}).setdefault(r.get("recipe", ""), {})
            seed = r.get("policy_seed")
            if seed in runs:  # one would hide the other: a recipe the JSON does not tell apart
                raise SystemExit(f"{r.get('file')} and {runs[seed].get('file')}: two sub-skill tables of recipe "
                                 f"{_recipe_name(r.get('recipe', ''))}, training seed {seed}")
            runs[seed] = r
    return groups


def _skill_rows(by_recipe: dict, each: bool) -> list[str]:
    """A table row per sub-skill: the scripted skill's rate, and each recipe's mean over its seeds
    (``each``: every seed's figure beside it)."""
    recipes = list(by_recipe)
    first = next(iter(next(iter(by_recipe.values())).values()))
    skills = list(first["table"]["skills"])
    every = set().union(*(set(runs) for runs in by_recipe.values()))

    def head(k) -> str:  # a recipe measured on fewer seeds than the others says on which
        seeds = sorted(by_recipe[k], key=lambda s: (s is None, s))
        short = set(by_recipe[k]) != every
        return f"learned, {_recipe_name(k)}" + (f" (seed{'s' * (len(seeds) > 1)} {', '.join(map(str, seeds))} only)"
                                                if short else "")
    out = ["| sub-skill | scripted | " + " | ".join(head(k) for k in recipes) + " |",
           "|---|---:|" + "---:|" * len(recipes)]

    def cell(runs: dict, get) -> str:
        vals = [get(runs[s]) for s in sorted(runs, key=lambda s: (s is None, s))]
        text = f"{_mean(vals):.2f}"
        return text + (f" ({' / '.join(f'{v:.2f}' for v in vals)})" if each and len(vals) > 1 else "")

    for name in skills + ["mean"]:
        if name == "mean":
            scripted = first["table"]["mean"]["scripted"]
            cells = [cell(runs, lambda r: r["table"]["mean"]["learned"]) for runs in by_recipe.values()]
            out.append(f"| **mean** | {scripted:.2f} | " + " | ".join(f"**{c}**" for c in cells) + " |")
        else:
            scripted = first["table"]["skills"][name]["scripted"]
            cells = [cell(runs, lambda r, n=name: r["table"]["skills"][n]["learned"]) for runs in by_recipe.values()]
            out.append(f"| {name} | {scripted:.2f} | " + " | ".join(cells) + " |")
    return out


def skills_section(key: tuple, by_recipe: dict) -> str:
    """The learned policy sub-skill by sub-skill (policy_skills.py), every recipe measured on the same
    play's contexts, each training seed shown; the paired difference of each recipe from the first."""
    world, play, episodes = key
    first = next(iter(next(iter(by_recipe.values())).values()))
    n = first["settings"].get("contexts")
    lines = [f"## {world.capitalize() if world != 'libero' else 'LIBERO'}, play seed {play} ({episodes} episodes): "
             "the learned policy sub-skill by sub-skill", "",
             f"Success from {n} contexts of the play per sub-skill (the same contexts for every policy), given the "
             "play's frame after the sub-skill as the goal image; the scripted skill from the same contexts beside. "
             "Each cell: the mean over training seeds (each seed's figure in brackets).", ""]
    lines += _skill_rows(by_recipe, each=True)
    lines.append("")
    recipes = list(by_recipe)
    for i, a in enumerate(recipes):  # every later recipe against every earlier one, seed by seed
        for k in recipes[i + 1:]:
            seeds = [s for s in by_recipe[k] if s in by_recipe[a]]
            d = [by_recipe[k][s]["table"]["mean"]["learned"] - by_recipe[a][s]["table"]["mean"]["learned"]
                 for s in seeds]
            if len(d) > 1:
                lines.append(f"- {_recipe_name(k)} - {_recipe_name(a)}, mean over sub-skills: {_mean(d):+.3f} "
                             f"(standard error {_sd(d) / len(d) ** 0.5:.3f}, seeds {', '.join(map(str, seeds))})")
            elif len(d) == 1 and a == "":  # a recipe tried on one seed, against the default's same seed
                lines.append(f"- {_recipe_name(k)} - {_recipe_name(a)}, mean over sub-skills: {_mean(d):+.3f} "
                             f"(seed {seeds[0]} only: no standard error)")
    made = sorted({_made(r) for runs in by_recipe.values() for r in runs.values()})
    lines += ([""] if lines[-1] else []) + [f"Made by {m}." for m in made] + [""]
    return "\n".join(lines)


def skills_headline(results: list[dict]) -> str:
    """The README's sub-skill table(s), before and after: the first recipe measured and the default
    recipe, the means over seeds only (results.md shows every recipe tried and each seed)."""
    out = []
    for (world, play, episodes), by_recipe in skills_groups(results).items():
        seeds = sorted({s for runs in by_recipe.values() for s in runs if s is not None})
        # measured on every seed (results.md shows the others, tried on fewer)
        by_recipe = {k: v for k, v in by_recipe.items() if sorted(s for s in v if s is not None) == seeds}
        first = next(iter(by_recipe), None)
        by_recipe = {k: v for k, v in by_recipe.items() if k in (first, "")}
        out += [f"*{'LIBERO' if world == 'libero' else world}, play seed {play} ({episodes} episodes), mean over "
                f"training seeds {', '.join(map(str, seeds))} (each seed, and every recipe tried: "
                "[results](docs/results.md)):*", ""]
        out += _skill_rows(by_recipe, each=False) + [""]
    return "\n".join(out).rstrip("\n")


def replay_section(r: dict) -> str:
    """A replay_ceiling.py result: per sub-skill, the share of contexts the play's own motion
    completes under each execution scheme."""
    t = r["table"]
    schemes = list(t["mean"])
    cfg = r.get("settings", {})
    out = [f"## {WORLD_NAMES.get(r.get('world'), r.get('world', '?'))}: the play's own motion replayed, by execution scheme", "",
           f"From {_made(r)}; {len(r.get('contexts', []))} contexts of the play, chunks of "
           f"{cfg.get('execute', '?')} actions, position gain {r.get('position_gain', '?')}, carry at most "
           f"{cfg.get('carry', '?')} m. No network: the ceiling of each way of acting (see the script's docstring).", "",
           "| sub-skill | " + " | ".join(f"`{s}`" for s in schemes) + " |",
           "|---|" + "---:|" * len(schemes)]
    for name, row in list(t["skills"].items()) + [("**mean**", t["mean"])]:
        out.append(f"| {name} | " + " | ".join(f"{row[s]:.2f}" for s in schemes) + " |")
    return "\n".join(out) + "\n"


def goal_use_section(results: list[dict]) -> str:
    """policy_goal_use.py results of one world, play and recipe (one per training seed): the held-out
    error with the policy's own goal, another sample's and the observation as goal."""
    first = results[0]
    seeds = [r.get("policy_seed") for r in results]
    kinds = list(first["goals"])
    dims = list(first["goals"][kinds[0]]["per_dim"])
    out = [f"## {WORLD_NAMES.get(first.get('world'), first.get('world', '?'))}, play seed {first.get('play_seed', '?')}: "
           f"what the policy's goal tells it ({_recipe_name(first.get('recipe', ''))})", "",
           f"Held-out error of the executed actions (normalized units), {first['samples']} frames of the held-out "
           "episodes per training seed, each with its episode's next keyframe as goal; then the same frames with "
           "another frame's goal, and with the observation as its own goal. Per dimension: the mean over seeds.", "",
           "| goal | " + " | ".join(f"seed {s}" for s in seeds) + " | mean | " + " | ".join(dims) + " |",
           "|---|" + "---:|" * (len(seeds) + 1 + len(dims))]
    for k in kinds:
        maes = [r["goals"][k]["mae"] for r in results]
        per = [_mean([r["goals"][k]["per_dim"][d] for r in results]) for d in dims]
        out.append(f"| {k} | " + " | ".join(f"{m:.4f}" for m in maes) + f" | {_mean(maes):.4f} | "
                   + " | ".join(f"{v:.3f}" for v in per) + " |")
    out += ["", "Made by " + "; ".join(_made(r) for r in results) + "."]
    return "\n".join(out) + "\n"


def goal_use_groups(results: list[dict]) -> list[list[dict]]:
    """The policy_goal_use results by (world, play seed, recipe), each group in training-seed order."""
    groups: dict = {}
    for r in results:
        if r["benchmark"] == "policy_goal_use":
            groups.setdefault((r.get("world"), r.get("play_seed"), r.get("recipe", "")), []).append(r)
    return [sorted(g, key=lambda r: (r.get("policy_seed") is None, r.get("policy_seed"))) for g in groups.values()]


def _fumbled(r: dict) -> str:
    return f", the operator fumbling {r['fumbles']:g} of its sub-skills" if r.get("fumbles") else ""


def _symbols_rows(r: dict) -> list[str]:
    """Per method of a symbolize_quality result: the sets meeting every target, the worst figures."""
    objects, rows = r["objects"], r["rows"]
    total = len(next(iter(rows.values())))
    out = ["| method | sets meeting every target | " + " | ".join(f"worst ARI {o}" for o in objects)
           + " | worst F1 | nodes exact |", "|---|---:|" + "---:|" * (len(objects) + 2)]
    for name, rs in rows.items():
        out.append(f"| {name} | {sum(x['meets'] for x in rs)}/{total} | "
                   + " | ".join(f"{min(x['ari'][o] for x in rs):.3f}" for o in objects)
                   + f" | {min(x['f1'] for x in rs):.3f} | {sum(x['nodes'] == x['gt_combos'] for x in rs)}/{total} |")
    return out


def symbols_headline(results: list[dict]) -> str:
    """The README's symbol tables: each symbolize_quality result's methods, worst figures over its sets."""
    out = []
    for r in results:
        if r["benchmark"] != "symbolize_quality":
            continue
        n = len(next(iter(r["rows"].values())))
        out += [f"*{WORLD_NAMES.get(r.get('world'), r.get('world', '?'))}, {n} play sets of "
                f"{', '.join(map(str, r['sizes']))} episodes, seeds {', '.join(map(str, r['seeds']))}{_fumbled(r)} "
                f"(`{_command(r)}`; each set: [results](docs/results.md)):*", ""] + _symbols_rows(r) + [""]
    return "\n".join(out).rstrip("\n")


def symbols_section(r: dict) -> str:
    """A symbolize_quality.py result: per method, how many play sets met every target and the worst
    figures; then the first method's figures set by set."""
    objects, rows = r["objects"], r["rows"]
    total = len(next(iter(rows.values())))
    out = [f"## {WORLD_NAMES.get(r.get('world'), r.get('world', '?'))}: symbols against the ground truth, "
           f"{total} play sets{_fumbled(r)}", "",
           f"From {_made(r)}: play seeds {', '.join(map(str, r['seeds']))}, {', '.join(map(str, r['sizes']))} "
           "episodes each. Targets on every set: ARI >= 0.95 per object, keyframe F1 >= 0.9, nodes = the "
           "ground truth's state combinations at rest.", "",
           ] + _symbols_rows(r)
    first = next(iter(rows))
    out += ["", f"Set by set, {first}:", "", "| episodes | seed | " + " | ".join(f"ARI {o}" for o in objects)
            + " | kf F1 | nodes / truth |", "|---:|---:|" + "---:|" * (len(objects) + 2)]
    for x in rows[first]:
        out.append(f"| {x['episodes']} | {x['seed']} | " + " | ".join(f"{x['ari'][o]:.3f}" for o in objects)
                   + f" | {x['f1']:.3f} | {x['nodes']} / {x['gt_combos']} |")
    return "\n".join(out) + "\n"


def _track_rows(r: dict) -> list[str]:
    """Per play seed of a track_quality result: the simulator's masks, then each row's tracked masks."""
    objects = r["objects"]
    out = ["| play seed | masks from | frames/s | " + " | ".join(f"IoU at rest {o}" for o in objects) + " | "
           + " | ".join(f"ARI {o}" for o in objects) + " | kf F1 | nodes | every target |",
           "|---:|---|---:|" + "---:|" * (2 * len(objects) + 2) + "---|"]
    for seed, x in r["seeds"].items():
        sim = x["simulator"]
        out.append(f"| {seed} | the simulator | |" + " |" * len(objects) + " "
                   + " | ".join(f"{sim['ari'][o]:.3f}" for o in objects) + f" | {sim['f1']:.3f} | {sim['nodes']} | |")
        for name, row in x["rows"].items():
            t = row["symbols"]
            out.append(f"| {seed} | {r['rows'][name]} | {row['fps']:.0f} | "
                       + " | ".join(f"{row['iou'][o]['rest']:.3f}" for o in objects) + " | "
                       + " | ".join(f"{t['ari'][o]:.3f}" for o in objects)
                       + f" | {t['f1']:.3f} | {t['nodes']} | {'yes' if row['meets'] else 'no'} |")
    return out


def _track_title(r: dict) -> str:
    return (f"{WORLD_NAMES.get(r.get('world'), r.get('world', '?'))}: masks tracked from RGB, {r['episodes']} episodes "
            f"of play seeds {', '.join(r['seeds'])}")


def track_section(r: dict) -> str:
    """A track_quality.py result: per play seed, the symbols from the simulator's masks and, per row
    (marks only, the robot's model), the tracked masks' IoU at rest, symbols and speed."""
    return "\n".join([f"## {_track_title(r)}", "", f"From {_made(r)}, {r['workers']} workers. Targets: IoU at rest "
                      ">= 0.8 per object; ARI within 0.03 per object and keyframe F1 within 0.05 of the symbols from "
                      "the simulator's masks, the same node count; >= 150 frames/s.", ""] + _track_rows(r)) + "\n"


def track_headline(results: list[dict]) -> str:
    """docs/tracking.md's tables: every track_quality result."""
    out = []
    for r in results:
        if r["benchmark"] == "track_quality":
            out += [f"*{_track_title(r)} (`{_command(r)}`):*", ""] + _track_rows(r) + [""]
    return "\n".join(out).rstrip("\n")


RENDER = {"policy_seeds": seeds_section, "policy_ab": ab_section, "policy_skills": None, "success": success_section,
          "replay_ceiling": replay_section, "policy_goal_use": None, "symbolize_quality": symbols_section,
          "track_quality": track_section}
SKILLS_BEGIN, SKILLS_END = "<!-- skills:begin (benchmarks/render_results.py) -->", "<!-- skills:end -->"
SYMBOLS_BEGIN, SYMBOLS_END = "<!-- symbols:begin (benchmarks/render_results.py) -->", "<!-- symbols:end -->"
TRACK_BEGIN, TRACK_END = "<!-- track:begin (benchmarks/render_results.py) -->", "<!-- track:end -->"


def results_page(results: list[dict]) -> str:
    head = ["# Results", "", "[Back to the README](../README.md) · [Benchmarks](benchmarks.md) · "
            "[Experiments](experiments.md)", "",
            "Rendered by `benchmarks/render_results.py` from the JSON the benchmarks wrote "
            "(`benchmarks/results/`); do not edit by hand.", ""]
    sections = [RENDER[r["benchmark"]](r) for r in results if RENDER[r["benchmark"]] is not None]
    sections += [goal_use_section(g) for g in goal_use_groups(results)]
    sections += [skills_section(k, v) for k, v in skills_groups(results).items()]
    return "\n".join(head) + "\n" + "\n".join(sections)


#: the README's columns beside Vis2Plan-A*: the rows a policy_seeds result may hold, by name
OTHER_ROWS = {BASELINE_ROW: "`direct`", "gsr": "GSR", "uvd": "UVD-graph"}
PROTOCOLS = {"stages": "stage by stage", "final": "final goal only"}


def headline(results: list[dict]) -> str:
    """The README's table: a line per play seed and protocol (goals given stage by stage, or by the
    final goal image only) of its policy_seeds result, the horizon means over its training seeds,
    Vis2Plan-A*'s and every other row's it ran."""
    others = [k for k in OTHER_ROWS if any(k in r["rows"] for r in results if r["benchmark"] == "policy_seeds")]
    rows = ["| play | goals given | short | long | " + " | ".join(f"long, {OTHER_ROWS[k]}" for k in others)
            + " | seeds |", "|---|---|---:|---:|" + "---:|" * len(others) + "---|"]
    by_play: dict = {}
    for r in results:
        if r["benchmark"] == "policy_seeds":
            by_play.setdefault((r.get("play_seed"), r.get("episodes")), {})[r.get("goals", "stages")] = r

    def mean(r, row, h):
        if row not in r["rows"]:
            return ""
        return f"{_mean([r['rows'][row][str(s)][h] for s in r['seeds']]):.3f}"

    for (play, episodes), by_goals in by_play.items():
        for goals in [g for g in PROTOCOLS if g in by_goals]:
            r = by_goals[goals]
            where = f"seed {play if play is not None else '?'}, {episodes or '?'} episodes"
            rows.append(f"| {where} | {PROTOCOLS[goals]} | {mean(r, RECIPE_ROW, 'short')} | "
                        f"{mean(r, RECIPE_ROW, 'long')} | "
                        + "".join(f"{mean(r, k, 'long')} | " for k in others)
                        + f"{', '.join(str(s) for s in r['seeds'])} ([each](docs/results.md)) |")
    return "\n".join(rows)


def with_headline(readme: str, table: str, begin: str = BEGIN, end: str = END) -> str:
    """The README with ``table`` between its markers ``begin`` and ``end`` (SystemExit where it has none)."""
    if begin not in readme or end not in readme:
        raise SystemExit(f"README.md has no results markers ({begin} ... {end})")
    before, rest = readme.split(begin, 1)
    return before + begin + "\n" + table + "\n" + end + rest.split(end, 1)[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="change nothing; fail where the docs differ from the JSON")
    ap.add_argument("--results", default=str(RESULTS), help="the folder of result JSON (default benchmarks/results)")
    ap.add_argument("--root", default=str(ROOT), help="the repository whose README.md and docs/ to render into")
    args = ap.parse_args(argv)
    root = Path(args.root)
    results = load(Path(args.results))
    page = results_page(results)
    readme_path, page_path, tracking_path = root / "README.md", root / "docs" / "results.md", root / "docs" / "tracking.md"
    readme = with_headline(readme_path.read_text(), headline(results))
    if skills_groups(results):
        readme = with_headline(readme, skills_headline(results), SKILLS_BEGIN, SKILLS_END)
    if SYMBOLS_BEGIN in readme:
        readme = with_headline(readme, symbols_headline(results), SYMBOLS_BEGIN, SYMBOLS_END)
    docs = [(page_path, page), (readme_path, readme)]
    if tracking_path.exists() and TRACK_BEGIN in tracking_path.read_text():
        docs.append((tracking_path, with_headline(tracking_path.read_text(), track_headline(results), TRACK_BEGIN,
                                                  TRACK_END)))
    stale = [p.relative_to(root).as_posix() for p, text in docs if not p.exists() or p.read_text() != text]
    if args.check:
        if stale:
            print(f"out of date with {args.results}: {', '.join(stale)} (python benchmarks/render_results.py)",
                  file=sys.stderr)
            return 1
        return 0
    page_path.parent.mkdir(exist_ok=True)
    for p, text in docs:
        if p.relative_to(root).as_posix() in stale:
            p.write_text(text)
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
