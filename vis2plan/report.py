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

from vis2plan.rundir import RunDir, atomic_write

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#23395d;color:#fff;padding:18px 32px}header h1{margin:0;font-size:24px}
header p{margin:6px 0 0;opacity:.85}
nav{padding:8px 32px;background:#e8edf5;font-size:14px}nav a{margin-right:14px;color:#23395d}
section{padding:8px 32px 24px;border-bottom:1px solid #ddd;background:#fff;margin:12px 0}
h2{color:#23395d;font-size:20px}img{max-width:100%;border:1px solid #ccc;margin:6px 0}
table{border-collapse:collapse;font-size:13px;margin:8px 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#eef}pre{background:#f4f4f4;padding:10px;overflow:auto;max-height:420px;font-size:12px}
.note{color:#666;font-size:13px}.ok{color:#1a7f37;font-weight:600}.bad{color:#b42318;font-weight:600}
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
    body += _img(run, "report/dataset.png", "contact sheet of one episode")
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
    if (run.symbols / "graph.json").exists():
        g = run.graph()
        aliases = run.aliases()
        body = f"<p>{len(g.nodes)} nodes, {len(g.edges)} edges, {len(g.keyframes)} keyframes.</p>"
        body += _img(run, "symbols/graph.png", "symbolic graph")
        rows = [{"node": n.id, "keyframes": n.count,
                 "state": ", ".join(f"{o}={aliases.get(o, {}).get(v, v)}" for o, v in n.state.items())} for n in g.nodes]
        body += _table(rows, ["node", "keyframes", "state"])
        sections.append(("graph", "Symbolic graph", body))

    # -- PDDL
    if (run.pddl / "domain.pddl").exists():
        exp = cfg.get("export", {})
        body = (f"<p>Encoding <b>{html.escape(str(exp.get('encoding', '')))}</b>; init {html.escape(str(exp.get('init', '')))}; "
                f"goal {html.escape(str(exp.get('goal', '')))}.</p>")
        ops = _json(run.pddl / "operators.json")
        if ops:
            body += "<p>Operators and their evidence:</p>" + _table(ops.get("rows", []), ["action", "change", "requires",
                                                                                         "transitions", "episodes"])
            if ops.get("unobserved"):
                body += (f"<p>The factored operators reach {len(ops['unobserved'])} state combination(s) the data "
                         "never showed.</p>")
        body += "<p>domain.pddl:</p><pre>" + html.escape((run.pddl / "domain.pddl").read_text()) + "</pre>"
        body += "<p>problem.pddl:</p><pre>" + html.escape((run.pddl / "problem.pddl").read_text()) + "</pre>"
        sections.append(("pddl", "PDDL", body))

    # -- planners
    comp = _json(run.plans / "compare.json")
    if comp:
        rows = comp.get("rows", [])
        summary = {}
        for r in rows:
            k = (r["planner"], r["encoding"])
            s = summary.setdefault(k, {"planner": k[0], "encoding": k[1], "queries": 0, "solved": 0, "valid": 0,
                                      "same_as_astar": 0, "times": []})
            s["queries"] += 1
            s["solved"] += r["status"] == "solved"
            s["valid"] += bool(r["valid"])
            s["same_as_astar"] += bool(r["same_as_astar"])
            s["times"].append(r["time_s"])
        srows = []
        for s in summary.values():
            t = sorted(s.pop("times"))
            s["median_ms"] = t[len(t) // 2] * 1e3
            srows.append(s)
        body = "<p>Every planner on the same queries; A* is in-process, the others run through unified-planning.</p>"
        body += _table(srows, ["planner", "encoding", "queries", "solved", "valid", "same_as_astar", "median_ms"])
        body += _img(run, "plans/compare.png", "planning times")
        sections.append(("planners", "Planner comparison", body))

    # -- training
    metrics = _json(run.models / "metrics.json")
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
        body = _table(rows, ["module", "held-out", "train_s"]) + _img(run, "models/loss_curves.png", "loss curves")
        sections.append(("training", "Learned modules", body))

    # -- visual plans
    strips = sorted((run.plans / "tasks").glob("*/plan_vis2plan.png")) if (run.plans / "tasks").exists() else []
    if strips:
        body = "<p>For each task, from the task's initial scene to its goal image: the current image, then the dataset " \
               "images chosen as subgoals with the reachability R from the previous one.</p>"
        for p in strips:
            rel = os.path.relpath(p, run.path)
            body += f"<h3>{html.escape(p.parent.name)}</h3>" + _img(run, rel, p.parent.name)
        sections.append(("plans", "Visual plans", body))

    # -- success
    results = sorted(run.eval.glob("results_*.json")) if run.eval.exists() else []
    if results:
        body = "<p>Closed loop in the MuJoCo kitchen; success by the simulator's predicates.</p>"
        for f in results:
            r = _json(f) or {}
            body += (f"<h3>{html.escape(r.get('method', ''))}, {html.escape(str(r.get('policy', '')))} policy, "
                     f"planner {html.escape(str(r.get('planner', '')))}</h3>")
            body += _table(r.get("tasks", []), ["name", "horizon", "trials", "success_rate", "subgoal_rate", "mean_steps"])
            sheet = f.with_name(f.name.replace("results_", "rollouts_").replace(".json", ".png"))
            body += _img(run, os.path.relpath(sheet, run.path), "rollouts")
        sections.append(("success", "Success rates", body))

    # -- timings
    timings = _json(run.path / "timings.json")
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
    return atomic_write(run.path / "report.html", page)
