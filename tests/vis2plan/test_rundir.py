"""The run directory keeps user files and comments, and drops what stale symbols made."""

from __future__ import annotations

import tomllib

from vis2plan.cli import main
from vis2plan.rundir import RunDir


def _symbolize(play, run, objects="bowl,pan,stove") -> int:
    return main(["symbolize", str(play), "--objects", objects, "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"])


def test_new_symbols_remove_what_the_old_ones_made(tiny_play, tmp_path, capsys):
    run = tmp_path / "run"
    assert _symbolize(tiny_play, run) == 0
    assert main(["export", str(run), "--goal", "stove=s1"]) == 0
    r = RunDir(run)
    r.update_config("train", {"seed": 3})
    text = r.config_path.read_text()
    r.config_path.write_text("# my notes on this run\n" + text)
    (run / "models").mkdir()
    (run / "models" / "predictor.pt").write_bytes(b"weights")
    (run / "symbols" / "aliases.toml").write_text('stove.s1 = "on"\n')
    capsys.readouterr()

    # the same input and settings: the same symbols, so nothing is stale
    assert _symbolize(tiny_play, run) == 0
    assert "removed" not in capsys.readouterr().out
    assert (run / "pddl" / "domain.pddl").exists() and (run / "models" / "predictor.pt").exists()

    # other objects: other symbols; PDDL, models and their settings go, the user's notes stay
    assert _symbolize(tiny_play, run, "bowl,stove") == 0
    out = capsys.readouterr().out
    assert "removed" in out and "pddl/" in out and "models/" in out
    assert not (run / "pddl").exists() and not (run / "models").exists()
    cfg = tomllib.loads(r.config_path.read_text())
    assert "train" not in cfg and "export" not in cfg and cfg["symbolize"]["objects"] == ["bowl", "stove"]
    assert r.config_path.read_text().startswith("# my notes on this run\n")
    assert (run / "symbols" / "aliases.toml").read_text() == 'stove.s1 = "on"\n'


def test_user_files_in_a_dependent_folder_stop_new_symbols(tiny_play, tmp_path, capsys):
    run = tmp_path / "run"
    assert _symbolize(tiny_play, run) == 0
    (run / "plans").mkdir()
    (run / "plans" / "my_plan.txt").write_text("mine")
    graph = (run / "symbols" / "graph.json").read_text()
    capsys.readouterr()
    assert _symbolize(tiny_play, run, "bowl,stove") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "my_plan.txt" in err[0]
    assert (run / "symbols" / "graph.json").read_text() == graph  # nothing was replaced
    assert (run / "plans" / "my_plan.txt").read_text() == "mine"


def test_new_symbols_unlink_a_linked_models_folder_and_keep_its_target(tiny_play, tmp_path, capsys):
    """A models/ (or plans/) that links to another run's is unlinked, never emptied: the new symbols
    land whole, the other run keeps its files."""
    run = tmp_path / "run"
    assert _symbolize(tiny_play, run) == 0
    shared = tmp_path / "other" / "models"
    shared.mkdir(parents=True)
    (shared / "predictor.pt").write_bytes(b"weights")
    (run / "models").symlink_to(shared)
    (run / "plans").symlink_to(shared)
    capsys.readouterr()
    assert _symbolize(tiny_play, run, "bowl,stove") == 0
    assert "models/ (a link)" in capsys.readouterr().out
    assert not (run / "models").exists() and not (run / "plans").is_symlink()
    assert (shared / "predictor.pt").read_bytes() == b"weights"
    assert tomllib.loads(RunDir(run).config_path.read_text())["symbolize"]["objects"] == ["bowl", "stove"]
