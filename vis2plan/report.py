"""``RUN/report.html``: one self-contained page that shows every step of a run, images beside it.

Sections appear for what the run holds: the dataset, stable states, object-state clusters, the
symbolic graph, the PDDL domain with its operators' evidence, the planner comparison, visual
plans per task, the success table and the timings of every stage.  Images are referenced by
relative paths inside the run directory, so the page opens from disk without a server; a small
script marks the body with how many images loaded (``data-images``, ``data-broken``), which the
tests read from headless Chromium.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path
from urllib.parse import quote

from vis2plan.rundir import (
    COMPARE_PNG,
    DATASET_PREVIEW,
    DOMAIN,
    LOSS_CURVES,
    OPERATORS,
    PROBLEM,
    RunDir,
    RunError,
    atomic_write,
    plan_files,
)

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#23395d;color:#fff;padding:18px 32px}header h1{margin:0;font-size:24px}
header p{margin:6px 0 0;opacity:.85}
nav{padding:8px 32px;background:#e8edf5;font-size:14px}nav a{margin-right:14px;color:#23395d}
section{padding:8px 32px 24px;border-bottom:1px solid #ddd;background:#fff;margin:12px 0}
h2{color:#23395d;font-size:20px}img{max-width:100%;border:1px solid #ccc;margin:6px 0}
table{border-collapse:collapse;font-size:13px;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#eef}pre{background:#f4f4f4;padding:10px;overflow:auto;max-height:420px;font-size:12px}
.note{color:#666;font-size:13px}.notice{background:#fff8e1;border-left:4px solid #e0a800;padding:8px 12px}.ok{color:#1a7f37;font-weight:600}.bad{color:#b42318;font-weight:600}
.grid{display:flex;flex-wrap:wrap;gap:10px}.grid figure{margin:0;max-width:48%}figcaption{font-size:12px;color:#555}
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var broken = imgs.filter(function (i) { return !i.complete || i.naturalWidth === 0; });
  document.body.setAttribute('data-images', imgs.length);
  document.body.setAttribute('data-broken', broken.length);
  broken.forEach(function (i) { i.insertAdjacentHTML('afterend', '<p class="bad">missing: ' + i.getAttribute('src') + '</p>'); });
});
"""


def _img(run: RunDir, rel: str, alt: str) -> str:
    # file names may hold %XX (sim.names.file_part): the URL quotes them again
    return f'<img src="{html.escape(quote(rel))}" alt="{html.escape(alt)}" loading="eager">' if (run.path / rel).exists() else ""


def _table(rows: list[dict], columns: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in columns) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) < 100 else f"{v:.0f}"
    return "" if v is None else str(v)


def _json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _safe(read):
    """What a typed reader gives, or None when the file is damaged: the report shows the rest."""
    try:
        return read()
    except RunError:
        return None


def _libero_table(results: list) -> str:
    """This run's LIBERO success per task (each eval setting a column) beside the paper's Table 1."""
    from sim.libero.tasks import PAPER_TABLE, TASKS, paper_average

    cols = {f"{r.method} ({'oracle' if r.is_oracle else r.policy}, {r.planner})":
            {t["name"]: t["success_rate"] for t in r.tasks} for r in results}
    rows = []
    for task in TASKS.values():
        row = {"task": task.name, "horizon": task.horizon}
        row.update({c: v.get(task.name) for c, v in cols.items()})
        row.update({f"paper {p}": v.get(task.name) for p, v in PAPER_TABLE.items()})
        rows.append(row)
    for h in ("short", "long"):
        row = {"task": f"{h} average", "horizon": h}
        for c, v in cols.items():
            sel = [v[t.name] for t in TASKS.values() if t.horizon == h and t.name in v]
            row[c] = sum(sel) / len(sel) if sel else None
        row.update({f"paper {p}": paper_average(v, h) for p, v in PAPER_TABLE.items()})
        rows.append(row)
    return ("<h3>LIBERO KITCHEN_SCENE9 beside the paper</h3><p>Success rates of this run's evaluations and the "
            "paper's Table 1 (mean over 5 seeds; GSR and UVD-graph report long tasks as an average only).</p>"
            + _table(rows, ["task", "horizon", *cols, *(f"paper {p}" for p in PAPER_TABLE)]))


#: the report's words for the privileged controller, wherever its figures are shown
ORACLE_LABEL = "oracle (PRIVILEGED: a scripted controller that reads the simulator's states; diagnosis only)"


def _demo_notice(demo: dict) -> str:
    """What the demo's settings can and cannot show, above its success figures."""
    trials = demo.get("trials", "?")
    settings = (f"{demo.get('episodes', '?')} play episodes; C {demo.get('predictor_steps', '?')}, R "
                f"{demo.get('reach_steps', '?')} and the policy {demo.get('policy_steps', '?')} training steps "
                f"({demo.get('policy_ensemble', 1)} network(s)"
                + (f", on an encoder of {demo['policy_encoder_steps']} steps" if "policy_encoder_steps" in demo else "")
                + f"); {trials} trial(s) per task")
    if demo.get("name") == "quick":
        body = ("<b>Quick demo settings</b> (<code>vis2plan demo --quick</code>): " + html.escape(settings) + ". "
                "They show that every stage runs and what it writes, in minutes. They cannot show how well the method "
                "succeeds: a policy trained this briefly on this little play is not expected to reach its goals, so "
                "learned success rates near 0 here say nothing about the method, and with one trial per task every "
                "figure is 0 or 1. The oracle row beside it follows the same visual plans with a privileged scripted "
                "controller: where it succeeds, the symbols, planner and subgoal images work and the failures are the "
                "small policy's. For figures that measure the method, run <code>make demo</code> (a larger recipe) or "
                "the benchmarks (<code>benchmarks/policy_seeds.py</code>: the full recipe, 20 trials per task, over "
                "training seeds; docs/benchmarks.md and docs/results.md give their figures).")
    else:
        from grounding.config import PolicyConfig

        recipe = PolicyConfig()
        body = ("<b>Demo settings</b>: " + html.escape(settings) + ". A smaller recipe than the benchmarks' (120 "
                f"play episodes, an encoder of {recipe.encoder_steps} steps under an ensemble of {recipe.ensemble} "
                f"heads of {recipe.steps} steps on {recipe.feature_views} cached views, 20 trials per "
                f"task over three training seeds): with {html.escape(str(trials))} trial(s) per task each figure moves in steps of "
                f"1/{html.escape(str(trials))}, and one training seed is not the recipe's mean. The oracle row "
                "(privileged) shows the planning side on its own.")
    return f'<p class="notice">{body}</p>'


#: what each way of giving a task's goal measures (the report and ``vis2plan eval --help`` say it)
PROTOCOLS = {"stages": "its stages' goal images in order, so every stage is about one symbolic step and "
                       "the planner has little to decide",
             "final": "its final goal image only, so the method must find the stages and their order: what "
                      "symbolic planning buys"}


def _given(r) -> str:
    return "" if getattr(r, "goals", "stages") == "stages" else ", final goal image only"


def _protocols(read: list) -> str:
    """Each method's success per task with the goal given both ways, where both were evaluated."""
    out = ""
    for key in dict.fromkeys((r.method, r.planner, r.is_oracle) for r in read):
        same = {r.goals: r for r in read if (r.method, r.planner, r.is_oracle) == key}
        if not ("stages" in same and "final" in same):
            continue
        f = {t["name"]: t for t in same["final"].tasks}
        rows = [{"task": t["name"], "horizon": t.get("horizon"), "stages given": t.get("success_rate"),
                 "final goal only": f.get(t["name"], {}).get("success_rate"),
                 "final: stages reached": f.get(t["name"], {}).get("subgoal_rate")} for t in same["stages"].tasks]
        method, planner, oracle = key
        who = ORACLE_LABEL if oracle else "learned policy"
        out += (f"<h3>{html.escape(str(method))}, {html.escape(who)}, planner {html.escape(str(planner))}: "
                "the goal given two ways</h3>"
                f"<p>Stages: each task given {PROTOCOLS['stages']}. Final: {PROTOCOLS['final']}.</p>"
                + _table(rows, ["task", "horizon", "stages given", "final goal only", "final: stages reached"]))
    return out


def _side_by_side(read: list) -> str:
    """Learned and oracle success per task in one table, for each method, planner and goal protocol
    evaluated with both."""
    out = ""
    for (method, planner, goals) in dict.fromkeys((r.method, r.planner, r.goals) for r in read):
        learned = [r for r in read if (r.method, r.planner, r.goals) == (method, planner, goals) and not r.is_oracle]
        oracle = [r for r in read if (r.method, r.planner, r.goals) == (method, planner, goals) and r.is_oracle]
        if not (learned and oracle):
            continue
        o = {t["name"]: t for t in oracle[0].tasks}
        rows = [{"task": t["name"], "horizon": t.get("horizon"), "trials": t.get("trials"),
                 "learned policy": t.get("success_rate"), "oracle (privileged)": o.get(t["name"], {}).get("success_rate"),
                 "learned subgoals": t.get("subgoal_rate"),
                 "oracle subgoals": o.get(t["name"], {}).get("subgoal_rate")} for t in learned[0].tasks]
        out += (f"<h3>{html.escape(str(method))}, planner {html.escape(str(planner))}{_given(learned[0])}: "
                "the learned policy beside the "
                f"{html.escape(ORACLE_LABEL)}</h3>"
                + _table(rows, ["task", "horizon", "trials", "learned policy", "oracle (privileged)", "learned subgoals",
                                "oracle subgoals"]))
    return out


def build_report(run: RunDir) -> Path:
    """Write ``RUN/report.html`` from whatever the run directory holds."""
    cfg = run.config()
    sections: list[tuple[str, str, str]] = []  # (anchor, title, body)

    # -- dataset
    body = ""
    play = cfg.get("symbolize", {}).get("play")
    if play:
        body += f"<p>Play data: <code>{html.escape(str(play))}</code>.</p>"
    demo = cfg.get("demo", {})
    if demo:
        body += (f"<p>{demo.get('episodes', '?')} episodes of scripted play (seed {demo.get('seed', '?')}): random "
                 "feasible sub-skills with pauses and idle hovering, recorded as a teleoperation log.</p>")
    body += _img(run, DATASET_PREVIEW, "contact sheet of one episode")
    if body:
        sections.append(("dataset", "Dataset", body))

    # -- stable states
    curves = sorted(p.name for p in run.symbols.glob("similarity_*.png")) if run.symbols.exists() else []
    if curves:
        s = cfg.get("symbolize", {})
        body = (f"<p>S<sub>t</sub> = &Sigma;<sub>objects</sub> cos(f<sub>t</sub>, f<sub>t+1</sub>) + "
                f"{s.get('robot_weight', 1)} &times; robot stillness, smoothed (&sigma; = {s.get('sigma')}), peaks "
                f"(prominence &ge; {s.get('min_prominence')}, at least {s.get('nms_window')} frames apart) are the "
                "keyframes.</p>")
        if demo.get("name") == "quick":
            body += ('<p class="notice">Keyframes come from each episode\'s own S<sub>t</sub>: the quick settings\' '
                     "fewer episodes do not change them (docs/guide.md's demo section shows the same episodes giving the "
                     "same keyframes at 10 and at 40 episodes). Where the play moves on from a scene without pausing, "
                     "S<sub>t</sub> has no peak there and that scene gets no keyframe: a limit of the stable-state "
                     "rule, not of the quick settings.</p>")
        body += "".join(_img(run, f"symbols/{c}", c) for c in curves)
        sections.append(("stable", "Stable states", body))

    # -- clusters
    clusters = sorted(p.name for p in run.symbols.glob("clusters_*.png")) if run.symbols.exists() else []
    if clusters:
        body = "<p>Each object's keyframe features, clustered (agglomerative, cosine), k by silhouette.</p>"
        g = run.graph()
        rows = [{"object": o, "states": len(i.states), "silhouette": i.silhouette} for o, i in g.objects.items()]
        body += _table(rows, ["object", "states", "silhouette"])
        body += "".join(_img(run, f"symbols/{c}", c) for c in clusters)
        sections.append(("clusters", "Object-state clusters", body))

    # -- graph
    if run.graph_path.exists():
        g = run.graph()
        aliases = run.aliases()
        body = f"<p>{len(g.nodes)} nodes, {len(g.edges)} edges, {len(g.keyframes)} keyframes.</p>"
        body += _img(run, "symbols/graph.png", "symbolic graph")
        rows = [{"node": n.id, "keyframes": n.count,
                 "state": ", ".join(f"{o}={aliases.get(o, {}).get(v, v)}" for o, v in n.state.items())} for n in g.nodes]
        body += _table(rows, ["node", "keyframes", "state"])
        sections.append(("graph", "Symbolic graph", body))

    # -- PDDL
    if run.pddl_path(DOMAIN).exists():
        exp = cfg.get("export", {})
        body = (f"<p>Encoding <b>{html.escape(str(exp.get('encoding', '')))}</b>; init {html.escape(str(exp.get('init', '')))}; "
                f"goal {html.escape(str(exp.get('goal', '')))}.</p>")
        ops = _json(run.pddl_path(OPERATORS))
        if ops:
            body += "<p>Operators and their evidence:</p>" + _table(ops.get("rows", []), ["action", "change", "requires",
                                                                                         "transitions", "episodes"])
            if ops.get("unobserved"):
                body += (f"<p>The factored operators reach {len(ops['unobserved'])} state combination(s) the data "
                         "never showed.</p>")
        for name in (DOMAIN, PROBLEM):
            if run.pddl_path(name).exists():
                body += f"<p>{name}:</p><pre>" + html.escape(run.pddl_path(name).read_text()) + "</pre>"
        sections.append(("pddl", "PDDL", body))

    # -- planners
    comp = _safe(run.read_compare)
    if comp and comp.rows:
        from planners.comparison import summarize

        try:
            srows = [dict(s, median_ms=s["median_s"] * 1e3) for s in summarize(comp.rows)]
        except (KeyError, TypeError):  # rows of another shape: the table is left out
            srows = []
        body = "<p>Every planner on the same queries; A* is in-process, the others run through unified-planning.</p>"
        body += _table(srows, ["planner", "encoding", "queries", "solved", "valid", "same_as_astar", "median_ms"])
        body += _img(run, f"plans/{COMPARE_PNG}", "planning times")
        sections.append(("planners", "Planner comparison", body))

    # -- training
    metrics = _safe(run.read_metrics)
    if metrics:
        rows = []
        if "predictor" in metrics:
            m = metrics["predictor"]
            rows.append({"module": "next-state predictor C", "held-out": f"top-1 {m.get('top1', 0):.3f}, top-3 {m.get('top3', 0):.3f}",
                         "train_s": m.get("train_s")})
        if "reachability" in metrics:
            m = metrics["reachability"]
            rows.append({"module": "reachability R", "held-out": f"ROC AUC {m.get('val_auc', 0):.3f}; delta {m.get('delta', 0):.3f}",
                         "train_s": m.get("train_s")})
        if "policy" in metrics:
            m = metrics["policy"]
            rows.append({"module": "goal-conditioned policy", "held-out": f"action MAE {m.get('val_mae', 0):.3f}",
                         "train_s": m.get("train_s")})
        body = _table(rows, ["module", "held-out", "train_s"]) + _img(run, f"models/{LOSS_CURVES}", "loss curves")
        sections.append(("training", "Learned modules", body))

    # -- visual plans
    tasks = run.tasks_dir
    strips = sorted(tasks.glob("*/" + plan_files(".", "vis2plan")[1].name)) if tasks.exists() else []
    if strips:
        body = "<p>For each task, from the task's initial scene to its goal image: the current image, then the dataset " \
               "images chosen as subgoals with the reachability R from the previous one.</p>"
        for p in strips:
            rel = os.path.relpath(p, run.path)
            body += f"<h3>{html.escape(p.parent.name)}</h3>" + _img(run, rel, p.parent.name)
        sections.append(("plans", "Visual plans", body))

    # -- success
    results = run.eval_files()
    if results:
        body = "<p>Closed loop in the run's simulated world; success by the simulator's predicates.</p>"
        if demo:
            body += _demo_notice(demo)
        read = [(f, r) for f in results if (r := _safe(lambda: run.read_eval(f))) is not None]
        libero = [r for _, r in read if r.world == "libero"]
        if libero:
            body += _libero_table(libero)
        body += _protocols([r for _, r in read]) + _side_by_side([r for _, r in read])
        for f, r in read:
            policy = ORACLE_LABEL if r.is_oracle else f"{r.policy} policy"
            body += (f"<h3>{html.escape(str(r.method))}, {html.escape(policy)}, "
                     f"planner {html.escape(str(r.planner))}{html.escape(_given(r))}</h3>")
            body += _table(r.tasks, ["name", "horizon", "trials", "success_rate", "subgoal_rate", "mean_steps"])
            sheet = run.rollouts_of(f)
            body += _img(run, os.path.relpath(sheet, run.path), "rollouts")
        sections.append(("success", "Success rates", body))

    # -- timings
    timings = _safe(run.read_timings)
    if timings:
        rows = [{"stage": k, "seconds": v.get("seconds"), "status": v.get("status")} for k, v in timings.items()]
        sections.append(("timings", "Timings", _table(rows, ["stage", "seconds", "status"])))

    nav = "".join(f'<a href="#{a}">{html.escape(t)}</a>' for a, t, _ in sections)
    page = (f"<!doctype html><html><head><meta charset='utf-8'><title>Vis2Plan report: {html.escape(run.path.name)}</title>"
            f"<style>{_CSS}</style></head><body><header><h1>Vis2Plan report: {html.escape(run.path.name)}</h1>"
            "<p>Symbolic visual planning from unlabeled play data: symbolize, export, plan, ground, act.</p></header>"
            f"<nav>{nav}</nav>"
            + "".join(f'<section id="{a}"><h2>{html.escape(t)}</h2>{b}</section>' for a, t, b in sections)
            + f"<script>{_SCRIPT}</script></body></html>")
    return atomic_write(run.report_path, page)
