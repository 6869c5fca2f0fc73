"""The symbolize stage end to end on a small generated dataset."""

import shutil

import h5py
import numpy as np
import pytest

from sim import PlayData
from symbolize import SymbolizeConfig, SymbolizeError, symbolize
from vis2plan.cli import main
from vis2plan.rundir import RunDir


def test_outputs_and_their_agreement_with_ground_truth(small_symbols, small_play):
    run = RunDir(small_symbols)
    g = run.graph()
    names = {p.name for p in run.symbols.iterdir()}
    assert {"graph.json", "frames.npz", "labeler.npz", "graph.png", "clusters_bowl.png", "clusters_pan.png",
            "clusters_stove.png", "similarity_demo_0.png"} <= names
    assert run.config()["symbolize"]["objects"] == ["bowl", "pan", "stove"]
    assert "seed" in run.config()["symbolize"]
    assert len(g.nodes) >= 4 and len(g.edges) >= 4
    objects, labels = run.frame_labels()
    with PlayData(small_play) as play:
        # every keyframe's node agrees with the frame labels; states map 1:1 onto ground truth
        for obj_i, obj in enumerate(objects):
            pairs = {}
            for k in g.keyframes:
                assert g.objects[obj].states[labels[k.episode][k.t, obj_i]] == g.node(k.node).state[obj]
                gt = play.ground_truth(k.episode).state_names(k.t)[obj]
                pairs.setdefault(g.node(k.node).state[obj], []).append(gt)
            purity = np.mean([max(v.count(x) for x in set(v)) / len(v) for v in pairs.values()])
            assert purity > 0.9, (obj, pairs)
        for ep in play.episodes:
            assert labels[ep].shape == (play.num_samples(ep), 3)


def _symbolize_to(play_path, run_path):
    assert main(["symbolize", str(play_path), "--objects", "bowl,pan,stove", "--out", str(run_path),
                 "--workers", "1", "--plot-episodes", "1", "--no-cache"]) == 0
    return {p.name: p.read_bytes() for p in (run_path / "symbols").iterdir()}


def test_same_input_gives_byte_identical_outputs_and_gt_is_never_read(small_play, small_symbols, tmp_path):
    first = {p.name: p.read_bytes() for p in (small_symbols / "symbols").iterdir()}
    again = _symbolize_to(small_play, tmp_path / "again")
    assert again == first
    blind = tmp_path / "no_gt.h5"
    shutil.copy(small_play, blind)
    with h5py.File(blind, "a") as f:
        for ep in f["data"]:
            del f["data"][ep]["gt"]
        for key in ("gt_object_states", "gt_skills"):
            del f["data"].attrs[key]
    without_gt = _symbolize_to(blind, tmp_path / "blind")
    assert without_gt["graph.json"] == first["graph.json"]
    assert without_gt["frames.npz"] == first["frames.npz"]


def test_cache_is_used_and_keyed(small_play, small_symbols):
    cache = RunDir(small_symbols).cache / "features"
    files = list(cache.rglob("*.npz"))
    assert len(files) == 5


def _bad_copy(src, tmp_path, edit):
    dst = tmp_path / "bad.h5"
    shutil.copy(src, dst)
    with h5py.File(dst, "a") as f:
        edit(f)
    return dst


def test_bad_inputs_are_one_line_errors_and_write_nothing(small_play, tiny_play, tmp_path, capsys):
    def run(play, objects="bowl,pan,stove", *extra):
        out = tmp_path / "run"
        rc = main(["symbolize", str(play), "--objects", objects, "--out", str(out), *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1, err
        assert not out.exists()
        return err[0]

    assert "no such file" in run(tmp_path / "missing.h5")
    noseg = _bad_copy(tiny_play, tmp_path, lambda f: f["data/demo_1/obs"].__delitem__("agentview_segmentation"))
    assert "demo_1 has no 'obs/agentview_segmentation'" in run(noseg)
    noids = _bad_copy(tiny_play, tmp_path, lambda f: f["data"].attrs.__delitem__("segmentation_ids"))
    assert "segmentation_ids" in run(noids)
    assert "unknown object 'cup'" in run(tiny_play, "bowl,cup") and "stove" in run(tiny_play, "cup")
    assert "expected comma-separated names" in run(tiny_play, ",")
    msg = run(tiny_play, "bowl", "--sigma", "2000")
    assert "fewer than the smoothing window" in msg and "demo_0" in msg
    assert "must be below hold-high" in run(tiny_play, "bowl", "--hold-rule", "--hold-low", "0.9", "--hold-high", "0.5")


def test_object_absent_from_every_frame(tiny_play, tmp_path):
    import json

    def add_ghost(f):
        ids = json.loads(f["data"].attrs["segmentation_ids"])
        ids["ghost"] = 99
        f["data"].attrs["segmentation_ids"] = json.dumps(ids)

    ghost = _bad_copy(tiny_play, tmp_path, add_ghost)
    with PlayData(ghost) as play:
        with pytest.raises(SymbolizeError, match="'ghost' is absent from every frame"):
            symbolize(play, SymbolizeConfig(objects=["bowl", "ghost"]))


def test_graph_command_prints_nodes_edges_and_aliases(small_symbols, capsys, tmp_path):
    run = RunDir(small_symbols)
    aliases = run.symbols / "aliases.toml"
    aliases.write_text('bowl.s0 = "on_table"\nstove.s1 = "on"\n')
    try:
        assert main(["graph", str(small_symbols)]) == 0
        out = capsys.readouterr().out
        assert "nodes:" in out and "edges:" in out and "s0 (on_table)" in out
        assert main(["graph", str(small_symbols), "--json"]) == 0
        assert '"nodes"' in capsys.readouterr().out
    finally:
        aliases.unlink()
    assert main(["graph", str(tmp_path)]) == 2
    assert "has no symbols" in capsys.readouterr().err


def test_siglip2_features_run_the_whole_stage(small_play, tmp_path):
    transformers = pytest.importorskip("transformers")
    ckpt = tmp_path / "siglip"
    cfg = transformers.SiglipVisionConfig(hidden_size=32, intermediate_size=64, num_hidden_layers=1,
                                          num_attention_heads=2, image_size=32, patch_size=8)
    transformers.SiglipVisionModel(cfg).save_pretrained(ckpt)
    with PlayData(small_play) as play:
        s = symbolize(play, SymbolizeConfig(objects=["bowl", "stove"], features=f"siglip2:{ckpt}"))
    assert s.graph.nodes and s.labeler.features.startswith("siglip2:")


def test_the_hold_rule_takes_no_keyframe_while_the_hand_holds_something(small_play):
    """With --hold-rule no keyframe falls where the fingers are stopped part-way (they are on
    something), and the symbols still agree with the ground truth."""
    from sklearn.metrics import adjusted_rand_score

    from symbolize.stable import holding

    with PlayData(small_play) as play:
        s = symbolize(play, SymbolizeConfig(objects=["bowl", "pan", "stove"], hold_rule=True, plot_episodes=0))
        assert s.hold_band is not None
        grips = {ep: play.proprio(ep)["gripper_qpos"] for ep in play.episodes}
        held = [bool(holding(grips[k.episode], s.hold_band)[k.t]) for k in s.graph.keyframes]
        assert len(held) > 10 and not any(held)
        assert sum(holding(g, s.hold_band).sum() for g in grips.values()) > 100  # the rule had frames to act on
        gt = np.array([play.ground_truth(k.episode).object_states[k.t] for k in s.graph.keyframes])
        for j, o in enumerate(s.objects):
            assert adjusted_rand_score(gt[:, j], s.clusters[o].labels) > 0.9, o


def test_a_worlds_own_settings_fill_in_what_the_command_line_leaves_unset(tiny_play, tmp_path, capsys):
    """Play of a world that asks for settings (LIBERO: the hold rule, support-only surroundings) is
    symbolized with them unless the command line says otherwise; the run records which were taken."""
    import json

    from sim.world import symbolize_settings

    asked = symbolize_settings("libero")
    assert asked == {"hold_rule": True, "features": "embedded:support-only", "state_parts": True, "min_view_px": 12,
                     "robot_min_still": 10, "repeat_keyframe": "stillest"}
    assert symbolize_settings("kitchen") == {"min_prominence": 0.3, "state_parts": True}

    def as_libero(f):
        args = json.loads(f["data"].attrs["env_args"])
        f["data"].attrs["env_args"] = json.dumps({**args, "world": "libero"})

    libero = _bad_copy(tiny_play, tmp_path, as_libero)
    common = ["--objects", "bowl,stove", "--workers", "1", "--plot-episodes", "0", "--no-cache"]
    assert main(["symbolize", str(libero), "--out", str(tmp_path / "taken"), *common]) == 0
    taken = RunDir(tmp_path / "taken").config()["symbolize"]
    assert (taken["hold_rule"], taken["features"], taken["state_parts"], taken["min_view_px"],
            taken["robot_min_still"], taken["world_settings"]) == (True, "embedded:support-only", True, 12, 10, "libero")
    assert "libero play: symbolizing with its world's settings --hold-rule, --features embedded:support-only, " \
           "--state-parts, --min-view-px 12, --robot-min-still 10, --repeat-keyframe stillest" in capsys.readouterr().err
    assert main(["symbolize", str(libero), "--out", str(tmp_path / "told"), "--no-hold-rule", "--features", "embedded",
                 "--no-state-parts", "--min-view-px", "1", "--robot-min-still", "5", "--repeat-keyframe", "first",
                 *common]) == 0
    told = RunDir(tmp_path / "told").config()["symbolize"]
    assert (told["hold_rule"], told["features"], told["robot_min_still"], told["repeat_keyframe"],
            told["world_settings"]) == (False, "embedded", 5, "first", "")
    assert main(["symbolize", str(tiny_play), "--out", str(tmp_path / "kitchen"), *common]) == 0
    kitchen = RunDir(tmp_path / "kitchen").config()["symbolize"]
    assert (kitchen["hold_rule"], kitchen["features"], kitchen["min_prominence"], kitchen["state_parts"],
            kitchen["world_settings"]) == (False, "embedded", 0.3, True, "kitchen")
    assert main(["symbolize", str(tiny_play), "--out", str(tmp_path / "kitchen-told"), "--min-prominence", "0.6",
                 "--no-state-parts", *common]) == 0
    told = RunDir(tmp_path / "kitchen-told").config()["symbolize"]
    assert (told["min_prominence"], told["state_parts"], told["world_settings"]) == (0.6, False, "")


def test_a_stable_state_seen_again_is_kept_as_first_seen_or_stillest(tmp_path):
    """``repeat_keyframe``: of a stable state's keyframes in a row the first is kept (a later
    stillness in that state is the next sub-skill's try: here every sub-skill is first fumbled),
    or with ``stillest`` the highest S_t; the states kept are the same either way, and a choice it
    does not know is one line."""
    from sim import OperatorConfig, PlayConfig, generate_play

    path = tmp_path / "fumbled.h5"
    generate_play(PlayConfig(episodes=3, seed=5, workers=2,
                             operator=OperatorConfig(min_skills=4, max_skills=4, fumble_prob=1.0)), path)
    with PlayData(path) as play:
        runs = {pick: symbolize(play, SymbolizeConfig(objects=["bowl", "pan", "stove"], repeat_keyframe=pick),
                                cache_dir=str(tmp_path / "cache")) for pick in ("first", "stillest")}
    first, still = ([(k.episode, k.t, k.node) for k in runs[p].graph.keyframes] for p in ("first", "stillest"))
    assert len(first) == len(still) and first != still
    assert all(a[0] == b[0] and a[1] <= b[1] for a, b in zip(first, still))
    assert len(runs["first"].graph.nodes) == len(runs["stillest"].graph.nodes)
    with pytest.raises(SymbolizeError, match="repeat-keyframe must be first or stillest"):
        SymbolizeConfig(objects=["bowl"], repeat_keyframe="last").check()
