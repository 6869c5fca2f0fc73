"""The report's success section: the demo's notice on what its settings can show, and the
privileged oracle's figures beside the learned policy's."""

from dataclasses import asdict

from vis2plan.demo import PROFILES
from vis2plan.report import ORACLE_LABEL, build_report
from vis2plan.results import EvalResults
from vis2plan.rundir import RunDir


def _results(policy: str, rates: dict) -> EvalResults:
    tasks = [{"name": n, "horizon": h, "trials": 1, "success_rate": s, "subgoal_rate": s, "mean_steps": 10.0}
             for n, (h, s) in rates.items()]
    return EvalResults(planner="astar", policy=policy, method="vis2plan", seed=0, retry_after=160, views=8,
                       tasks=tasks)


def _section(html: str, anchor: str = "success") -> str:
    start = html.index(f'<section id="{anchor}">')
    return html[start:html.index("</section>", start)]


def _run(tmp_path, profile: str) -> RunDir:
    run = RunDir(tmp_path / "r", create=True)
    run.update_config("demo", asdict(PROFILES[profile]))
    rates = {"turn_on_stove": ("short", 0.0), "stove_pan_bowl": ("long", 0.0)}
    run.write_eval(_results("learned", rates), "vis2plan", "astar", "learned")
    oracle = {"turn_on_stove": ("short", 1.0), "stove_pan_bowl": ("long", 1.0)}
    run.write_eval(_results("oracle (privileged scripted controller)", oracle), "vis2plan", "astar", "oracle")
    run.symbols.mkdir(parents=True)
    (run.symbols / "similarity_demo_0.png").write_bytes(b"")  # a stable-state section to word
    return run


def test_the_quick_report_says_what_its_settings_can_show_and_puts_the_oracle_beside(tmp_path):
    html = _section(build_report(_run(tmp_path, "quick")).read_text())
    assert "Quick demo settings" in html
    q = PROFILES["quick"]
    assert f"{q.episodes} play episodes" in html and f"the policy {q.policy_steps} training steps" in html
    assert "not expected to reach its goals" in html
    # one table with both controllers, the oracle's column labelled privileged, its figures in it
    assert "learned policy</th><th>oracle (privileged)</th>" in html
    assert "<td>turn_on_stove</td><td>short</td><td>1</td><td>0.000</td><td>1.000</td>" in html
    assert "PRIVILEGED" in ORACLE_LABEL and ORACLE_LABEL.replace("'", "&#x27;") in html
    # the stable states say the quick settings do not make the keyframes
    assert "not of the quick settings" in _section(build_report(_run(tmp_path / "again", "quick")).read_text(), "stable")


def test_the_default_demo_gets_its_own_notice_and_a_run_without_a_demo_none(tmp_path):
    html = _section(build_report(_run(tmp_path, "default")).read_text())
    assert "Demo settings" in html and "Quick demo settings" not in html
    assert "quick settings" not in _section((tmp_path / "r" / "report.html").read_text(), "stable")
    run = RunDir(tmp_path / "plain", create=True)
    run.write_eval(_results("learned", {"turn_on_stove": ("short", 0.5)}), "vis2plan", "astar", "learned")
    html = _section(build_report(run).read_text())
    assert "notice" not in html and "oracle (privileged)" not in html  # nothing to put beside
