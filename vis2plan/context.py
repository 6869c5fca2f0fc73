"""The run context: the one place that opens a run and builds its parts.

Commands, the demo, benchmarks and tests all get a run's graph, resolver, play data, models,
frame store, grounder and closed loop from here, so none of them imports the command line::

    ctx = RunContext("runs/k")
    loop = ctx.closed_loop("vis2plan", "learned", "astar")

Parts are built on first use and kept (a context is cheap to make and holds one run).
"""

from __future__ import annotations

import sys
from functools import cached_property
from pathlib import Path

from vis2plan.rundir import RunDir, RunError


class RunContext:
    """A run directory and the parts built from it."""

    def __init__(self, run: str | Path | RunDir):
        self.run = run if isinstance(run, RunDir) else RunDir(run)

    # ------------------------------------------------------------------ symbols
    @cached_property
    def graph(self):
        return self.run.graph()

    @cached_property
    def aliases(self) -> dict[str, dict[str, str]]:
        return self.run.aliases()

    @cached_property
    def play(self):
        """The run's play data (a :class:`RunError` that says so when it was moved or deleted)."""
        from sim.layout import IMAGE, SEGMENTATION
        from sim.playdata import PlayData

        path = self.run.play_path()
        if not path.exists():
            raise RunError(f"the run's play data {path} is missing (moved or deleted?)")
        keys = self.run.config().get("dataset", {})
        return PlayData(path, image_key=keys.get("image_key", IMAGE),
                        segmentation_key=keys.get("segmentation_key", SEGMENTATION))

    @cached_property
    def world_name(self) -> str:
        """The registered world the run's play data were recorded in (see :data:`sim.world.WORLDS`)."""
        from sim.world import world_name_of

        return world_name_of(self.play)

    def check_world(self, name: str | None) -> None:
        """A :class:`RunError` unless ``name`` (None: any) is the world the run's play was recorded in:
        a run's symbols, models and goal images mean nothing in another world's scene."""
        from sim.world import UnknownWorld, world_class

        if name is None:
            return
        try:
            world_class(name)
        except UnknownWorld as e:
            raise RunError(str(e)) from None
        if name != self.world_name:
            raise RunError(f"{self.run.path}'s play data were recorded in the {self.world_name} world, not in "
                           f"{name}: a run is evaluated in its own world (--world {self.world_name})")

    def eval_config(self, **settings):
        """An :class:`~grounding.config.EvalConfig`: ``settings`` (those not None), else what the run's
        world asks for (its step budgets and retry rule, see ``World.eval_settings``), else the defaults."""
        from grounding.config import EvalConfig
        from sim.world import world_settings

        given = {k: v for k, v in settings.items() if v is not None}
        return EvalConfig(**{**world_settings(self.world_name, "eval"), **given})

    def tasks(self, spec: str) -> list:
        """The tasks of the run's world that ``spec`` names (short, long, all or task names)."""
        from sim.task import select_tasks
        from sim.world import UnknownWorld, world_class

        try:
            return select_tasks(spec, world_class(self.world_name).tasks)
        except (ValueError, UnknownWorld) as e:
            raise RunError(str(e)) from None

    def play_or_none(self):
        """The play data, or None when it cannot be opened (only images need it)."""
        from sim import PlayDataError

        try:
            return self.play
        except (RunError, PlayDataError):
            return None

    @cached_property
    def resolver(self):
        """Goals and initial states from text, nodes, dataset frames or images."""
        from pddl_out import StateResolver

        return StateResolver(self.graph, self.aliases, self.run.labeler(), self.run.frame_labels(),
                             self.play_or_none())

    # ------------------------------------------------------------------ learned parts
    @cached_property
    def models(self):
        """C (next-state predictor) and R (reachability) with its threshold delta."""
        return self.run.grounding_models()

    @cached_property
    def image_size(self) -> int:
        """The learned modules' image size: the trained ones' if any, else the configs' default."""
        from grounding.config import TrainConfig

        return int(self.run.config().get("train", {}).get("image_size", TrainConfig.image_size))

    def frame_store(self, quiet: bool = True, robot_free: bool = False, executor=None, size: int | None = None):
        """Every dataset frame at ``size`` pixels (None: the learned modules' image size; the policy
        may have its own), ``robot_free``: the robot painted out; ``executor``: where the episodes are
        read when they are not cached yet (see ``FrameStore.load``)."""
        from tqdm import tqdm

        from grounding import FrameStore
        from sim.layout import robot_ids

        size = size or self.image_size
        key = f"_store_free_{size}" if robot_free else f"_store_{size}"
        if key not in self.__dict__:
            play = self.play
            ids = robot_ids(play.segmentation_ids) if robot_free else None
            desc = "goal scenes (robot painted out)" if robot_free else "frames"
            with tqdm(total=len(play.episodes), desc=desc, unit="ep", file=sys.stderr, disable=quiet) as bar:
                self.__dict__[key] = FrameStore.load(play, size, self.run.cache,
                                                     progress=lambda k, n: bar.update(1), robot_ids=ids,
                                                     executor=executor)
        return self.__dict__[key]

    def policy_data(self, cfg, quiet: bool = True, executor=None):
        """The policy's training data for its config ``cfg`` (a :class:`~grounding.config.PolicyConfig`):
        the frames, the robot-free goals, the close-ups, proprioception and boxes (``executor``: see
        :meth:`frame_store`)."""
        from grounding.policy import PolicyData

        goals = self.frame_store(quiet, robot_free=True, executor=executor, size=cfg.image_size) \
            if cfg.robot_free_goals else None
        crop = (cfg.crop_window, cfg.crop_size) if cfg.crop_size else None
        return PolicyData.load(self.play, self.frame_store(quiet, size=cfg.image_size), cfg.objects, self.graph, goal_store=goals,
                               crop=crop, wrist_camera=cfg.wrist_camera, cache_dir=self.run.cache)

    def grounder(self, quiet: bool = True):
        """Stage 3's grounder: symbolic plans to dataset images by beam search on R."""
        from grounding import Grounder
        from grounding.data import keyframe_occlusion

        if "_grounder" not in self.__dict__:
            models = self.models
            if models.image_size != self.image_size:
                raise RunError(f"the run's predictor and reachability network were trained on {models.image_size} px "
                               f"images, but its config's [train] image_size is {self.image_size}: retrain them "
                               f"(vis2plan train RUN --what predictor,reachability) or set it back")
            self.__dict__["_grounder"] = Grounder(self.graph, self.frame_store(quiet), models,
                                                  occlusion=keyframe_occlusion(self.play, self.graph))
        return self.__dict__["_grounder"]

    def solve_path(self, planner: str, timeout: float = 60.0, strict: bool = False):
        """``solve_path(node_id, goal) -> [node ids] | None`` with a PDDL planner (None for A*,
        which the grounder runs itself).  Every plan is validated by :func:`planners.solve`;
        ``strict`` turns a planner that fails (timeout, error, invalid plan) into a
        :class:`GroundingError` instead of "no plan"."""
        if planner == "astar":
            return None
        from grounding import GroundingError
        from planners import solve

        graph, aliases, memo = self.graph, self.aliases, {}

        def solve_path(node_id, goal):
            key = (node_id, tuple(sorted(goal.items())))
            if key not in memo:  # a PDDL planner is called once per query
                r = solve(graph, "graph", graph.node(node_id).state, goal, planner, aliases, timeout)
                if strict and r.status in ("timeout", "error", "invalid"):
                    raise GroundingError(f"planner {planner}: {r.status}: {r.message}")
                memo[key] = [node_id] + [s.node for s in r.plan] if r.solved else None
            return memo[key]

        return solve_path

    @cached_property
    def _hand_box(self) -> tuple:
        """(low, high) of every hand position in the run's play (those positions alone are read)."""
        import numpy as np

        play = self.play
        hands = [play.proprio(ep, only=("eef_pos",)).get("eef_pos") for ep in play.episodes]
        if any(h is None for h in hands):
            raise RunError(f"{play.path}: an episode has no hand positions (obs/robot0_eef_pos): "
                           "no workspace to keep the policy in")
        return np.min([h.min(0) for h in hands], axis=0), np.max([h.max(0) for h in hands], axis=0)

    def workspace(self, margin_m: float) -> tuple:
        """(low, high): the box of every hand position in the run's play, grown by ``margin_m`` metres."""
        lo, hi = self._hand_box
        return lo - margin_m, hi + margin_m

    def policy(self, views: int | None = None, path: str | Path | None = None, carry_m: float = 0.0,
               workspace_m: float | None = None):
        """The run's learned policy (``path``: another checkpoint of it, e.g. a training candidate;
        ``views`` and ``carry_m`` as :class:`~grounding.policy.Policy` takes them; ``workspace_m``:
        its targets kept within the play's hand positions grown by that much, see :meth:`workspace`)."""
        from grounding.policy import DEFAULT_VIEWS, Policy

        if path is None:
            ckpt = self.run.load_checkpoint("policy")
        else:
            import torch

            ckpt = torch.load(path, map_location="cpu", weights_only=True)
        try:
            return Policy(ckpt, views=DEFAULT_VIEWS if views is None else views, carry_m=carry_m,
                          workspace=None if workspace_m is None else self.workspace(workspace_m))
        except ValueError as e:  # settings the policy refuses (a bound on a delta policy): one line
            raise RunError(str(e)) from None

    def closed_loop(self, method: str, controller: str, planner: str, quiet: bool = True,
                    retry_after: int | None = None, views: int | None = None, timeout: float | None = None,
                    cfg=None, policy_path: str | Path | None = None):
        """A ClosedLoop for this run (eval, demo and the success benchmark), with the settings of
        ``cfg`` (an :class:`~grounding.config.EvalConfig`; :meth:`eval_config` if None); ``retry_after``,
        ``views`` and ``timeout``, when given, override it; ``policy_path``: a policy checkpoint to use
        instead of the run's."""
        from dataclasses import replace

        from grounding import gsr_graph, uvd_graph
        from grounding.closed_loop import ClosedLoop

        cfg = cfg or self.eval_config()
        cfg = replace(cfg, method=method, controller=controller, planner=planner,
                      **{k: v for k, v in (("retry_after", retry_after), ("views", views), ("timeout", timeout))
                         if v is not None})
        graph, play = self.graph, self.play
        policy = self.policy(cfg.views, policy_path, cfg.carry_m, cfg.workspace_m) if controller == "learned" else None
        store = self.frame_store(quiet)
        grounder = self.grounder(quiet)
        # the policy's inputs at its own image size (it may differ from C's and R's)
        store_policy = self.frame_store(quiet, size=policy.cfg.image_size) if policy is not None else store
        fg = gsr_graph(store, self.models) if method == "gsr" else \
            uvd_graph(store, self.models) if method == "uvd" else None
        return ClosedLoop(graph, self.resolver.labeler, grounder, policy, store_policy, play, play.segmentation_ids, method,
                          controller, self.solve_path(planner, cfg.timeout), fg, lookahead=cfg.lookahead,
                          retry_after=cfg.retry_after, budget={"short": cfg.budget_short, "long": cfg.budget_long},
                          goals=cfg.goals, stall=(cfg.stall_after, cfg.stall_m))
