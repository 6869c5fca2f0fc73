"""Bad input, as a careful new user or a reviewer would give it (issue 25's probes).

Every probe must end with a non-zero exit status and exactly one line on stderr, no traceback,
and leave every file of the workspace as it was: the run directory, the user's files beside it
and everything above it (the test compares the trees before and after).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from pathlib import Path

import cv2
import h5py
import numpy as np
import pytest

from vis2plan.cli import main


# ----------------------------------------------------------------------------------- helpers
def tree(root: Path) -> dict[str, str]:
    """Every file and folder under ``root`` with a digest of its content."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        out[rel] = "dir" if p.is_dir() else hashlib.sha1(p.read_bytes()).hexdigest()
    return out


def one_line_error(capsys, args, ws: Path) -> str:
    """Run ``vis2plan ARGS``; assert it fails in one line and changes nothing under ``ws``."""
    capsys.readouterr()
    before = tree(ws)
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code != 0, f"exit 0 for {args}: {out[-300:]}"
    assert len(lines) == 1, f"{len(lines)} lines on stderr: {err[-600:]}"
    assert "Traceback" not in err and "error" in lines[0]
    assert len(lines[0]) < 600
    assert tree(ws) == before, "files changed"
    return lines[0]


@pytest.fixture
def ws(tmp_path):
    """A workspace: the user's own files beside (and above) where the run goes."""
    (tmp_path / "notes.txt").write_text("the user's notes\n")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "keep.csv").write_text("a,b\n1,2\n")
    return tmp_path


@pytest.fixture
def run(small_symbols, ws):
    """A copy of the small symbolized run inside the workspace (its cache left out)."""
    dst = ws / "runs" / "r"
    shutil.copytree(small_symbols, dst, ignore=shutil.ignore_patterns("cache", "models", "plans", "eval"))
    return dst


def play_copy(src: Path, ws: Path, edit=None) -> Path:
    """A copy of a play file in the workspace, changed by ``edit(h5py.File)``."""
    dst = ws / "play.h5"
    shutil.copy(src, dst)
    if edit:
        with h5py.File(dst, "a") as f:
            edit(f)
    return dst


def _set_ids(value):
    def edit(f):
        f["data"].attrs["segmentation_ids"] = value
    return edit


def _replace(key, make):
    def edit(f):
        for ep in [k for k in f["data"] if k.startswith("demo_")]:
            g = f["data"][ep]
            old = g[key][:]
            del g[key]
            g.create_dataset(key, data=make(old))
    return edit


def _goal(run: Path) -> str:
    g = json.loads((run / "symbols" / "graph.json").read_text())
    o, info = next(iter(g["objects"].items()))
    return f"{o}={info['states'][-1]}"


# ----------------------------------------------------------------------------------- 3: datasets
DATASETS = {
    "ids not JSON": (_set_ids("{bowl: 5"), "not JSON"),
    "ids a list": (_set_ids(json.dumps([1, 2, 3])), "must be a JSON object"),
    "ids not integers": (_set_ids(json.dumps({"bowl": "five", "pan": 4, "stove": 2})), "not a whole number"),
    "name with a newline": (_set_ids(json.dumps({"bo\nwl": 5, "pan": 4, "stove": 2})), "control character"),
    "float images": (_replace("obs/agentview_image", lambda a: a.astype(np.float32) / 255), "RGB uint8"),
    "grayscale images": (_replace("obs/agentview_image", lambda a: a[..., 0]), "RGB uint8"),
    "4-channel images": (_replace("obs/agentview_image", lambda a: np.concatenate([a, a[..., :1]], -1)), "RGB uint8"),
    "segmentation of another size": (_replace("obs/agentview_segmentation", lambda a: a[:, :-4]), "expected"),
    "segmentation of floats": (_replace("obs/agentview_segmentation", lambda a: a.astype(np.float32)), "integer"),
    "fewer actions than frames": (_replace("actions", lambda a: a[:-5]), "as many as the"),
    "eef_pos of shape (T, 1)": (_replace("obs/robot0_eef_pos", lambda a: a[:, :1]), "robot0_eef_pos"),
}


@pytest.mark.parametrize("case", list(DATASETS))
def test_bad_datasets(case, tiny_play, ws, capsys):
    edit, needle = DATASETS[case]
    play = play_copy(tiny_play, ws, edit)
    objects = "bowl,pan,stove" if "newline" not in case else "pan,stove"
    line = one_line_error(capsys, ["symbolize", play, "--objects", objects, "--out", ws / "runs" / "x"], ws)
    assert needle in line
    assert not (ws / "runs").exists()  # no run directory, no empty cache/features


# ----------------------------------------------------------------------------------- 7: settings
SETTINGS = [
    ("--sigma", "0"), ("--sigma", "-1"), ("--sigma", "nan"), ("--silhouette-tolerance", "nan"),
    ("--min-prominence", "-5"), ("--min-width", "-1"), ("--robot-weight", "-1"), ("--min-silhouette", "5"),
    ("--min-separation", "-1"), ("--robot-speed", "0"), ("--sigma", "inf"),
    ("--hold-low", "2"), ("--hold-high", "-1"),
]


@pytest.mark.parametrize("flag,value", SETTINGS)
def test_nonsense_settings(flag, value, tiny_play, ws, capsys):
    line = one_line_error(capsys, ["symbolize", tiny_play, "--objects", "bowl,pan,stove",
                                   "--out", ws / "runs" / "x", flag, value], ws)
    assert flag[2:] in line or "finite" in line or "number" in line


@pytest.mark.parametrize("value", ["nan", "inf", "1e308", "-1", "0", "soon"])
def test_nonsense_timeouts(value, run, ws, capsys):
    for cmd in (["solve", run, "--goal", _goal(run)], ["compare", run], ["plan", run, "--from", "demo_0:5",
                                                                           "--goal", _goal(run)]):
        line = one_line_error(capsys, cmd + ["--timeout", value], ws)
        assert "timeout" in line


# ----------------------------------------------------------------------------------- 3: run files
def _corrupt(rel, data):
    def edit(run: Path):
        (run / rel).write_bytes(data)
    return edit


def _graph(change):
    def edit(run: Path):
        g = json.loads((run / "symbols" / "graph.json").read_text())
        change(g)
        (run / "symbols" / "graph.json").write_text(json.dumps(g))
    return edit


RUN_FILES = {
    "labeler.npz junk": (_corrupt("symbols/labeler.npz", b"PK\x03\x04 not really a zip"), "labeler.npz"),
    "labeler.npz empty": (_corrupt("symbols/labeler.npz", b""), "labeler.npz"),
    "frames.npz junk": (_corrupt("symbols/frames.npz", os.urandom(500)), "frames.npz"),
    "graph.json not JSON": (_corrupt("symbols/graph.json", b"{\"version\": 1, "), "graph.json"),
    "graph.json not UTF-8": (_corrupt("symbols/graph.json", b"\xff\xfe\x00junk"), "graph.json"),
    "graph.json a list": (_corrupt("symbols/graph.json", b"[1, 2]"), "graph.json"),
    "graph.json edge to nowhere": (_graph(lambda g: g["edges"].append({"src": "n0", "dst": "n999"})), "unknown node"),
    "graph.json node without states": (_graph(lambda g: g["nodes"][0].update(state={})), "node n0"),
    "graph.json states not a list": (_graph(lambda g: next(iter(g["objects"].values())).update(states=5)), "graph.json"),
    "aliases collide": (lambda run: (run / "symbols" / "aliases.toml").write_text(
        'bowl.s0 = "here"\nbowl.s1 = "here"\n'), "both get the PDDL name"),
    "alias with a newline": (lambda run: (run / "symbols" / "aliases.toml").write_text(
        'bowl.s0 = "on\\ntable"\n'), "control character"),
    "aliases not TOML": (lambda run: (run / "symbols" / "aliases.toml").write_text("bowl.s0 = on table\n"), "TOML"),
}


@pytest.mark.parametrize("case", list(RUN_FILES))
def test_damaged_run_files(case, run, ws, capsys):
    edit, needle = RUN_FILES[case]
    goal = _goal(run)
    edit(run)
    cmd = ["solve", run, "--goal", goal, "--init", "demo_0:40"]
    if "labeler" in case:
        img = ws / "goal.png"
        cv2.imwrite(str(img), np.zeros((128, 128, 3), np.uint8))
        cmd = ["export", run, "--goal-image", img]
    if "aliases" in case or "alias" in case:
        cmd = ["export", run, "--goal", goal]
    line = one_line_error(capsys, cmd, ws)
    assert needle in line


# ----------------------------------------------------------------------------------- 3: images
def _write(path: Path, arr) -> Path:
    cv2.imwrite(str(path), arr)
    return path


IMAGES = {
    "16-bit PNG": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint16)), None, "8-bit"),
    "grayscale PNG": (lambda d: _write(d / "g.png", np.zeros((128, 128), np.uint8)), None, "channel"),
    "4-channel PNG": (lambda d: _write(d / "g.png", np.zeros((128, 128, 4), np.uint8)), None, "channel"),
    "not an image": (lambda d: (d / "g.png").write_bytes(b"hello") and d / "g.png", None, "not a readable image"),
    "seg.png junk": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint8)),
                     lambda d: (d / "g.seg.png").write_bytes(b"junk"), "segmentation"),
    "seg.png RGB": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint8)),
                    lambda d: _write(d / "g.seg.png", np.zeros((128, 128, 3), np.uint8)), "segmentation"),
    "seg.npy junk": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint8)),
                     lambda d: (d / "g.seg.npy").write_bytes(b"\x93NUMPY junk"), "segmentation"),
    "seg.npy other size": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint8)),
                           lambda d: np.save(d / "g.seg.npy", np.zeros((64, 64), np.int16)), "64x64"),
    "seg.npy floats": (lambda d: _write(d / "g.png", np.zeros((128, 128, 3), np.uint8)),
                       lambda d: np.save(d / "g.seg.npy", np.zeros((128, 128), np.float32)), "integer"),
}


@pytest.mark.parametrize("case", list(IMAGES))
def test_bad_goal_images(case, run, ws, capsys):
    make, companion, needle = IMAGES[case]
    d = ws / "imgs"
    d.mkdir()
    img = make(d)
    if companion:
        companion(d)
    for cmd in (["export", run, "--goal-image", d / "g.png"], ["solve", run, "--goal", _goal(run), "--init", img]):
        assert needle in one_line_error(capsys, cmd, ws)


# ----------------------------------------------------------------------------------- 2, 6: planners
def _planner_script(ws: Path, body: str) -> str:
    """A cmd: planner: a Python script that gets domain, problem and plan paths."""
    script = ws / "planner.py"
    script.write_text("import sys, os\ndomain, problem, plan = sys.argv[1:4]\n" + body)
    return f"cmd:{sys.executable} {script} {{domain}} {{problem}} {{plan}}"


def _far_goal(run: Path) -> tuple[str, str]:
    """An initial node and a goal two or more steps away in the graph."""
    from planners import GraphIndex
    from vis2plan.rundir import RunDir

    g = RunDir(run).graph()
    idx = GraphIndex(g)
    for a in g.nodes:
        for b in g.nodes:
            r = idx.astar(idx.index[a.id], b.state)
            if r.solved and len(r.path) >= 3:
                return a.id, " & ".join(f"{o}={s}" for o, s in b.state.items())
    pytest.skip("the small graph has no two-step path")


PLANS = {
    "garbage": "open(plan, 'w').write('I could not think of anything\\n')\n",
    "empty plan": "open(plan, 'w').write('')\n",
    "not UTF-8": "open(plan, 'wb').write(bytes([0xff, 0xfe, 0x28, 0x61, 0x29]))\n",
    "a directory": "os.mkdir(plan)\n",
    "unknown action": "open(plan, 'w').write('(fly_to_the_moon)\\n')\n",
}


@pytest.mark.parametrize("case", list(PLANS))
def test_wrong_plans_are_never_solved(case, run, ws, capsys):
    init, goal = _far_goal(run)
    planner = _planner_script(ws, PLANS[case])
    one_line_error(capsys, ["solve", run, "--goal", goal, "--init", init, "--planner", planner], ws)
    capsys.readouterr()
    assert main(["solve", str(run), "--goal", goal, "--init", init, "--planner", planner, "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "invalid" and out["valid"] is False and out["message"]


def test_inapplicable_and_short_plans_are_invalid(run, ws, capsys):
    from pddl_out import encode
    from vis2plan.rundir import RunDir

    init, goal = _far_goal(run)
    g = RunDir(run).graph()
    enc = encode(g, "graph", dict(g.node(init).state), {}, RunDir(run).aliases())
    first = next(n for n, s in enc.steps.items() if s.edge[0] == init)  # applicable, but stops short
    elsewhere = next(n for n, s in enc.steps.items() if s.edge[0] != init)  # not applicable at init
    for plan, why in ((f"({first})\n", "does not satisfy the goal"), (f"({elsewhere})\n", "starts at")):
        planner = _planner_script(ws, f"open(plan, 'w').write({plan!r})\n")
        capsys.readouterr()
        assert main(["solve", str(run), "--goal", goal, "--init", init, "--planner", planner, "--json"]) == 1
        out = json.loads(capsys.readouterr().out)
        assert out["status"] == "invalid" and why in out["message"]


def test_compare_counts_invalid_plans_as_such(run, ws, capsys):
    init, goal = _far_goal(run)
    planner = _planner_script(ws, PLANS["empty plan"])
    # the template's commas are inside its quotes: compare must not split it
    planner = planner.replace("{plan}", "{plan} 'a,b'")
    assert main(["compare", str(run), "--goal", goal, "--init", init, "--planners", f"astar,{planner}",
                 "--encodings", "graph", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["planner"] for r in rows] == ["astar", planner]
    assert rows[0]["status"] == "solved" and rows[1]["status"] == "invalid" and rows[1]["valid"] is False


def test_placeholders_survive_a_temp_dir_with_spaces(run, ws, capsys, monkeypatch):
    import tempfile

    weird = ws / "tmp with 'quotes' and spaces"
    weird.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(weird))
    init, goal = _far_goal(run)
    astar_plan = ws / "astar.json"
    assert main(["solve", str(run), "--goal", goal, "--init", init, "--json"]) == 0
    steps = [s["action"] for s in json.loads(capsys.readouterr().out)["plan"]]
    astar_plan.write_text("".join(f"({a})\n" for a in steps))
    # through a shell: the paths land inside one sh -c script
    planner = f"cmd:sh -c 'cat {astar_plan} > {{plan}}; test -f {{domain}} && test -f {{problem}}'"
    assert main(["solve", str(run), "--goal", goal, "--init", init, "--planner", planner, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "solved"


def test_two_cmd_planners_keep_their_own_results(run, ws, capsys):
    init, goal = _far_goal(run)
    assert main(["solve", str(run), "--goal", goal, "--init", init, "--json"]) == 0
    steps = [s["action"] for s in json.loads(capsys.readouterr().out)["plan"]]
    body = f"open(plan, 'w').write({''.join(f'({a})' + chr(10) for a in steps)!r})\n"
    p1 = _planner_script(ws, body)
    p2 = p1 + " --variant"
    for p in (p1, p2):
        assert main(["solve", str(run), "--goal", goal, "--init", init, "--planner", p]) == 0
    files = sorted(f.name for f in (run / "plans").glob("solve_cmd-*_graph.json"))
    assert len(files) == 2


# ----------------------------------------------------------------------------------- 4: user files
def test_symbolize_refuses_a_folder_of_other_files(tiny_play, ws, capsys):
    line = one_line_error(capsys, ["symbolize", tiny_play, "--objects", "bowl,pan,stove", "--out", ws / "data"], ws)
    assert "not a run directory" in line


def test_a_folder_holding_only_its_play_file_is_a_new_run(ws):
    from vis2plan.rundir import RunDir, RunError

    folder = ws / "recorded"
    folder.mkdir()
    (folder / "play.h5").write_bytes(b"")  # as `vis2plan play --out recorded/play.h5` leaves it
    RunDir(folder, create=True)
    cut = ws / "cut-short"  # a recording interrupted before its file was whole
    (cut / ".play.h5.parts" / "0123").mkdir(parents=True)
    (cut / ".play.h5.123.abc.tmp").write_bytes(b"")
    RunDir(cut, create=True)
    other = ws / "mixed"
    other.mkdir()
    (other / "play.h5").write_bytes(b"")
    (other / "notes.txt").write_text("mine")
    with pytest.raises(RunError, match="not a run directory"):
        RunDir(other, create=True)


def test_export_keeps_user_files_in_the_pddl_folder(run, ws, capsys):
    assert main(["export", str(run), "--goal", _goal(run)]) == 0
    (run / "pddl" / "my_domain_notes.pddl").write_text("; mine\n")
    line = one_line_error(capsys, ["export", run, "--goal", _goal(run)], ws)
    assert "my_domain_notes.pddl" in line


def test_out_under_a_regular_file(run, tiny_play, ws, capsys):
    line = one_line_error(capsys, ["export", run, "--goal", _goal(run), "--out", ws / "notes.txt" / "pddl"], ws)
    assert "notes.txt" in line
    line = one_line_error(capsys, ["symbolize", tiny_play, "--objects", "bowl,pan,stove",
                                   "--out", ws / "notes.txt" / "run"], ws)
    assert "notes.txt" in line


# ----------------------------------------------------------------------------------- 8: messages
def test_a_bad_init_is_not_called_a_goal(run, ws, capsys):
    line = one_line_error(capsys, ["solve", run, "--goal", _goal(run), "--init", "bowl=s0 &"], ws)
    assert "initial state" in line and "goal" not in line.split("initial state")[0].split("error:")[-1]


def test_huge_goals_are_not_echoed_whole(run, ws, capsys):
    goal = "bowl=s0 & " + " & ".join(f"thing{i}=s0" for i in range(20000))
    line = one_line_error(capsys, ["solve", run, "--goal", goal], ws)
    assert "unknown object" in line and len(line) < 400


def test_no_error_error(run, ws, capsys):
    planner = _planner_script(ws, "sys.exit(3)\n")
    line = one_line_error(capsys, ["solve", run, "--goal", _goal(run), "--planner", planner], ws)
    assert "error: error" not in line and "exited with code 3" in line


def test_a_killed_play_leaves_no_temp_file_behind(ws):
    import subprocess

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = ws / f".out.h5.{dead.pid}.abc123.tmp"
    stale.write_bytes(b"x" * 1000)
    alive = ws / f".out.h5.{os.getpid()}.def456.tmp"  # a writer still at work keeps its file
    alive.write_bytes(b"x")
    assert main(["play", "--episodes", "1", "--skills", "1-1", "--seed", "3", "--out", str(ws / "out.h5")]) == 0
    assert not stale.exists() and alive.exists()
