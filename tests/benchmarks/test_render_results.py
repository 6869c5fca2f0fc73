"""benchmarks/render_results.py: docs/results.md and the README's table from the committed JSON,
and ``--check`` failing once a figure in the JSON or in the docs changes."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
import render_results  # noqa: E402

ROOT = Path(__file__).parents[2]


def _seeds_result(long0=0.8):
    tasks = ["turn_on_stove", "stove_pan_bowl"]
    row = {str(s): {"per_task": {"turn_on_stove": 1.0, "stove_pan_bowl": long0 + 0.05 * s}, "short": 1.0,
                    "long": long0 + 0.05 * s} for s in (0, 1, 2)}
    return {"benchmark": "policy_seeds", "command": ["python", "benchmarks/policy_seeds.py", "--recipe", ""],
            "commit": "abc", "date": "2026-12-22", "machine": {"cpus": 2}, "run": "runs/x", "play_seed": 9301,
            "episodes": 120, "recipe": "", "seeds": [0, 1, 2], "trials": 20, "tasks": tasks,
            "targets": {"short": [0.95, None], "long": [0.8, 0.7]},
            "rows": {"vis2plan-astar": row, "direct": row}}


def test_rendered_docs_follow_the_json(tmp_path):
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "k.json").write_text(json.dumps(_seeds_result()))
    (tmp_path / "README.md").write_text(f"# x\n\n{render_results.BEGIN}\nold\n{render_results.END}\n\nmore\n")
    args = ["--results", str(tmp_path / "results"), "--root", str(tmp_path)]
    assert render_results.main([*args, "--check"]) == 1  # not rendered yet
    assert render_results.main(args) == 0
    assert render_results.main([*args, "--check"]) == 0
    page = (tmp_path / "docs" / "results.md").read_text()
    assert "| stove_pan_bowl | 0.80 | 0.85 | 0.90 | 0.85 |" in page and "long: mean 0.850" in page
    readme = (tmp_path / "README.md").read_text()
    assert "| seed 9301, 120 episodes | stage by stage | 1.000 | 0.850 | 0.850 | 0, 1, 2" in readme
    assert readme.endswith("more\n")

    # one figure changed in the JSON: the docs are stale
    (tmp_path / "results" / "k.json").write_text(json.dumps(_seeds_result(0.7)))
    assert render_results.main([*args, "--check"]) == 1
    # and a figure edited by hand in the docs
    assert render_results.main(args) == 0
    (tmp_path / "docs" / "results.md").write_text(page.replace("0.85", "0.95"))
    assert render_results.main([*args, "--check"]) == 1


def test_the_readme_shows_both_protocols_with_every_row_they_ran(tmp_path):
    final = _seeds_result(0.6)
    final["goals"] = "final"
    final["rows"]["gsr"] = {str(s): {"per_task": {}, "short": 0.5, "long": 0.1 * s} for s in (0, 1, 2)}
    results = [{**_seeds_result(), "benchmark": "policy_seeds"}, {**final, "benchmark": "policy_seeds"}]
    table = render_results.headline(results)
    lines = table.splitlines()
    assert lines[0] == "| play | goals given | short | long | long, `direct` | long, GSR | seeds |"
    assert lines[2].startswith("| seed 9301, 120 episodes | stage by stage | 1.000 | 0.850 | 0.850 |  | 0, 1, 2")
    assert lines[3].startswith("| seed 9301, 120 episodes | final goal only | 1.000 | 0.650 | 0.650 | 0.100 | 0, 1, 2")
    page = render_results.results_page(results)
    assert "long average, `gsr`" in page and "Vis2Plan-A* - `gsr`: +0.550" in page


def test_bad_result_files_are_one_line(tmp_path):
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(SystemExit, match="not JSON"):
        render_results.load(tmp_path)
    (tmp_path / "bad.json").write_text('{"benchmark": "nope"}')
    with pytest.raises(SystemExit, match="not a result this script renders"):
        render_results.load(tmp_path)


def test_the_repository_docs_are_rendered_from_its_json():
    if not list((ROOT / "benchmarks" / "results").glob("*.json")):
        pytest.skip("no committed results yet")
    assert render_results.main(["--check"]) == 0


def _skills_result(recipe: str, seed: int, learned: float) -> dict:
    skills = {"turn_stove_on": {"contexts": 10, "scripted": 1.0, "learned": learned},
              "pan_to_shelf": {"contexts": 10, "scripted": 0.9, "learned": learned / 2}}
    return {"benchmark": "policy_skills", "command": ["python", "benchmarks/policy_skills.py"], "commit": "abc",
            "date": "2026-12-24", "machine": {"cpus": 2}, "world": "libero", "play_seed": 9411, "episodes": 120,
            "policy_seed": seed, "recipe": recipe, "settings": {"contexts": 10},
            "table": {"skills": skills, "mean": {"scripted": 0.95, "learned": 0.75 * learned}}, "contexts": []}


def test_the_sub_skill_tables_show_each_recipe_and_seed(tmp_path):
    (tmp_path / "results").mkdir()
    for seed in (0, 1, 2):
        for recipe, learned in (("", 0.4 + 0.1 * seed), ("--still-chunks 0", 0.6 + 0.1 * seed)):
            name = f"skills-{'b' if recipe else 'a'}-{seed}.json"
            (tmp_path / "results" / name).write_text(json.dumps(_skills_result(recipe, seed, learned)))
    readme = (f"# x\n\n{render_results.BEGIN}\n{render_results.END}\n\n{render_results.SKILLS_BEGIN}\nold\n"
              f"{render_results.SKILLS_END}\nend\n")
    (tmp_path / "README.md").write_text(readme)
    args = ["--results", str(tmp_path / "results"), "--root", str(tmp_path)]
    assert render_results.main(args) == 0 and render_results.main([*args, "--check"]) == 0
    page = (tmp_path / "docs" / "results.md").read_text()
    assert "| turn_stove_on | 1.00 | 0.50 (0.40 / 0.50 / 0.60) | 0.70 (0.60 / 0.70 / 0.80) |" in page
    assert "`--still-chunks 0` - default recipe, mean over sub-skills: +0.150 (standard error 0.000" in page
    readme = (tmp_path / "README.md").read_text()
    assert "| pan_to_shelf | 0.90 | 0.25 |" in readme and "old" not in readme and readme.endswith("end\n")
    assert "--still-chunks 0" not in readme  # the README: before (the first recipe) and the default only
    # a recipe measured on fewer seeds than the others says so in its column's head
    (tmp_path / "results" / "skills-c-0.json").write_text(json.dumps(_skills_result("--chunk 32", 0, 0.3)))
    assert render_results.main(args) == 0
    assert "learned, `--chunk 32` (seed 0 only) |" in (tmp_path / "docs" / "results.md").read_text()
    assert "--chunk 32" not in (tmp_path / "README.md").read_text()  # the README: recipes on every seed
    # two tables of one recipe and seed: one would hide the other
    (tmp_path / "results" / "skills-d-0.json").write_text(json.dumps(_skills_result("", 0, 0.9)))
    with pytest.raises(SystemExit, match="skills-d-0.json and skills-a-0.json: two sub-skill tables"):
        render_results.main(args)
    (tmp_path / "results" / "skills-d-0.json").unlink()
    # a README without the sub-skill markers is said in one line
    (tmp_path / "README.md").write_text(f"{render_results.BEGIN}\n{render_results.END}\n")
    with pytest.raises(SystemExit, match="no results markers"):
        render_results.main(args)


def _success_result(seeds=(0, 1)) -> dict:
    tasks = [{"name": "turn_on_stove", "horizon": "short"}, {"name": "stove_pan_bowl", "horizon": "long"}]

    def per_task(s, base):
        s = s or 0
        return {"turn_on_stove": {"success_rate": base + 0.1 * s, "subgoal_rate": 1.0},
                "stove_pan_bowl": {"success_rate": base / 2 + 0.1 * s, "subgoal_rate": 0.5}}
    return {"benchmark": "success", "command": ["python", "benchmarks/success.py", "--world", "libero"],
            "commit": "abc", "date": "2026-12-24", "machine": {"cpus": 2}, "world": "libero", "play_seed": 9411,
            "episodes": 120, "recipe": "", "run": "r", "trials": 10, "trial_seed": 0, "policy_seeds": list(seeds),
            "tasks": tasks, "rows": ["direct", "vis2plan-astar"],
            "paper": {"Vis2Plan": {"turn_on_stove": 0.78, "stove_pan_bowl": 0.14}, "GSR": {"turn_on_stove": 0.0, "long": 0.0}},
            "tables": {"stages": {"direct": {str(s): per_task(s, 0.6) for s in seeds},
                                  "vis2plan-astar": {str(s): per_task(s, 0.8) for s in seeds}}}}


def test_the_success_table_renders_each_row_beside_the_paper(tmp_path):
    page = render_results.success_section(_success_result())
    assert "| task | `direct` | `vis2plan-astar` | *paper Vis2Plan* | *paper GSR* |" in page
    assert "| turn_on_stove | 0.65 | 0.85 | 0.78 | 0.00 |" in page
    assert "| **long average** | **0.350** (0.30 / 0.40) | **0.450** (0.40 / 0.50) | 0.140 | 0.000 |" in page
    assert "the stages' goal images in order" in page and "policy seeds 0, 1" in page
    one = render_results.success_section(_success_result(seeds=(None,)))
    assert "the run's own policy" in one and "| **short average** | **0.600** | **0.800** | 0.780 | 0.000 |" in one


def test_the_replay_ceiling_renders_every_scheme_per_sub_skill():
    r = {"benchmark": "replay_ceiling", "world": "libero", "command": ["python", "replay_ceiling.py"],
         "position_gain": 40.0, "settings": {"execute": 8, "carry": 0.05}, "contexts": [{}] * 2,
         "table": {"skills": {"pan_to_shelf": {"actions": 1.0, "chunks": 0.2}},
                   "mean": {"actions": 1.0, "chunks": 0.2}}}
    text = render_results.replay_section(r)
    assert "| `actions` | `chunks` |" in text
    assert "| pan_to_shelf | 1.00 | 0.20 |" in text and "| **mean** | 1.00 | 0.20 |" in text


def test_goal_use_renders_one_table_per_recipe_with_each_seed():
    def result(seed, true, other):
        goals = {"true goal": {"mae": true, "per_dim": {"x": true, "grip": true}},
                 "another sample's goal": {"mae": other, "per_dim": {"x": other, "grip": other}}}
        return {"benchmark": "policy_goal_use", "world": "libero", "play_seed": 9411, "recipe": "",
                "policy_seed": seed, "samples": 100, "goals": goals, "command": ["python", "policy_goal_use.py"]}

    groups = render_results.goal_use_groups([result(1, 0.04, 0.08), result(0, 0.02, 0.06)])
    assert len(groups) == 1 and [r["policy_seed"] for r in groups[0]] == [0, 1]
    text = render_results.goal_use_section(groups[0])
    assert "| goal | seed 0 | seed 1 | mean | x | grip |" in text
    assert "| true goal | 0.0200 | 0.0400 | 0.0300 | 0.030 | 0.030 |" in text
    assert "| another sample's goal | 0.0600 | 0.0800 | 0.0700 | 0.070 | 0.070 |" in text


def test_the_symbols_table_counts_the_sets_meeting_every_target():
    def one(n, seed, ari, f1, nodes):
        return {"episodes": n, "seed": seed, "ari": {"bowl": 1.0, "pan": ari}, "f1": f1, "nodes": nodes,
                "gt_combos": 16, "meets": ari >= 0.95 and f1 >= 0.9 and nodes == 16}
    r = {"benchmark": "symbolize_quality", "command": ["python", "benchmarks/symbolize_quality.py"], "commit": "abc",
         "machine": {"cpus": 2}, "world": "kitchen", "objects": ["bowl", "pan"], "sizes": [6, 12], "seeds": [1],
         "fumbles": 0.25, "rows": {"vis2plan": [one(6, 1, 1.0, 0.95, 16), one(12, 1, 0.93, 0.97, 15)],
                                   "baseline": [one(6, 1, 0.8, 0.5, 16), one(12, 1, 0.9, 0.6, 16)]}}
    text = render_results.symbols_section(r)
    assert "fumbling 0.25" in text and "| vis2plan | 1/2 | 1.000 | 0.930 | 0.950 | 1/2 |" in text
    assert "| baseline | 0/2 | 0.800 | 0.500 | 2/2 |" not in text and "| baseline | 0/2 | 1.000 | 0.800 | 0.500 | 2/2 |" in text
    assert "| 12 | 1 | 1.000 | 0.930 | 0.970 | 15 / 16 |" in text
    head = render_results.symbols_headline([r, _seeds_result()])
    assert "Kitchen, 2 play sets of 6, 12 episodes, seeds 1, the operator fumbling 0.25" in head
    assert "| vis2plan | 1/2 | 1.000 | 0.930 | 0.950 | 1/2 |" in head and "| 12 | 1 |" not in head


def test_the_track_table_shows_the_simulator_and_each_row_per_seed(tmp_path):
    def row(iou_pan, ari_stove, meets):
        return {"fps": 212.4, "iou": {"bowl": {"rest": 0.91}, "pan": {"rest": iou_pan}},
                "symbols": {"ari": {"bowl": 1.0, "pan": ari_stove}, "f1": 0.97, "nodes": 16}, "meets": meets}
    r = {"benchmark": "track_quality", "command": ["python", "benchmarks/track_quality.py", "--seeds", "7"],
         "commit": "abc", "machine": {"cpus": 2}, "world": "kitchen", "objects": ["bowl", "pan"], "episodes": 20,
         "workers": 2, "rows": {"marks": "marks only", "robot": "robot model"},
         "seeds": {"7": {"frames": 100, "simulator": {"ari": {"bowl": 1.0, "pan": 1.0}, "f1": 0.99, "nodes": 16},
                         "rows": {"marks": row(0.7, 0.9, False), "robot": row(0.86, 0.99, True)}}}}
    text = render_results.track_section(r)
    assert "## Kitchen: masks tracked from RGB, 20 episodes of play seeds 7" in text
    assert "| 7 | the simulator | | | | 1.000 | 1.000 | 0.990 | 16 | |" in text
    assert "| 7 | marks only | 212 | 0.910 | 0.700 | 1.000 | 0.900 | 0.970 | 16 | no |" in text
    assert "| 7 | robot model | 212 | 0.910 | 0.860 | 1.000 | 0.990 | 0.970 | 16 | yes |" in text
    # docs/tracking.md gets the same table between its markers
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "t.json").write_text(json.dumps(r))
    (tmp_path / "docs").mkdir()
    (tmp_path / "README.md").write_text(f"# x\n\n{render_results.BEGIN}\n{render_results.END}\n")
    (tmp_path / "docs" / "tracking.md").write_text(f"a\n{render_results.TRACK_BEGIN}\nold\n{render_results.TRACK_END}\nb\n")
    assert render_results.main(["--results", str(tmp_path / "results"), "--root", str(tmp_path)]) == 0
    tracking = (tmp_path / "docs" / "tracking.md").read_text()
    assert "| 7 | robot model | 212 |" in tracking and "old" not in tracking and tracking.endswith("b\n")
    assert render_results.main(["--results", str(tmp_path / "results"), "--root", str(tmp_path), "--check"]) == 0
