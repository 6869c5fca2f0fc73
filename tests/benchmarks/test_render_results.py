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
    assert "| seed 9301, 120 episodes | 1.000 | 0.850 | 0.850 |" in readme and readme.endswith("more\n")

    # one figure changed in the JSON: the docs are stale
    (tmp_path / "results" / "k.json").write_text(json.dumps(_seeds_result(0.7)))
    assert render_results.main([*args, "--check"]) == 1
    # and a figure edited by hand in the docs
    assert render_results.main(args) == 0
    (tmp_path / "docs" / "results.md").write_text(page.replace("0.85", "0.95"))
    assert render_results.main([*args, "--check"]) == 1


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
