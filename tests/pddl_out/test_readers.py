"""The emitted PDDL is read by unified-planning (round trip), pyperplan, Fast Downward's translator
and the ``pddl`` package, for both encodings of a generated run."""

import subprocess
import sys

import pytest

from pddl_out import encode
from vis2plan.rundir import RunDir


@pytest.fixture(scope="module", params=["graph", "factored"])
def written(request, small_symbols, tmp_path_factory):
    g = RunDir(small_symbols).graph()
    init = g.node(g.keyframes[0].node).state
    target = g.nodes[-1].state
    goal = {o: target[o] for o in list(target)[:2]}
    enc = encode(g, request.param, init, goal)
    d = tmp_path_factory.mktemp(request.param)
    (d / "domain.pddl").write_text(enc.domain_text())
    (d / "problem.pddl").write_text(enc.problem_text())
    return enc, d / "domain.pddl", d / "problem.pddl"


def test_unified_planning_reads_an_equivalent_problem(written):
    from unified_planning.io import PDDLReader

    enc, d, p = written
    back = PDDLReader().parse_problem(str(d), str(p))
    orig = enc.problem

    def actions(prob):
        def flat(conds):
            return sorted(str(x) for c in conds for x in (c.args if c.is_and() else [c]))

        return {a.name: (flat(a.preconditions), sorted(map(str, a.effects))) for a in prob.actions}

    assert actions(back) == actions(orig)
    assert sorted(f.name for f in back.fluents) == sorted(f.name for f in orig.fluents)
    true_init = lambda prob: sorted(str(k) for k, v in prob.initial_values.items() if v.is_true())  # noqa: E731
    assert true_init(back) == true_init(orig)
    flat = lambda goals: sorted(str(a) for g in goals for a in (g.args if g.is_and() else [g]))  # noqa: E731
    assert flat(back.goals) == flat(orig.goals)


def test_pyperplan_parses_and_grounds(written):
    from pyperplan import grounding
    from pyperplan.pddl.parser import Parser

    _, d, p = written
    parser = Parser(str(d), str(p))
    task = grounding.ground(parser.parse_problem(parser.parse_domain()))
    assert task.operators


def test_fast_downward_translator_accepts_it(written, tmp_path):
    _, d, p = written
    r = subprocess.run([sys.executable, "-m", "fast_downward.translate", str(d), str(p),
                        "--sas-file", str(tmp_path / "out.sas")], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "out.sas").read_text().startswith("begin_version")


def test_pddl_package_parses_it(written):
    from pddl import parse_domain, parse_problem

    _, d, p = written
    dom = parse_domain(str(d))
    prob = parse_problem(str(p))
    assert dom.actions and prob.goal is not None
