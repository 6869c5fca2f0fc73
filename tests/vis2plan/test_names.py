"""Object, state and alias names with path separators, dots, spaces, unicode, PDDL keywords and
control characters: every artifact stays inside the run directory and every PDDL file parses
(with unified-planning's reader and the ``pddl`` package), or the name is refused in one line."""

from __future__ import annotations

import hashlib
import json
import random
import re
import shutil
from pathlib import Path

import h5py
import pytest
import tomlkit
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from pddl_out import encode
from planners import synthetic_graph
from sim.names import BadNameError, check_name, file_part
from symbolize.graph import Keyframe, Node, ObjectInfo, SymbolicGraph
from vis2plan.cli import main
from vis2plan.rundir import RunDir, RunError

NASTY = ["../../../../../pwned", "a/b", "/etc/passwd", ".", "..", ".hidden", "define", "and", "not", "either",
         "object", "domain", "problem", "state", "in", "thing", "value", "node", " spaced name ", "a b", "a_b",
         "Bowl", "BOWL", "bowl", "φλιτζάνι", "日本の鍋", "emoji 🍳", "semi;colon", "paren(s)", "quote'\"", "-dash",
         "9lives", "%2E%2E", "back\\slash", "tab\there", "new\nline", "nul\x00", "bell\x07", ""]


def names(min_size=1):
    return st.one_of(st.sampled_from(NASTY), st.text(min_size=min_size, max_size=12))


def parses(domain: str, problem: str, tmp: Path) -> None:
    """Both files parse with unified-planning's PDDL reader and with the ``pddl`` package."""
    import pddl
    from unified_planning.io import PDDLReader

    d, p = tmp / "d.pddl", tmp / "p.pddl"
    d.write_text(domain)
    p.write_text(problem)
    PDDLReader().parse_problem(str(d), str(p))
    pddl.parse_domain(d)
    pddl.parse_problem(p)


def tree(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): "dir" if p.is_dir() else hashlib.sha1(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*"))}


def _graph(objects: list[str], states: list[list[str]]) -> SymbolicGraph:
    """A synthetic graph with the given object and state names."""
    k = max(len(s) for s in states)
    g = synthetic_graph(min(12, k ** len(objects)), states=k, objects=len(objects), seed=3)
    old_objs = list(g.objects)
    ren = {o: n for o, n in zip(old_objs, objects)}
    st_ren = {o: {f"s{k}": states[i][k % len(states[i])] for k in range(len(g.objects[o].states))}
              for i, o in enumerate(old_objs)}
    nodes, seen = [], {}
    for n in g.nodes:
        state = {ren[o]: st_ren[o][s] for o, s in n.state.items()}
        key = tuple(state.items())
        if key not in seen:
            seen[key] = f"n{len(seen)}"
            nodes.append(Node(seen[key], state, 1))
    by_old = {n.id: seen[tuple({ren[o]: st_ren[o][s] for o, s in n.state.items()}.items())] for n in g.nodes}
    from symbolize.graph import Edge

    edges = {}
    for e in g.edges:
        a, b = by_old[e.src], by_old[e.dst]
        if a != b:
            edges[(a, b)] = Edge(a, b, 1, 1)
    objs = {ren[o]: ObjectInfo(list(dict.fromkeys(st_ren[o].values()))) for o in old_objs}
    return SymbolicGraph(objs, nodes, list(edges.values()), [Keyframe("demo_0", 0, nodes[0].id)])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(objects=st.lists(names(), min_size=2, max_size=3, unique=True),
       states=st.lists(st.lists(names(), min_size=2, max_size=3, unique=True), min_size=3, max_size=3),
       alias=names(), alias_obj=st.integers(0, 2))
# PDDL keywords as an object's and as a state's name (found by hypothesis, kept as fixed cases)
@example(objects=["../../../../../pwned", "object"], states=[["../../../../../pwned", "a/b"]] * 3,
         alias="../../../../../pwned", alias_obj=0)
@example(objects=["../../../../../pwned", "a/b"],
         states=[["../../../../../pwned", "a/b"], ["../../../../../pwned", "object"], ["../../../../../pwned", "a/b"]],
         alias="../../../../../pwned", alias_obj=0)
def test_any_names_stay_inside_the_run_and_give_parseable_pddl(objects, states, alias, alias_obj, tmp_path_factory):
    ws = tmp_path_factory.mktemp("ws")
    run_dir = ws / "runs" / "r"
    try:
        for o in objects:
            check_name(o)
        for ss in states:
            for s in ss:
                check_name(s, "state name")
    except BadNameError as e:
        assert "\n" not in str(e) and len(str(e)) < 300
        return  # refused in one line
    g = _graph(objects, states[: len(objects)])
    g.check()
    run = RunDir(run_dir, create=True)
    o = objects[alias_obj % len(objects)]
    doc = tomlkit.document()
    doc[o] = {g.objects[o].states[0]: alias}
    run.symbols.mkdir()
    (run.symbols / "aliases.toml").write_text(tomlkit.dumps(doc))
    try:
        aliases = run.aliases()
    except RunError as e:
        assert "\n" not in str(e)
        aliases = {}
    pictures = {f"clusters_{file_part(x)}.png": b"png" for x in objects}
    run.replace_folder("symbols", {"graph.json": g.to_json(), **pictures}, keep=("aliases.toml",))
    assert sorted(p.name for p in run.symbols.iterdir()) == sorted(["graph.json", "aliases.toml", *pictures])
    assert RunDir(run_dir).graph().to_json() == g.to_json()
    for encoding in ("graph", "factored"):
        init, goal = dict(g.nodes[0].state), dict(g.nodes[-1].state)
        try:
            enc = encode(g, encoding, init, goal, aliases)
        except Exception as e:  # only the documented one-line refusal (two states, one alias)
            assert "both get the PDDL name" in str(e), e
            return
        files = {"domain.pddl": enc.domain_text(), "problem.pddl": enc.problem_text()}
        out = run.replace_folder("pddl", files)
        assert out == run_dir / "pddl"
        parses(files["domain.pddl"], files["problem.pddl"], ws)
    # nothing was written outside the run directory
    assert {p.name for p in ws.iterdir()} == {"runs", "d.pddl", "p.pddl"}
    assert [p.name for p in (ws / "runs").iterdir()] == ["r"]


@pytest.mark.parametrize("bad", ["../x.png", "/tmp/x.png", "a/../../x", ".hidden", "", "sub/.x"])
def test_run_folders_take_plain_names_only(bad, tmp_path):
    run = RunDir(tmp_path / "r", create=True)
    with pytest.raises(RunError, match="plain file name"):
        run.replace_folder("pddl", {bad: "x"})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"] and not (tmp_path / "r" / "pddl").exists()


@given(st.text(max_size=30))
def test_file_parts_are_one_safe_component(name):
    part = file_part(name)
    assert "/" not in part and "\\" not in part and part not in (".", "..") and not part.startswith(".")
    assert all(c.isascii() and (c.isalnum() or c in "_-%") for c in part)


def test_file_parts_are_injective():
    seen = {}
    for n in NASTY + ["a%2Fb", "a/b", "a%252Fb"]:
        seen.setdefault(file_part(n), set()).add(n)
    assert all(len(v) == 1 for v in seen.values())


# ----------------------------------------------------------------------------------- end to end
def _rename(src: Path, dst: Path, mapping: dict[str, str]) -> None:
    shutil.copy(src, dst)
    with h5py.File(dst, "a") as f:
        ids = json.loads(f["data"].attrs["segmentation_ids"])
        f["data"].attrs["segmentation_ids"] = json.dumps({mapping.get(k, k): v for k, v in ids.items()})


def _nasty_set(seed: int) -> list[str]:
    rng = random.Random(seed)
    usable = [n for n in NASTY if n and not any(ord(c) < 32 for c in n)]
    return rng.sample(usable, 3)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [None, 0, 1])
def test_pipeline_with_nasty_object_names(seed, tiny_play, tmp_path, capsys):
    """symbolize, aliases, export (both encodings), solve and graph on a dataset whose objects have
    nasty names: nothing lands outside the run, the PDDL parses, the plan is solved."""
    new = ["bowl", "../../../../../pwned", "stove"] if seed is None else \
        ["φλιτζάνι", "a b", "define"] if seed == 0 else _nasty_set(seed)
    ws = tmp_path / "a" / "b"
    ws.mkdir(parents=True)
    (tmp_path / "user.txt").write_text("mine")
    play = tmp_path / "nasty.h5"
    _rename(tiny_play, play, dict(zip(["bowl", "pan", "stove"], new)))
    before = tree(tmp_path)
    run = ws / "c" / "run"
    assert main(["symbolize", str(play), "--objects", ",".join(new), "--out", str(run), "--workers", "1",
                 "--plot-episodes", "1"]) == 0
    g = RunDir(run).graph()
    assert list(g.objects) == new
    doc = tomlkit.document()
    doc[new[0]] = {g.objects[new[0]].states[0]: "define", g.objects[new[0]].states[-1]: "../up and away"}
    (run / "symbols" / "aliases.toml").write_text(tomlkit.dumps(doc))
    # the goal as an image of a dataset frame (with its segmentation beside it), so every name
    # is used, and as text where the goal language can spell the names
    from pddl_out.states import write_image
    from sim import PlayData

    kf = g.keyframes[-1]
    with PlayData(play) as p:
        write_image(tmp_path / "goal.png", p.image(kf.episode, kf.t), p.segmentation(kf.episode, slice(kf.t, kf.t + 1))[0])
    spellable = [o for o in new if re.fullmatch(r"(?!(and|is)\b)[A-Za-z_][A-Za-z0-9_\-]*", o, re.I)]
    text = " & ".join(f"{o}={g.node(kf.node).state[o]}" for o in spellable)
    init = g.nodes[0].id
    for encoding in ("graph", "factored"):
        for goal in (["--goal-image", str(tmp_path / "goal.png")], ["--goal", text] if text else None):
            if goal is None:
                continue
            assert main(["export", str(run), "--init", init, "--encoding", encoding] + goal) == 0
            parses((run / "pddl" / "domain.pddl").read_text(), (run / "pddl" / "problem.pddl").read_text(), tmp_path)
            assert main(["solve", str(run), "--init", init, "--encoding", encoding, "--planner", "pyperplan"]
                        + goal) in (0, 1)
    assert main(["graph", str(run)]) == 0
    capsys.readouterr()
    # everything new is inside the run directory
    after = tree(tmp_path)
    new_files = {k for k in after if k not in before}
    outside = {"a", "a/b", "a/b/c", "d.pddl", "p.pddl", "goal.png", "goal.seg.png"}
    assert all(k.startswith("a/b/c/run") or k in outside for k in new_files), \
        sorted(k for k in new_files if not k.startswith("a/b/c/run"))
    assert {k: v for k, v in after.items() if k in before} == before
    assert not list(tmp_path.rglob("pwned*"))
