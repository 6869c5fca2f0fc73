"""Closed-loop execution (the paper's Algorithm 1) and the success-rate evaluation.

Every chunk: the labeler says which node the current image is in, C(O_t) gives candidates for the
next node, the symbolic planner plans from them to the goal, grounding picks the visual plan and
the policy acts toward its first subgoal for ``execute`` steps.  Goals are given as goal images,
as in the paper: a long task as its stages' goal images, pursued in order (``goals="stages"``), or
as its final goal image only (``goals="final"``: the method finds the order, the planner plans
across the stages).  Success is judged by the simulator's own predicates only.

Methods: ``vis2plan``, ``gsr`` and ``uvd`` (the graph baselines' first subgoals), ``direct`` (the
policy sees only the final goal image).  Controllers: ``learned`` (the policy) or ``oracle``, a
privileged scripted controller for diagnosis that reaches a subgoal frame by running the
sub-skill that turns the current simulator state into that frame's stored state.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from grounding.config import GOAL_MODES, EvalConfig
from grounding.data import FrameStore, downsample
from grounding.policy import Policy, boxes_from_segmentation
from grounding.visual_plan import Grounder, GroundingError
from sim.goal_cache import cached_goal_images
from sim.layout import robot_ids
from sim.task import Task, TaskProgress, satisfied
from sim.world import GoalImage, GoalStagingError, World, make_world, world_name_of

# the defaults live in EvalConfig (recorded with every eval); these names are kept for callers
BUDGET = {"short": EvalConfig.budget_short, "long": EvalConfig.budget_long}
RECORD_EVERY = EvalConfig.record_every
RETRY_AFTER = EvalConfig.retry_after
RETRY_JITTER = np.array([0.06, 0.05, 0.03])  # m: how far from home each retry may start (x, y, z)
METHODS = ("vis2plan", "gsr", "uvd", "direct")
CONTROLLERS = ("learned", "oracle")


def make_goal_images(task: Task, seed: int, world: World | None = None) -> list[GoalImage]:
    """PRIVILEGED (the simulator side makes them): photos of the task's goals, see
    :meth:`sim.world.World.goal_images`."""
    return (world or make_world()).goal_images(task, seed)


class StallWatch:
    """The stall rule (``EvalConfig.stall_after``): whether the hand has stayed within ``radius``
    metres for the last ``after`` steps, all of them since the last new labelled state; from the
    robot's own proprioception, checked once a chunk."""

    def __init__(self, after: int, radius: float):
        self.after, self.radius = int(after), float(radius)
        self._seen: list[tuple[int, np.ndarray]] = []  # (step, hand position) at each check

    def clear(self) -> None:
        """Forget the checks so far (the hand was moved by something else: a withdrawal)."""
        self._seen = []

    def stalled(self, hand: np.ndarray, since: int, step: int) -> bool:
        """Whether the hand, at ``hand`` on the check at ``step``, has stalled since ``since``."""
        if not self.after:
            return False
        here = np.asarray(hand, float).copy()
        self._seen = [(s, p) for s, p in self._seen if s >= since] + [(step, here)]
        if step - since < self.after or self._seen[0][0] > step - self.after:
            return False  # the window is not yet covered by checks since the last progress
        window = [p for s, p in self._seen if s >= step - self.after]
        return max(float(np.linalg.norm(p - here)) for p in window) < self.radius


@dataclass
class TrialResult:
    task: str
    seed: int
    success: bool
    subgoal_rate: float
    steps: int
    plan_ms: list[float] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)  # a few frames of the rollout
    message: str = ""
    retries: int = 0  # times the hand withdrew to try again


class ClosedLoop:
    """Runs tasks in the world the play data were recorded in, with one method and controller."""

    def __init__(self, graph, labeler, grounder: Grounder, policy: Policy | None, store_policy: FrameStore | None,
                 play, segmentation_ids: dict[str, int], method: str = "vis2plan", controller: str = "learned",
                 solve_path=None, frame_graph=None, record_every: int = 0, lookahead: int = EvalConfig.lookahead,
                 retry_after: int = RETRY_AFTER, world: World | None = None, budget: dict | None = None,
                 goals: str = EvalConfig.goals, stall: tuple[int, float] = (EvalConfig.stall_after, EvalConfig.stall_m)):
        if method not in METHODS:
            raise GroundingError(f"unknown method {method!r}; methods are {', '.join(METHODS)}")
        if controller not in CONTROLLERS:
            raise GroundingError(f"unknown controller {controller!r}; use learned or oracle")
        if goals not in GOAL_MODES:
            raise GroundingError(f"unknown goals {goals!r}; use {' or '.join(GOAL_MODES)}")
        if controller == "learned" and policy is None:
            raise GroundingError("the learned controller needs a trained policy (vis2plan train RUN --what policy)")
        self.graph, self.labeler, self.grounder, self.policy = graph, labeler, grounder, policy
        self.store_policy = store_policy
        self.play = play
        self.ids = segmentation_ids
        self.method, self.controller = method, controller
        self.goals = goals
        #: a list to record the trial's events in (``("state", step, state, node)``, ``("plan", step,
        #: nodes, current node)``, ``("withdraw", step)``, ``("end", step, [each stage holds])``), or
        #: None; read by benchmarks/trace_trials.py
        self.trace: list | None = None
        self.last_goal_state: dict | None = None
        self.solve_path = solve_path
        self.frame_graph = frame_graph
        self.record_every = record_every
        self.lookahead = lookahead
        self.budget = dict(budget or BUDGET)  # steps per trial, by horizon
        self.retry_after = retry_after
        self.stall_after, self.stall_m = stall  # see EvalConfig.stall_after
        # the world the play data were recorded in: the method steps and observes it, the
        # evaluation reads its predicates, the oracle (diagnosis only) its privileged helpers
        self.env = world or make_world(world_name_of(play))
        self._goal_cache: dict[int, tuple] = {}  # policy inputs of subgoal frames, made once
        self._pursued: str | None = None  # first node of the last symbolic plan
        self._obj_ids = [self.ids[o] for o in (policy.cfg.objects if policy else labeler.objects)]
        self._robot_ids = robot_ids(self.ids)

    # ------------------------------------------------------------------ perception
    def label(self, rgb: np.ndarray, seg: np.ndarray) -> dict[str, str | None]:
        masks = {o: seg == self.ids[o] for o in self.labeler.objects}
        robot = np.isin(seg, self._robot_ids) if self._robot_ids else None
        return self.labeler.label_image(rgb, masks, robot)

    def goal_state(self, g: GoalImage) -> dict[str, str]:
        state = self.label(g.rgb, g.segmentation)
        if any(v is None for v in state.values()) or self.graph.node_of(state) is None:
            shown = ", ".join(f"{o}={s}" for o, s in state.items())
            raise GroundingError(f"the goal image maps to no observed state ({shown})")
        return state

    # ------------------------------------------------------------------ subgoals
    def _policy_goal(self, frame_index: int):
        # the same subgoal is pursued for many chunks: read and inpaint its frame once
        if frame_index not in self._goal_cache:
            self._goal_cache[frame_index] = self._make_policy_goal(frame_index)
        return self._goal_cache[frame_index]

    def _make_policy_goal(self, frame_index: int):
        ep, t = self.store_policy.locate(frame_index)
        if self.policy.cfg.robot_free_goals:
            seg = self.play.segmentation(ep, slice(t, t + 1))[0]
            img = self.policy.goal_image(self.play.image(ep, t), seg, self._robot_ids)
        else:
            img = self.store_policy.images[frame_index]
        return img, self._boxes_of_frame(frame_index)

    def _boxes_of_frame(self, frame_index: int) -> np.ndarray:
        ep, t = self.store_policy.locate(frame_index)
        seg = self.play.segmentation(ep, slice(t, t + 1))
        return boxes_from_segmentation(seg, self._obj_ids)[0]

    def next_subgoal(self, rgb, current_node, goal_state, goal_img: GoalImage,
                     step: int = 0) -> tuple[int | None, float]:
        """Frame index of the subgoal to pursue now (None: the goal image itself), and planning ms
        (``step``: the trial's step, which stamps the plan in :attr:`trace`)."""
        t0 = time.perf_counter()
        if self.method == "direct":
            return None, 0.0
        if self.method == "vis2plan":
            if current_node is not None and all(self.graph.node(current_node).state[o] == s for o, s in goal_state.items()):
                return None, (time.perf_counter() - t0) * 1e3
            vp = self.grounder.plan(rgb, goal_state, current_node, self.solve_path, self._pursued)
            # the step under way wins ties next time (reset when a new goal image is taken up)
            self._pursued = vp.nodes[0] if vp.nodes else None
            if self.trace is not None:
                self.trace.append(("plan", step, list(vp.nodes), current_node))
            # a visual plan ends at the goal image itself: on the last symbolic step the policy
            # goes for it rather than for a dataset frame of the same state in another scene
            last = len(vp.nodes) <= 1
            idx = vp.subgoals[0].index if vp.subgoals and not last else None
            return idx, (time.perf_counter() - t0) * 1e3
        size = self.grounder.store.size
        fp = self.frame_graph.plan(downsample(rgb, size), downsample(goal_img.rgb, size))
        if not fp.found or not fp.subgoals:
            return None, (time.perf_counter() - t0) * 1e3
        k = min(len(fp.subgoals) - 1, self.lookahead if self.method == "gsr" else 1)
        return fp.subgoals[k].index, (time.perf_counter() - t0) * 1e3

    # ------------------------------------------------------------------ oracle
    def _frame_states(self, frame_index: int) -> dict[str, str | None]:
        """PRIVILEGED (oracle only): the object states of a dataset frame's stored simulator state."""
        ep, t = self.grounder.store.locate(frame_index)
        return self.env.states_of(self.play.states(ep, slice(t, t + 1))[0])

    def _oracle_actions(self, target: dict[str, str | None], rng):
        """PRIVILEGED (oracle only): scripted sub-skills toward ``target``."""
        return self.env.oracle_actions(target, rng)

    # ------------------------------------------------------------------ recovery
    def _withdraw(self, rng):
        """Open the hand, lift it and go back to the home pose: the policy then tries again from the
        kind of state play segments start in.  Reads only the robot's own commanded pose."""
        return self.env.withdraw(rng, RETRY_JITTER)

    # ------------------------------------------------------------------ trials
    def _act(self, obs, rgb, seg, node, goal_state, goal_img, final_inputs, k, plan_ms, rng, step):
        """The next actions toward the current goal: plan, pick the subgoal, ask the controller."""
        try:
            sub, ms = self.next_subgoal(rgb, node.id if node else None, goal_state, goal_img, step)
        except GroundingError:
            sub, ms = None, 0.0
        plan_ms.append(ms)
        if self.controller == "oracle":
            target = self._frame_states(sub) if sub is not None else goal_img.sim_state
            return self._oracle_actions(target, rng)  # lazily: a skill reads the scene as it goes
        goal64, goal_boxes = self._policy_goal(sub) if sub is not None else final_inputs[k]
        proprio = np.concatenate([obs.robot0_eef_pos, obs.robot0_eef_quat, obs.robot0_gripper_qpos])
        boxes = boxes_from_segmentation(seg[None], self._obj_ids)[0]
        crop = self.policy.crop(rgb, seg, self._robot_ids, obs)
        return self.policy.actions(downsample(rgb, self.store_policy.size), goal64, proprio, boxes,
                                   goal_boxes, self.env.grip_pos, crop)

    def close(self) -> None:
        """Free the world's renderers."""
        self.env.close()

    def run(self, task: Task, seed: int, goal_images: list[GoalImage] | None = None,
            start: np.ndarray | None = None) -> TrialResult:
        """One trial of ``task`` from the world's initial scene of ``seed``, or from the simulator
        state ``start`` (PRIVILEGED, the simulator side sets it: a context from recorded play, as
        ``benchmarks/policy_skills.py`` tests sub-skills), toward ``goal_images`` (staged from the
        initial scene if None)."""
        if goal_images is None and start is not None:
            raise ValueError("a trial from a given state needs its goal images")
        goal_images = goal_images or self.env.goal_images(task, seed)
        if self.goals == "final":  # the last stage's photo shows them all (staged one after another)
            goal_images = goal_images[-1:]
        goals = [self.goal_state(g) for g in goal_images]
        self.last_goal_state = goals[-1]
        # the goal images' policy inputs, made once per trial (the policy pursues them many chunks)
        final_inputs = [(self.policy.goal_image(g.rgb, g.segmentation, self._robot_ids),
                         boxes_from_segmentation(g.segmentation[None], self._obj_ids)[0])
                        for g in goal_images] if self.controller == "learned" else []
        env = self.env
        obs = env.reset(seed)
        if start is not None:
            env.set_state(start)
            obs = env.observe()
        if self.policy is not None:
            self.policy.reseed(seed)
        rng = np.random.default_rng(seed)
        progress = TaskProgress(task, ordered=self.goals == "stages")
        budget = self.budget[task.horizon]
        steps, k = 0, 0
        plan_ms: list[float] = []
        frames = []
        done = progress.update(env)
        # stuck detection, from the labeller only: a deterministic policy that stops making progress
        # (say, fingers shut beside a missed handle) would otherwise repeat itself to the end of the
        # budget; progress is a labelled state not seen since the current goal image was taken up
        seen: set = set()
        since, retries = 0, 0
        stall = StallWatch(self.stall_after, self.stall_m)
        self._pursued = None
        last_node = plan_node = None
        while steps < budget and not done:
            rgb, seg = obs.agentview_image, obs.agentview_segmentation
            state = self.label(rgb, seg)
            node = self.graph.node_of(state) if all(v is not None for v in state.values()) else None
            # the task's goal images are pursued in order; the labeler says when one is reached
            # (once the labeler has seen it on two checks in a row: an object carried or dropped
            # over its target can look put down for one frame)
            k0 = k
            while (k < len(goals) - 1 and node is not None and node.id == last_node
                   and all(state[o] == s for o, s in goals[k].items())):
                k += 1
            if self.trace is not None and (node.id if node is not None else None) != last_node:
                self.trace.append(("state", steps, dict(state), node.id if node is not None else None))
            # the planner, too, moves on from a state once the labeler has seen the next on two checks
            # in a row: a pan pushed toward the shelf can look in it for a frame, and a plan that moved
            # on at once left it half in for the next object's step
            # and it keeps the last state it planned from while the labeller can place no state (an
            # object under the arm, a bowl at the shelf's edge): planning from nowhere sent the
            # policy to a dataset image of the state it was in, and the hand froze between the two
            if node is not None and (plan_node is None or node.id == last_node):
                plan_node = node
            last_node = node.id if node is not None else None
            if k != k0:
                seen = set()
                self._pursued = None
            if node is not None and node.id not in seen:
                seen.add(node.id)
                since = steps
            withdraw = self.controller == "learned" and (
                self.retry_after and steps - since >= self.retry_after or stall.stalled(obs.robot0_eef_pos, since, steps))
            if withdraw:
                retries += 1
                if self.trace is not None:
                    self.trace.append(("withdraw", steps))
                actions = self._withdraw(rng)
            else:
                actions = self._act(obs, rgb, seg, plan_node, goals[k], goal_images[k], final_inputs, k, plan_ms,
                                    rng, steps)
            for a in actions:  # pictures only where the loop looks (and the contact sheet's frames)
                env.apply_action(a)
                steps += 1
                if self.record_every and steps % self.record_every == 0:
                    frames.append(env.render()[0])
                if progress.update(env) or steps >= budget:
                    break
            obs = env.observe()
            if withdraw:  # the next try's time starts once the hand is back
                since = steps
                stall.clear()
            done = progress.done(env)
        if self.trace is not None:
            self.trace.append(("end", steps, [satisfied(env, task.subgoal(i)) for i in range(len(task.subgoals))]))
        return TrialResult(task.name, seed, bool(done), progress.subgoal_rate, steps, plan_ms, frames,
                           retries=retries)


def trial_seed(base: int, task_index: int, trial: int) -> int:
    return int(np.random.SeedSequence([base, task_index, trial]).generate_state(1)[0] % (2**31))


def run_trial(loop: ClosedLoop, goal_world, task: Task, task_index: int, trial: int, seed: int = 0,
              record_every: int = 0, goal_cache=None) -> TrialResult:
    """Trial ``trial`` of ``task`` (the ``task_index``-th task of the table): a pure function of
    the run, the settings and (seed, task index, trial), so trials may run anywhere, in any order.
    ``record_every``: steps between the frames kept (0: none)."""
    s = trial_seed(seed, task_index, trial)
    loop.record_every = record_every
    try:
        return loop.run(task, s, cached_goal_images(goal_world, task, s, goal_cache))
    except (GroundingError, GoalStagingError) as e:  # e.g. a goal the data never showed: a failed trial, said why
        return TrialResult(task.name, s, False, 0.0, 0, message=str(e))


def summarize(tasks: list[Task], results: list[list[TrialResult]], keep_rollout: bool = True) -> dict:
    """Per-task success, subgoal and retry rates (and the first trial's frames) from each task's
    trial results, in trial order (``vis2plan.trials`` runs the trials on an executor)."""
    rows, rollouts = [], {}
    for task, rs in zip(tasks, results):
        if keep_rollout and rs:
            rollouts[task.name] = rs[0].frames
        notes = sorted({r.message for r in rs if r.message})
        rows.append({"name": task.name, "horizon": task.horizon, "trials": len(rs), "notes": notes,
                     "success_rate": float(np.mean([r.success for r in rs])),
                     "subgoal_rate": float(np.mean([r.subgoal_rate for r in rs])),
                     "mean_steps": float(np.mean([r.steps for r in rs])),
                     "mean_retries": float(np.mean([r.retries for r in rs])),
                     "median_plan_ms": float(np.median(np.concatenate([r.plan_ms for r in rs]) if
                                                       any(r.plan_ms for r in rs) else [0.0]))})
    return {"tasks": rows, "rollouts": rollouts}
