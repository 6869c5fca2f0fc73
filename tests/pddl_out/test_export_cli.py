import pytest

from pddl_out import write_image
from sim import PlayData
from vis2plan.cli import main
from vis2plan.rundir import RunDir


def _lines(capsys):
    out = capsys.readouterr()
    return out.out, [ln for ln in out.err.splitlines() if ln.strip()]


def test_export_writes_both_encodings_and_explains(small_symbols, capsys, tmp_path):
    g = RunDir(small_symbols).graph()
    goal = " & ".join(f"{o}={s}" for o, s in list(g.nodes[-1].state.items())[:1])
    assert main(["export", str(small_symbols), "--goal", goal]) == 0
    out, _ = _lines(capsys)
    assert (small_symbols / "pddl" / "domain.pddl").exists() and "graph encoding" in out
    assert main(["export", str(small_symbols), "--goal", goal, "--encoding", "factored", "--explain",
                 "--out", str(tmp_path / "f")]) == 0
    out, _ = _lines(capsys)
    assert "transitions" in out and "episodes" in out and "state combination(s) the data never showed" in out
    assert (tmp_path / "f" / "problem.pddl").read_text().count("(:goal") == 1
    assert "export" in RunDir(small_symbols).config()


@pytest.mark.parametrize("args, needle", [
    (["--goal", "cup=s0"], "unknown object 'cup'"),
    (["--goal", "bowl=s9"], "bowl has no state 's9'"),
    (["--goal", "bowl="], "malformed goal"),
    (["--goal", "bowl=s0 & bowl=s1"], "contradicts itself"),
    (["--goal", "bowl=s0", "--init", "n999"], "no such node"),
    (["--goal", "bowl=s0", "--init", "bowl=s0"], "leaves out"),
    (["--goal", "bowl=s0", "--init", "demo_99:3"], "no episode 'demo_99'"),
    (["--goal", "bowl=s0", "--encoding", "lifted"], "invalid choice"),
    (["--goal-image", "/nonexistent.png"], "no such file"),
])
def test_bad_input_is_one_line(small_symbols, capsys, args, needle, tmp_path):
    before = sorted(p.name for p in small_symbols.iterdir())
    rc = main(["export", str(small_symbols), "--out", str(tmp_path / "x"), *args])
    _, err = _lines(capsys)
    assert rc == 2 and len(err) == 1 and needle in err[0], err
    assert not (tmp_path / "x").exists()
    assert sorted(p.name for p in small_symbols.iterdir()) == before


def test_run_without_symbols(tmp_path, capsys):
    assert main(["export", str(tmp_path), "--goal", "bowl=s0"]) == 2
    _, err = _lines(capsys)
    assert "has no symbols" in err[0]


def test_goal_images_with_and_without_segmentation(small_symbols, small_play, tmp_path, capsys):
    run = RunDir(small_symbols)
    objects, labels = run.frame_labels()
    g = run.graph()
    kf = g.keyframes[len(g.keyframes) // 2]
    expected = g.node(kf.node).state
    with PlayData(small_play) as play:
        rgb, seg = play.image(kf.episode, kf.t), play.segmentation(kf.episode, slice(kf.t, kf.t + 1))[0]
    write_image(tmp_path / "with_seg.png", rgb, seg)
    write_image(tmp_path / "plain.png", rgb)
    from vis2plan.context import RunContext
    res = RunContext(run).resolver
    assert res.from_image(tmp_path / "with_seg.png") == expected
    assert res.from_image(tmp_path / "plain.png") == expected  # masks learned from the dataset
    assert main(["export", str(small_symbols), "--goal-image", str(tmp_path / "plain.png"),
                 "--init", f"{kf.episode}:{kf.t}", "--out", str(tmp_path / "p")]) == 0
    small = tmp_path / "small.png"
    write_image(small, rgb[::2, ::2].copy())
    assert main(["export", str(small_symbols), "--goal-image", str(small)]) == 2
    _, err = _lines(capsys)
    assert "64x64" in err[-1] and "128x128" in err[-1]
