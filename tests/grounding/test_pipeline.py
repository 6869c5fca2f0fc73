"""Training (briefly), grounding and the plan command on the small generated run."""

import json

import numpy as np
import pytest

from grounding import FrameStore, Grounder, GroundingError, gsr_graph
from planners import GraphIndex
from sim import PlayData
from vis2plan.cli import main
from vis2plan.rundir import RunDir


@pytest.fixture(scope="module")
def trained(small_symbols, small_play):
    """Train both modules through the command line (few steps) and load them."""
    assert main(["train", str(small_symbols), "--what", "predictor,reachability", "--steps", "500",
                 "--batch", "128"]) == 0
    run = RunDir(small_symbols)
    play = PlayData(small_play)
    store = FrameStore.load(play, 48, run.cache)
    return run, play, store, run.grounding_models()


def test_training_learns_something_and_reports_held_out_metrics(trained):
    run, play, store, models = trained
    m = json.loads((run.models / "metrics.json").read_text())
    n_nodes = len(run.graph().nodes)
    assert m["predictor"]["top1"] > 1.5 / n_nodes and m["predictor"]["top3"] >= m["predictor"]["top1"]
    assert m["reachability"]["val_auc"] > 0.6
    assert m["reachability"]["delta"] <= m["reachability"]["delta_quantile"] <= m["reachability"]["positives_median"]
    assert (run.models / "loss_curves.png").stat().st_size > 5000


def test_visual_plan_follows_the_symbolic_plan(trained):
    run, play, store, models = trained
    g = run.graph()
    grounder = Grounder(g, store, models)
    index = GraphIndex(g)
    kf = g.keyframes[0]
    far = max(g.nodes, key=lambda n: len(index.astar(index.index[kf.node], n.state).path or []))
    vp = grounder.plan(play.image(kf.episode, kf.t), far.state, current_node=kf.node)
    path = [index.ids[i] for i in index.astar(index.index[kf.node], far.state).path]
    assert vp.nodes == path[1:]
    assert [s.node for s in vp.subgoals] == vp.nodes
    kf_nodes = {(k.episode, k.t): k.node for k in g.keyframes}
    for s in vp.subgoals:
        assert kf_nodes[(s.episode, s.t)] == s.node  # every subgoal is a real frame of its node
    d = vp.to_dict(g)
    assert {"symbolic", "subgoals", "delta", "time_s"} <= set(d)
    assert {"node", "episode", "t", "reachability"} <= set(d["subgoals"][0])
    # already there: nothing to do
    assert grounder.plan(play.image(kf.episode, kf.t), g.node(kf.node).state, current_node=kf.node).subgoals == []


def test_a_goal_with_no_frames_to_ground_it(trained):
    run, play, store, models = trained
    g = run.graph()
    grounder = Grounder(g, store, models, exclude_episodes=set(store.episodes))
    kf = g.keyframes[0]
    other = next(n for n in g.nodes if n.id != kf.node)
    with pytest.raises(GroundingError, match="no dataset frames to ground it"):
        grounder.plan(play.image(kf.episode, kf.t), other.state, current_node=kf.node)
    with pytest.raises(GroundingError, match="RGB uint8 image"):
        grounder.plan(np.zeros((128, 128), np.uint8), other.state)


def test_gsr_finds_a_frame_path(trained):
    run, play, store, models = trained
    fg = gsr_graph(store, models, stride=8)
    a, b = store.images[0], store.images[len(store.images) // 2]
    fp = fg.plan(a, b)
    assert fp.found and fp.subgoals


def test_plan_command_writes_json_and_strip(trained, capsys, tmp_path):
    run, play, store, models = trained
    g = run.graph()
    kf = g.keyframes[0]
    goal = " & ".join(f"{o}={s}" for o, s in g.nodes[-1].state.items())
    assert main(["plan", str(run.path), "--from", f"{kf.episode}:{kf.t}", "--goal", goal, "--json",
                 "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"symbolic", "subgoals", "delta", "time_s"} <= set(out)
    assert (tmp_path / "plan_vis2plan.png").stat().st_size > 5000
    for method in ("gsr", "uvd"):
        assert main(["plan", str(run.path), "--from", f"{kf.episode}:{kf.t}", "--goal", goal, "--method", method,
                     "--out", str(tmp_path)]) in (0, 1)
    capsys.readouterr()


def test_plan_bad_inputs(trained, capsys, tmp_path):
    run, play, store, models = trained
    from pddl_out import write_image
    small = tmp_path / "small.png"
    write_image(small, np.zeros((64, 64, 3), np.uint8))
    assert main(["plan", str(run.path), "--from", str(small), "--goal", "bowl=s0"]) == 2
    assert "64x64" in capsys.readouterr().err
    bare = tmp_path / "bare_run"
    bare.mkdir()
    (bare / "symbols").mkdir()
    for f in ("graph.json", "frames.npz", "labeler.npz"):
        (bare / "symbols" / f).write_bytes((run.symbols / f).read_bytes())
    (bare / "config.toml").write_text((run.path / "config.toml").read_text())
    assert main(["plan", str(bare), "--from", "demo_0:0", "--goal", "bowl=s0"]) == 2
    assert "no trained predictor" in capsys.readouterr().err


def test_plan_never_grounds_an_invalid_or_late_plan(trained, capsys, tmp_path):
    """A planner that writes a wrong plan, or hangs past --timeout, fails the plan command in one
    line (no visual plan to a state that is not the goal, no minutes of waiting)."""
    import sys
    import time

    run, play, store, models = trained
    g = run.graph()
    kf = g.keyframes[0]
    target = next(n for n in reversed(g.nodes) if n.id != kf.node)
    goal = " & ".join(f"{o}={s}" for o, s in target.state.items())
    script = tmp_path / "planner.py"
    for body, needle in (("open(sys.argv[3], 'w').write('')\n", "invalid"),
                         ("import time; time.sleep(60)\n", "timed out")):
        script.write_text("import sys\n" + body)
        planner = f"cmd:{sys.executable} {script} {{domain}} {{problem}} {{plan}}"
        capsys.readouterr()
        t0 = time.perf_counter()
        code = main(["plan", str(run.path), "--from", f"{kf.episode}:{kf.t}", "--goal", goal, "--planner", planner,
                     "--timeout", "1", "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and needle in err[0] and time.perf_counter() - t0 < 30
        assert not (tmp_path / "out").exists()
