"""The planners stage's entry point: :func:`solve` with A* or any PDDL planner, validated.

Planners: ``astar`` (in-process, on the graph or on the factored model), ``fast-downward``
(LAMA-first), ``fast-downward-opt`` (A* with LM-cut) and ``pyperplan`` through unified-planning's
``OneshotPlanner``, and ``cmd:"TEMPLATE"``: any planner command with ``{domain}``, ``{problem}``
and ``{plan}`` placeholders that writes an IPC-format plan file.

Every plan is replayed on the graph (graph encoding) or the factored model (factored encoding)
and checked by unified-planning's sequential plan validator on the PDDL problem.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import tempfile
import time
from pathlib import Path

from pddl_out.encoding import Encoded, EncodeError, Step, encode
from pddl_out.goal import describe
from planners.astar import GraphIndex, astar_factored
from planners.request import PlannerError, check_timeout
from planners.result import PlanResult, PlanStep
from symbolize.graph import SymbolicGraph

UP_PLANNERS = {"fast-downward": "fast-downward", "fast-downward-opt": "fast-downward-opt", "pyperplan": "pyperplan"}


def _template(name: str) -> str:
    t = name[4:].strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":  # cmd:"..." as typed in a shell
        t = t[1:-1]
    return t


def check_planner(name: str) -> None:
    """Reject an unknown planner or a broken ``cmd:`` template before anything runs."""
    if name in PLANNERS:
        return
    if name.startswith("cmd:"):
        template = _template(name)
        if not template:
            raise PlannerError('cmd: needs a command template, e.g. cmd:"my-planner {domain} {problem} {plan}"')
        try:
            template.format(domain="d", problem="p", plan="x")
        except (KeyError, IndexError, ValueError) as e:
            raise PlannerError(f"broken planner template {template!r}: bad placeholder {e}; "
                               "use {domain}, {problem} and {plan}") from None
        missing = [p for p in ("{domain}", "{problem}", "{plan}") if p not in template]
        if missing:
            raise PlannerError(f"broken planner template {template!r}: it lacks {', '.join(missing)}")
        try:
            shlex.split(template)
        except ValueError as e:
            raise PlannerError(f"broken planner template {template!r}: {e}") from None
        return
    raise PlannerError(f"unknown planner {name!r}; planners are {', '.join(PLANNERS)} or cmd:\"TEMPLATE\"")


# ------------------------------------------------------------------------------------ running
def _run_up_in_child(name: str, enc: Encoded, timeout: float):
    """pyperplan ignores unified-planning's timeout; run it in a forked child and stop it at the limit."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def child():
        try:
            status, steps, message = _run_up(name, enc, None)
            send.send((status, [s.action for s in steps] if steps is not None else None, message))
        except BaseException as e:  # report, never hang the parent
            send.send(("error", None, f"{name} crashed: {e}"))

    proc = ctx.Process(target=child, daemon=True)
    proc.start()
    send.close()
    ready = recv.poll(timeout)
    if not ready:
        proc.kill()
        proc.join()
        return "timeout", None, f"{name} timed out after {timeout:g} s"
    try:
        status, names, message = recv.recv()
    except EOFError:
        proc.join()
        return "error", None, f"{name} crashed (exit code {proc.exitcode})"
    proc.join()
    return status, ([enc.steps[n] for n in names] if names is not None else None), message


def _run_up(name: str, enc: Encoded, timeout: float | None):
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.exceptions import UPException
    from unified_planning.shortcuts import OneshotPlanner

    try:
        planner = OneshotPlanner(name=UP_PLANNERS[name])
    except UPException as e:
        raise PlannerError(f"planner {name} is not available: {str(e).splitlines()[0]}") from None
    with planner:
        try:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # "does not support timeout": handled by the caller
                res = planner.solve(enc.problem, timeout=timeout)
        except Exception as e:  # a crashing engine
            return "error", None, f"{name} crashed: {str(e).splitlines()[0] if str(e) else type(e).__name__}"
    st = res.status
    if st in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY):
        return "solved", [enc.step_of_action(ai.action) for ai in res.plan.actions], ""
    if st in (S.UNSOLVABLE_PROVEN, S.UNSOLVABLE_INCOMPLETELY):
        return "unsolvable", None, f"{name} found no plan"
    if st == S.TIMEOUT:
        return "timeout", None, f"{name} timed out after {timeout:g} s"
    logs = " ".join(m.message for m in (res.log_messages or []))[-300:]
    return "error", None, f"{name} failed ({st.name.lower()}){': ' + logs if logs else ''}"


class PlanFileError(ValueError):
    """A plan file that is not an IPC plan (the planner's answer is then ``invalid``)."""


def read_ipc_plan(text: str) -> list[str]:
    """Action names of an IPC plan file: one ``(name args...)`` per line, ``;`` comments; a
    ``time:`` prefix or ``[duration]`` suffix is ignored.  Any other line is a
    :class:`PlanFileError`: a planner that writes garbage has not returned a plan."""
    names = []
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        m = re.fullmatch(r"(?:[0-9.]+\s*:\s*)?\(\s*([^()\s]+)[^()]*\)\s*(?:\[[0-9.]+\])?", line)
        if not m:
            raise PlanFileError(f"line {k} of the plan file is not an action: {raw.strip()[:80]!r}")
        names.append(m.group(1))
    return names


def _argv(template: str, paths: dict[str, Path]) -> list[str]:
    """The command of a ``cmd:`` template: split like a shell would, then the placeholders filled
    in; inside an argument with spaces (a script for ``sh -c``) the paths are shell-quoted, so a
    temporary folder with spaces or quotes in its name does not break it."""
    out = []
    for part in shlex.split(template):
        script = any(c.isspace() for c in part)
        out.append(part.format(**{k: shlex.quote(str(v)) if script else str(v) for k, v in paths.items()}))
    return out


def _kill_group(proc: subprocess.Popen) -> None:
    """Stop ``proc`` and everything it started (it leads its own process group)."""
    import signal

    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _run_cmd(name: str, enc: Encoded, timeout: float):
    template = _template(name)
    with tempfile.TemporaryDirectory(prefix="vis2plan-planner-") as tmp:
        d, p, plan = Path(tmp, "domain.pddl"), Path(tmp, "problem.pddl"), Path(tmp, "plan.txt")
        d.write_text(enc.domain_text())
        p.write_text(enc.problem_text())
        argv = _argv(template, {"domain": d, "problem": p, "plan": plan})
        # output goes to files, not pipes: a background child that keeps a pipe open would make us
        # wait for it; and its own process group, so that stopping it stops what it started too
        with open(Path(tmp, "stdout.txt"), "w+b") as out_f, open(Path(tmp, "stderr.txt"), "w+b") as err_f:
            try:
                proc = subprocess.Popen(argv, stdout=out_f, stderr=err_f, stdin=subprocess.DEVNULL, cwd=tmp,
                                        start_new_session=True)
            except FileNotFoundError:
                raise PlannerError(f"planner command {argv[0]!r} not found (from template {template!r})") from None
            except PermissionError:
                raise PlannerError(f"planner command {argv[0]!r} is not executable (from template {template!r})") from None
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                return "timeout", None, f"planner command timed out after {timeout:g} s"
            finally:
                _kill_group(proc)  # on a timeout, and whatever it left running in the background
                proc.wait()
            out_f.seek(0)
            err_f.seek(0)
            out, err = out_f.read()[-4000:], err_f.read()[-4000:]
        if plan.is_dir():
            return "invalid", None, "the planner made a directory where its plan file goes"
        if plan.exists():  # an empty plan says the goal already holds; replay checks that
            try:
                names = read_ipc_plan(plan.read_bytes().decode("utf-8"))
                return "solved", [enc.step(n) for n in names], ""
            except UnicodeDecodeError:
                return "invalid", None, "the plan file is not UTF-8 text"
            except (PlanFileError, EncodeError) as e:
                return "invalid", None, str(e)
        tail = (err.decode(errors="replace").strip() or out.decode(errors="replace").strip()).splitlines()[-1:] or [""]
        return "error", None, f"planner command exited with code {proc.returncode} and wrote no plan file; {tail[0][:200]}"


# ------------------------------------------------------------------------------------ registry
def _run_astar(name: str, enc: Encoded, timeout: float, index: GraphIndex, result: PlanResult):
    """In-process A*: on the graph's nodes (graph encoding) or the factored model's states."""
    if enc.encoding == "graph":
        sr = index.astar(index.node_of(enc.init), enc.goal)
        result.expanded = sr.expanded
        by_edge = {s.edge: s for s in enc.steps.values()}
        steps = [by_edge[(index.ids[a], index.ids[b])] for a, b in zip(sr.path, sr.path[1:])] if sr.solved else None
    else:
        fr = astar_factored(enc.model, enc.init, enc.goal)
        result.expanded = fr.expanded
        steps = [enc.steps[enc.names.change(op.changes)] for op in fr.operators] if fr.operators is not None else None
    return ("solved", steps, "") if steps is not None else ("unsolvable", None, "A* found no plan")


def _run_engine(name: str, enc: Encoded, timeout: float, index: GraphIndex, result: PlanResult):
    """A unified-planning OneshotPlanner engine (Fast Downward honours its timeout itself)."""
    return _run_up(name, enc, timeout)


def _run_engine_in_child(name: str, enc: Encoded, timeout: float, index: GraphIndex, result: PlanResult):
    """A unified-planning engine that ignores timeouts (pyperplan), in a child stopped at the limit."""
    return _run_up_in_child(name, enc, timeout)


def _run_command(name: str, enc: Encoded, timeout: float, index: GraphIndex, result: PlanResult):
    """``cmd:"TEMPLATE"``: any planner that reads PDDL files and writes an IPC plan file."""
    return _run_cmd(name, enc, timeout)


#: planner name -> how it runs: ``runner(name, encoded, timeout, index, result) -> (status, steps,
#: message)``; ``cmd:`` templates run through :func:`_run_command`
PLANNER_RUNNERS = {"astar": _run_astar, "fast-downward": _run_engine, "fast-downward-opt": _run_engine,
                   "pyperplan": _run_engine_in_child}
PLANNERS = tuple(PLANNER_RUNNERS)


def runner(planner: str):
    """The runner of a planner name (checked by :func:`check_planner` first)."""
    return _run_command if planner.startswith("cmd:") else PLANNER_RUNNERS[planner]


# ------------------------------------------------------------------------------------ replay
def replay(enc: Encoded, steps: list[Step], index: GraphIndex) -> tuple[list[PlanStep], str | None]:
    """States along ``steps`` from the initial state; the error, if the plan breaks somewhere."""
    model = enc.model
    state = dict(enc.init)
    node = index.node_of(state)
    out: list[PlanStep] = []
    for k, step in enumerate(steps):
        if enc.encoding == "graph":
            src, dst = step.edge
            if node is None or index.ids[node] != src:
                return out, f"step {k + 1} ({step.action}) starts at {src}, but the plan is at {index.ids[node] if node is not None else 'no node'}"
            node = index.index[dst]
            state = dict(index.graph.node(dst).state)
        else:
            op = step.operator
            if not op.applicable(state):
                return out, f"step {k + 1} ({step.action}) is not applicable in {describe(state)}"
            state = op.apply(state)
            node = index.node_of(state)
        out.append(PlanStep(step.action, dict(state), model.as_tuple(state) in model.observed,
                            index.ids[node] if node is not None else None))
    if not all(state[o] == s for o, s in enc.goal.items()):
        return out, f"the plan ends in {describe(state)}, which does not satisfy the goal"
    return out, None


def validate_up(enc: Encoded, steps: list[Step]) -> bool:
    """unified-planning's sequential plan validator on the (uncompiled) PDDL problem."""
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    plan = SequentialPlan([ActionInstance(enc.source.action(s.action)) for s in steps])
    with PlanValidator(name="sequential_plan_validator") as v:
        return v.validate(enc.source, plan).status == ValidationResultStatus.VALID


def why_unsolvable(enc: Encoded, index: GraphIndex, aliases=None) -> str:
    goal, init = enc.goal, enc.init
    g = describe(goal, aliases)
    nodes = index.goal_nodes(goal)
    if enc.encoding == "graph":
        if not nodes:
            return f"no observed state has {g}"
        start = index.node_of(init)
        names = ", ".join(index.ids[i] for i in nodes[:6]) + (" ..." if len(nodes) > 6 else "")
        return (f"the {len(nodes)} observed state(s) with {g} ({names}) cannot be reached from "
                f"{index.ids[start]} along observed transitions")
    reach = enc.model.reachable([init])
    return (f"the factored operators reach {len(reach)} state(s) from {describe(init, aliases)}, none with {g}"
            + ("" if nodes else f"; no observed state has {g} either"))


# ------------------------------------------------------------------------------------ solve
def solve(graph: SymbolicGraph, encoding: str, init: dict[str, str], goal: dict[str, str], planner: str,
          aliases: dict[str, dict[str, str]] | None = None, timeout: float = 60.0,
          encoded: Encoded | None = None, index: GraphIndex | None = None) -> PlanResult:
    """Plan from ``init`` (full assignment) to ``goal`` (partial) with ``planner``; never raises for
    an unsolvable goal or a failing planner (see ``status``), only for a bad request.

    Every plan, whoever made it, is replayed on the graph (or factored model) and checked by
    unified-planning's validator; only a plan that passes both is ``solved``, any other is
    ``invalid`` with the reason in ``message``."""
    check_planner(planner)
    timeout = check_timeout(timeout)
    enc = encoded or encode(graph, encoding, init, goal, aliases)
    index = index or GraphIndex(graph)
    result = PlanResult(planner, encoding, "error", dict(init), dict(goal))
    t0 = time.perf_counter()
    status, steps, message = runner(planner)(planner, enc, timeout, index, result)
    result.time_s = time.perf_counter() - t0
    result.status = status
    if status in ("unsolvable", "error") and steps is None:
        reason = why_unsolvable(enc, index, aliases)
        exists = index.astar(index.node_of(init), goal).solved if encoding == "graph" else \
            astar_factored(enc.model, init, goal).operators is not None
        if not exists:
            result.status, result.message = "unsolvable", reason if status == "unsolvable" else f"{message}; {reason}"
        else:
            result.message = message
        return result
    if status != "solved":
        result.message = message
        if status == "invalid":
            result.valid = False
        return result
    t1 = time.perf_counter()
    result.plan, broken = replay(enc, steps, index)
    result.validated_by = ["replay on the graph" if encoding == "graph" else "replay on the factored model",
                           "unified-planning sequential plan validator"]
    up_ok = validate_up(enc, steps)
    result.validate_s = time.perf_counter() - t1
    result.valid = broken is None and up_ok
    if not result.valid:
        result.status = "invalid"
        who = "the planner command" if planner.startswith("cmd:") else planner
        result.message = f"{who}'s plan is invalid: " + (broken or "unified-planning's validator rejects it")
        return result
    unobserved = sum(not s.observed for s in result.plan)
    if unobserved:
        result.message = (result.message + "; " if result.message else "") + \
            f"{unobserved} step(s) pass through state combinations never observed"
    return result
