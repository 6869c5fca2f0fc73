import json
import os
import sys

import pytest

import planners.solver as solve_mod
from pddl_out import encode
from planners import GraphIndex, PlannerError, check_planner, read_ipc_plan, solve
from vis2plan.cli import main
from vis2plan.rundir import RunDir

PYPERPLAN_CMD = "cmd:\"sh -c '{py} -m pyperplan {{domain}} {{problem}} && mv {{problem}}.soln {{plan}}'\"".format(
    py=sys.executable)


@pytest.fixture(scope="module")
def graph(small_symbols):
    return RunDir(small_symbols).graph()


def _far_pair(graph):
    index = GraphIndex(graph)
    best = None
    for a in graph.nodes:
        for b in graph.nodes:
            r = index.astar(index.index[a.id], b.state)
            if r.path and (best is None or len(r.path) > best[2]):
                best = (a.state, b.state, len(r.path))
    return best[0], best[1]


@pytest.mark.parametrize("planner", ["astar", "fast-downward", "fast-downward-opt", "pyperplan", PYPERPLAN_CMD])
@pytest.mark.parametrize("encoding", ["graph", "factored"])
def test_every_planner_returns_a_validated_plan(graph, planner, encoding):
    init, goal = _far_pair(graph)
    r = solve(graph, encoding, init, goal, planner, timeout=60)
    assert r.status == "solved", r.message
    assert r.valid is True and len(r.validated_by) == 2
    assert all(r.plan[-1].state[o] == s for o, s in goal.items())
    d = r.to_dict()
    assert {"planner", "encoding", "status", "length", "time_s", "plan", "message"} <= set(d)
    assert {"action", "state", "observed"} <= set(d["plan"][0])
    if encoding == "graph":
        assert all(s.observed and s.node for s in r.plan)


@pytest.mark.slow
def test_astar_and_fast_downward_opt_agree_on_every_pair(graph):
    """Acceptance: every ordered pair of nodes, graph encoding, same plan length; all plans valid."""
    index = GraphIndex(graph)
    checked = 0
    for a in graph.nodes:
        for b in graph.nodes:
            if a.id == b.id:
                continue
            enc = encode(graph, "graph", a.state, b.state)
            ra = solve(graph, "graph", a.state, b.state, "astar", encoded=enc, index=index)
            rf = solve(graph, "graph", a.state, b.state, "fast-downward-opt", encoded=enc, index=index)
            assert ra.status == rf.status, (a.id, b.id, rf.message)
            if ra.solved:
                assert ra.length == rf.length and ra.valid and rf.valid, (a.id, b.id)
                checked += 1
    assert checked > 10


def test_unsolvable_goals_say_why(graph):
    index = GraphIndex(graph)
    init = graph.nodes[0].state
    # a combination of states that no node has
    objs = list(graph.objects)
    combos = {tuple(n.state[o] for o in objs[:2]) for n in graph.nodes}
    missing = next(((x, y) for x in graph.objects[objs[0]].states for y in graph.objects[objs[1]].states
                    if (x, y) not in combos), None)
    if missing is None:
        pytest.skip("this small graph shows every combination of its first two objects")
    goal = {objs[0]: missing[0], objs[1]: missing[1]}
    for planner in ("astar", "pyperplan"):
        r = solve(graph, "graph", init, goal, planner, index=index)
        assert r.status == "unsolvable" and "no observed state has" in r.message


def test_bad_planner_requests():
    with pytest.raises(PlannerError, match="unknown planner 'lama'"):
        check_planner("lama")
    with pytest.raises(PlannerError, match="lacks {plan}"):
        check_planner('cmd:"planner {domain} {problem}"')
    with pytest.raises(PlannerError, match="bad placeholder"):
        check_planner('cmd:"planner {domain} {problem} {plan} {cost}"')
    with pytest.raises(PlannerError, match="No closing quotation"):
        check_planner("cmd:planner '{domain} {problem} {plan}")


def test_command_planners_failing_timing_out_or_missing(graph, tmp_path):
    init, goal = _far_pair(graph)
    r = solve(graph, "graph", init, goal, 'cmd:"sh -c \'sleep 5; true {domain} {problem} {plan}\'"', timeout=0.5)
    assert r.status == "timeout" and "timed out" in r.message
    r = solve(graph, "graph", init, goal, 'cmd:"sh -c \'exit 3; {domain} {problem} {plan}\'"')
    assert r.status == "error" and "exited with code 3" in r.message
    fake = tmp_path / "fake_planner.sh"
    fake.write_text('echo "(fly)" > "$3"\n')
    r = solve(graph, "graph", init, goal, f"cmd:sh {fake} {{domain}} {{problem}} {{plan}}")
    assert r.status == "invalid" and "'fly'" in r.message and r.valid is False
    with pytest.raises(PlannerError, match="not found"):
        solve(graph, "graph", init, goal, "cmd:no-such-planner-xyz {domain} {problem} {plan}")


def test_pyperplan_time_limit_is_enforced(graph, monkeypatch):
    import time

    def slow(*args, **kwargs):
        time.sleep(10)

    monkeypatch.setattr(solve_mod, "_run_up", slow)
    init, goal = _far_pair(graph)
    t0 = time.perf_counter()
    r = solve(graph, "graph", init, goal, "pyperplan", timeout=0.5)
    assert r.status == "timeout" and time.perf_counter() - t0 < 5


def test_ipc_plan_reading():
    text = "(bowl_s0_to_s1 )\n; cost = 1 (unit cost)\n\n0.000: (stove_off_to_on)  [1]\n"
    assert read_ipc_plan(text) == ["bowl_s0_to_s1", "stove_off_to_on"]


def test_solve_and_compare_commands(small_symbols, capsys):
    run = RunDir(small_symbols)
    g = run.graph()
    init, goal = _far_pair(g)
    expr = " & ".join(f"{o}={s}" for o, s in goal.items())
    init_expr = " & ".join(f"{o}={s}" for o, s in init.items())
    assert main(["solve", str(small_symbols), "--goal", expr, "--init", init_expr, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "solved" and out["planner"] == "astar" and out["valid"] is True
    assert (run.plans / "solve_astar_graph.json").exists()
    assert main(["solve", str(small_symbols), "--goal", expr, "--planner", "nope"]) == 2
    assert "unknown planner" in capsys.readouterr().err
    assert main(["compare", str(small_symbols), "--goal", expr, "--init", init_expr,
                 "--planners", "astar,pyperplan", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert len(rows) == 4
    for r in rows:
        assert {"planner", "encoding", "init", "goal", "status", "length", "time_s", "valid", "same_as_astar"} <= set(r)
        assert r["valid"] and r["same_as_astar"]
    assert (run.plans / "compare.png").stat().st_size > 5000


def _leftovers(marker: str) -> list:
    import psutil

    out = []
    for p in psutil.process_iter(["cmdline"]):
        try:
            if marker in " ".join(p.info["cmdline"] or []) and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.Error:
            pass
    return out


def test_no_planner_process_outlives_its_timeout(graph):
    import time

    init, goal = _far_pair(graph)
    # sh starts a background sleep and waits on another: both must go when the planner is stopped
    marker = f"{300 + os.getpid() % 97}.{time.time_ns() % 10 ** 6}"
    t0 = time.perf_counter()
    r = solve(graph, "graph", init, goal,
              f"cmd:sh -c 'sleep {marker} & sleep {marker}; true {{domain}} {{problem}} {{plan}}'", timeout=1)
    assert r.status == "timeout" and time.perf_counter() - t0 < 10
    time.sleep(0.2)
    assert _leftovers(marker) == []
    # a planner that finishes but leaves a background child behind: the child goes too
    marker2 = marker + "1"
    r = solve(graph, "graph", init, goal, f"cmd:sh -c 'sleep {marker2} & exit 3; {{domain}} {{problem}} {{plan}}'")
    assert r.status == "error"
    time.sleep(0.2)
    assert _leftovers(marker2) == []


def test_up_planners_leave_no_child_processes(graph):
    import psutil

    def live():
        return {c.pid for c in psutil.Process().children(recursive=True) if c.status() != psutil.STATUS_ZOMBIE}

    before = live()  # e.g. multiprocessing's resource tracker, from earlier tests
    init, goal = _far_pair(graph)
    for planner in ("fast-downward", "pyperplan"):
        r = solve(graph, "graph", init, goal, planner, timeout=30)
        assert r.solved and r.valid
    assert live() - before == set()


def test_plan_files_are_read_strictly():
    from planners import PlanFileError

    assert read_ipc_plan("; only a comment\n\n") == []
    for bad in ("hello world\n", "(a) (b)\n", "(a)\nnot an action\n"):
        with pytest.raises(PlanFileError, match="not an action"):
            read_ipc_plan(bad)


def test_planner_lists_split_outside_quotes_and_brackets():
    from planners import split_planners

    fd = 'cmd:"python fd.py {domain} {problem} --search lazy_greedy([ff()], preferred=[ff()]) {plan}"'
    assert split_planners(f"astar,{fd}, pyperplan") == ["astar", fd, "pyperplan"]
    assert split_planners("astar,,fast-downward") == ["astar", "fast-downward"]
