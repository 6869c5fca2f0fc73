"""``vis2plan train``."""

from __future__ import annotations

import sys

from vis2plan.commands.common import add_executor_args, executor_from_args, name_list, nonneg_int, positive_int
from vis2plan.rundir import RunError

MAX_BATCH = 65536  # samples per training step: far more than 2 cores or one GPU would take

MODULES = ("predictor", "reachability", "policy")


#: the arguments naming what the command writes: it holds them locked while it runs (vis2plan.lock)
WRITES = ("run",)


def add_parser(sub) -> None:
    from grounding.config import ACTION_SPACES, GRIPPER_LOSSES, POLICY_ENCODERS, PolicyConfig, TrainConfig
    from grounding.policy.configuration import POLICY_HEADS

    d, dp = TrainConfig(), PolicyConfig()
    p = sub.add_parser("train", help="train the next-state predictor and the reachability network",
                       description="Stage 2: train C(O_t), the next-symbolic-state predictor (cross-entropy on the "
                                   "frames of observed transitions), R(s, g) = phi(s)^T psi(g) (contrastive RL, "
                                   "NCE-binary) and the goal-conditioned policy (hindsight goals, 16-action chunks, "
                                   "a regression head or, with --head flow, flow matching) on RUN's play data and symbols. Reports held-out metrics; writes "
                                   "RUN/models/*.pt, metrics.json and loss_curves.png.")
    p.add_argument("run", metavar="RUN")
    p.add_argument("--what", type=name_list, default=list(MODULES),
                   help=f"comma-separated modules to train (default {','.join(MODULES)})")
    p.add_argument("--steps", type=positive_int,
                   help=f"training steps of each module (default predictor {d.predictor_steps}, "
                        f"reachability {d.reach_steps}, policy {dp.steps} per member of its --ensemble)")
    p.add_argument("--head", choices=sorted(POLICY_HEADS), default=dp.head,
                   help=f"the policy's action head (default {dp.head})")
    p.add_argument("--gripper-loss", choices=GRIPPER_LOSSES, default=None,
                   help="how the regression head learns the gripper command: as the other values (mse), or as "
                        "open or shut, a logit (bce: for a gripper that acts on the command's sign, robosuite's); "
                        f"default the world's, else {dp.gripper_loss}")
    p.add_argument("--encoder", choices=POLICY_ENCODERS, default=dp.encoder,
                   help=f"how the policy's members get their image features (default {dp.encoder}): frozen, one "
                        "encoder trained end to end by behaviour cloning for --encoder-steps, then frozen, its "
                        "features of every frame cached in --feature-views views and each member's trunk and "
                        "head trained --steps steps on them; finetune, the members start from that encoder "
                        "(fresh trunks and heads) and train all of it --steps steps; end-to-end, each member its "
                        "own encoder from scratch, trained for all its --steps")
    p.add_argument("--encoder-steps", type=positive_int, default=dp.encoder_steps, metavar="N",
                   help=f"behaviour-cloning steps of the frozen encoder (default {dp.encoder_steps})")
    p.add_argument("--encoder-seed", type=int, default=dp.encoder_seed, metavar="S",
                   help=f"training seed of the frozen encoder (default {dp.encoder_seed}, whatever --seed is: the "
                        "encoder is trained once per run and kept in its cache, and the seeds vary the members' "
                        "heads; -1: each --seed its own encoder)")
    p.add_argument("--feature-views", type=positive_int, default=dp.feature_views, metavar="V",
                   help=f"views of every frame whose frozen features are cached: the image as it is and V-1 "
                        f"randomly shifted (default {dp.feature_views})")
    p.add_argument("--frozen-convs", type=int, choices=(1, 2, 3, 4), default=dp.frozen_convs, metavar="K",
                   help=f"with --encoder frozen: how much of the encoder is shared and frozen (default "
                        f"{dp.frozen_convs}): 4, all of it, the members train their trunks and heads on its "
                        "features; 1-3, its first K convolutions, the members train their own remaining ones "
                        "(and linear layers) on the cached maps")
    p.add_argument("--device", default=dp.device, metavar="DEVICE",
                   help=f"where the policy trains (default {dp.device}; cuda on a machine with a GPU, the members "
                        "then in turn on it; the checkpoint and inference stay on the CPU)")
    p.add_argument("--policy-image-size", type=positive_int, default=None, metavar="PX",
                   help="side in pixels of the policy's scene images, observation and goal (default: the "
                        "predictor's and reachability network's, the config's [train] image_size)")
    p.add_argument("--keyframe-goals", type=float, default=dp.keyframe_goals, metavar="P",
                   help="share of the policy's training goals that are the next keyframe (the end of the transition "
                        "under way, the kind of subgoal Vis2Plan gives it); the rest are the frame "
                        f"{dp.horizon_min}-{dp.horizon_max} steps "
                        f"ahead (default {dp.keyframe_goals})")
    p.add_argument("--cross-episode-goals", type=float, default=dp.cross_episode_goals, metavar="P",
                   help="share of the policy's keyframe goals replaced by a keyframe of the same graph node from "
                        "any episode, as the subgoal images Vis2Plan grounds its plans in are (default "
                        f"{dp.cross_episode_goals}; 0: always the episode's own next keyframe)")
    p.add_argument("--still-chunks", type=float, default=None, metavar="P",
                   help="share of the policy's training samples kept whose chunk is still (the hand, the wrist and "
                        "the gripper command unchanged over it: the pauses of play), default the world's "
                        f"(LIBERO's at 20 Hz, see docs/policy.md), else {dp.still_chunks}: all")
    p.add_argument("--position-scale", type=float, default=None, metavar="M",
                   help="metres of hand displacement per unit of the policy's predicted position chunk (its weight "
                        f"in the regression's error beside the wrist and gripper commands), default the world's, else "
                        f"{dp.position_scale}")
    p.add_argument("--action-space", choices=ACTION_SPACES, default=None,
                   help="what the policy's chunk is: the hand's future positions relative to now, steered toward "
                        "in turn (position), or the play's own actions as recorded (delta); default the "
                        f"world's, else {dp.action_space}")
    p.add_argument("--chunk", type=positive_int, default=None, metavar="N",
                   help=f"actions the policy predicts at each decision (default {dp.chunk})")
    p.add_argument("--execute", type=positive_int, default=None, metavar="N",
                   help=f"of them, actions executed before the policy is asked again (default {dp.execute}; "
                        "at most --chunk)")
    p.add_argument("--keep-robot-in-goals", action="store_true",
                   help="train the policy on goal images with the robot in them (an ablation; by default "
                        "the robot is painted out of goals, so they show only where the objects should be)")
    p.add_argument("--keypoints", type=nonneg_int, default=dp.keypoints,
                   help=f"learned keypoints (a spatial softmax) in the policy's image encoders (default "
                        f"{dp.keypoints}: none; 16 grasped the bowl better on short tasks but did worse on long ones)")
    p.add_argument("--close-up", type=nonneg_int, default=dp.crop_size, metavar="PX",
                   help=f"side in pixels of the policy's close-up: the wrist camera's image where the world has one "
                        f"(LIBERO's eye-in-hand), else the crop around the gripper (default {dp.crop_size}; 0: none)")
    p.add_argument("--batch", type=positive_int,
                   help=f"batch size of every module trained (default predictor and reachability {d.batch}, "
                        f"policy {dp.batch})")
    p.add_argument("--select", type=nonneg_int, default=dp.select, metavar="N",
                   help="selection by validation rollouts, part of the policy's training: N checkpoints over the "
                        "second half of training (the last among them) each run closed loop (Vis2Plan-A*) from "
                        "validation initial states the benchmarks never use, and the best kept (an earlier one chosen, "
                        "the last stays beside it as models/policy-last.pt, for comparison); recorded in "
                        f"config.toml and metrics.json (default {dp.select}: the last checkpoint, no rollouts)")
    p.add_argument("--select-trials", type=positive_int, default=dp.select_trials, metavar="K",
                   help=f"rollouts per task per checkpoint (default {dp.select_trials})")
    p.add_argument("--select-tasks", default=dp.select_tasks,
                   help=f"the tasks rolled out: short, long, all or names (default {dp.select_tasks})")
    p.add_argument("--select-seed", type=nonneg_int, default=dp.select_seed, metavar="BASE",
                   help=f"trial-seed base of the validation initial states (default {dp.select_seed}; the "
                        "benchmarks use 0)")
    p.add_argument("--select-seeds", type=positive_int, default=dp.select_seeds, metavar="K",
                   help="candidates the selection compares: the policy trained K times, each --steps steps, with "
                        "seeds S, S+10000, ... (S: --seed; S, S+10000 E, ... with --ensemble E, whose members take "
                        "the seeds between), and the best checkpoint of them all kept (default "
                        f"{dp.select_seeds}; a long-horizon policy's success depends more on its seed than on its "
                        "checkpoint)")
    p.add_argument("--ensemble", type=positive_int, default=dp.ensemble, metavar="K",
                   help="members of the policy: it is trained K times, each --steps steps, with seeds S, S+10000, "
                        "... (S: --seed), and acts on the mean of their action chunks (default "
                        f"{dp.ensemble}; each seed's policy fails its own few task and scene combinations, "
                        "retry after retry, and the members seldom share them)")
    p.add_argument("--member-workers", type=nonneg_int, default=dp.member_workers, metavar="N",
                   help="ensemble members trained side by side, N at a time, one thread each (default "
                        f"{dp.member_workers}: all of them; on 2 cores three side by side trained about 1.3 times "
                        "faster than one after the other with both threads); 1: in turn, each with --threads")
    p.add_argument("--seed", type=nonneg_int, default=d.seed, help=f"random seed (default {d.seed})")
    p.add_argument("--threads", type=positive_int, default=d.threads, help=f"torch threads (default {d.threads})")
    add_executor_args(p, 2, "the first reading of the frames and goal scenes, and selection rollouts")
    p.set_defaults(func=run)


def run(args) -> int:
    from vis2plan.context import RunContext

    ctx = RunContext(args.run)  # a missing run is said before the heavy imports

    from dataclasses import replace

    from tqdm import tqdm

    from grounding import TrainConfig, loss_curves_png, save_bytes, train_predictor, train_reachability
    from vis2plan.rundir import LOSS_CURVES, METRICS, atomic_write

    if args.batch and args.batch > MAX_BATCH:  # 10^8 asked for 644 GiB before failing
        raise RunError(f"--batch {args.batch} is more than {MAX_BATCH} samples a step")
    if not 0.0 <= args.keyframe_goals <= 1.0:
        raise RunError(f"--keyframe-goals is a share between 0 and 1, not {args.keyframe_goals}")
    if not 0.0 <= args.cross_episode_goals <= 1.0:
        raise RunError(f"--cross-episode-goals is a share between 0 and 1, not {args.cross_episode_goals}")
    if args.still_chunks is not None and not 0.0 <= args.still_chunks <= 1.0:
        raise RunError(f"--still-chunks is a share between 0 and 1, not {args.still_chunks}")
    if args.position_scale is not None and not args.position_scale > 0:
        raise RunError(f"--position-scale is metres per unit, above 0, not {args.position_scale}")
    from grounding.config import PolicyConfig as Defaults  # light: no torch
    from sim.world import world_settings

    # the world's camera and action conventions (LIBERO's eye-in-hand camera, OSC's units)
    world = world_settings(ctx.world_name, "policy")
    for name in ("still_chunks", "position_scale", "chunk", "execute", "action_space", "gripper_loss"):  # given: over the world's
        if getattr(args, name) is not None:
            world[name] = getattr(args, name)
    chunk, execute = world.get("chunk", Defaults.chunk), world.get("execute", Defaults.execute)
    if execute > chunk:
        raise RunError(f"--execute {execute} is more actions than the chunk of {chunk} predicts")
    if args.encoder == "frozen" and args.frozen_convs < 4 and args.keypoints:
        raise RunError("--keypoints needs --frozen-convs 4 (the whole encoder frozen) or another --encoder")
    if "policy" in args.what:
        from grounding.policy.training import check_device

        try:
            check_device(args.device)
        except ValueError as e:
            raise RunError(f"--device: {e}") from None
    if args.encoder_seed < -1:
        raise RunError(f"--encoder-seed must be a seed >= 0, or -1 for each --seed's own, not {args.encoder_seed}")
    unknown = [w for w in args.what if w not in MODULES]
    if unknown:
        raise RunError(f"unknown module {unknown[0]!r} for --what; modules are {', '.join(MODULES)}")
    run, graph = ctx.run, ctx.graph
    batch = {"batch": args.batch} if args.batch else {}
    cfg = TrainConfig(seed=args.seed, threads=args.threads, **batch)
    if args.steps:
        cfg = replace(cfg, predictor_steps=args.steps, reach_steps=args.steps)
    loader = executor_from_args(args)  # the frames' and goal scenes' first reading, episode by episode
    # C's and R's frames; the policy reads its own (at its own size) through ctx.policy_data
    store = ctx.frame_store(quiet=False, executor=loader) if {"predictor", "reachability"} & set(args.what) else None
    metrics = run.read_metrics()
    curves = {}
    from grounding.policy import PolicyConfig, policy_bytes, train_candidates

    pcfg = PolicyConfig(**batch, seed=args.seed, threads=args.threads, head=args.head,
                        objects=list(graph.objects), image_size=args.policy_image_size or ctx.image_size,
                        robot_free_goals=not args.keep_robot_in_goals, keypoints=args.keypoints,
                        crop_size=args.close_up, select=args.select, select_trials=args.select_trials,
                        select_tasks=args.select_tasks, select_seed=args.select_seed,
                        select_seeds=args.select_seeds, ensemble=args.ensemble,
                        member_workers=args.member_workers, encoder=args.encoder,
                        encoder_steps=args.encoder_steps, feature_views=args.feature_views,
                        frozen_convs=args.frozen_convs, device=args.device, encoder_seed=args.encoder_seed,
                        keyframe_goals=args.keyframe_goals, cross_episode_goals=args.cross_episode_goals,
                        **world)
    if "policy" in args.what and pcfg.rolls_out():  # before any training: what the rollouts need
        from vis2plan.selection import check_selectable

        check_selectable(run, list(args.what))
        ctx.tasks(pcfg.select_tasks)
    if args.steps:
        pcfg = replace(pcfg, steps=args.steps)
    for what in args.what:
        total = {"predictor": cfg.predictor_steps, "reachability": cfg.reach_steps,
                 "policy": pcfg.training_steps()}[what]
        with tqdm(total=total, desc=what, unit="step", file=sys.stderr) as bar:
            def progress(name, step, n, loss):  # the policy's steps count every encoder, member and candidate
                if name == "features":  # the frozen encoder's features of every frame, between steps
                    bar.set_postfix_str(f"features {step / n:.0%}")
                    return
                bar.update(step - bar.n)
                bar.set_postfix(loss=f"{loss:.4f}")

            if what == "predictor":
                tr = train_predictor(store, graph, cfg, progress)
                blob = save_bytes("predictor", tr, cfg, {"node_ids": [n.id for n in graph.nodes]})
            elif what == "reachability":
                tr = train_reachability(store, cfg, progress)
                blob = save_bytes("reachability", tr, cfg)
            else:
                data = ctx.policy_data(pcfg, quiet=False, executor=loader)
                candidates = train_candidates(data, pcfg, progress, run.cache)
                # with what training filled in (the world's action bounds), the recipe's own seed
                pcfg = replace(candidates[0].cfg, seed=pcfg.seed)
                tr, chosen, last = candidates[0], None, None
                if tr.snapshots:
                    (j, chosen), report = _select(run, candidates, args)
                    if (j, chosen) != (0, pcfg.steps):
                        last = policy_bytes(candidates[0], pcfg.steps)
                    tr = candidates[j]
                    tr.metrics["selection"] = report
                if len(candidates) > 1:  # the recipe's time is all of theirs
                    tr.metrics["candidates"] = [{"seed": c.cfg.seed, "train_s": c.metrics["train_s"],
                                                 "val_mae": c.metrics.get("val_mae")} for c in candidates]
                    tr.metrics["train_s"] = sum(c.metrics["train_s"] for c in candidates)
                blob = policy_bytes(tr, chosen)
        atomic_write(run.model_path(what), blob)
        if what == "policy":
            from vis2plan.selection import LAST_POLICY

            if last is not None:
                atomic_write(run.models / LAST_POLICY, last)
            else:  # one from an earlier training would not be this policy's last checkpoint
                (run.models / LAST_POLICY).unlink(missing_ok=True)
        metrics[what] = tr.metrics
        curves[what] = tr.losses
        m = tr.metrics
        if what == "policy":
            print(f"policy ({pcfg.head} head): held-out mean absolute error of the executed actions "
                  f"{m.get('val_mae', float('nan')):.3f} (normalized units, the last step's"
                  + (f"; the mean over {len(m['members'])} members, each on its own held-out episodes"
                     if len(m.get("members", ())) > 1 else "") + f") ({m['train_s']:.0f} s)")
            if "encoder" in m:
                e = m["encoder"]
                shared = ("" if e.get("frozen_convs", 4) >= 4 else
                          f" (its first {e['frozen_convs']} convolutions shared, the rest each member's)")
                print(f"  pretrained encoder (seed {e['seed']}): {e['steps']} behaviour-cloning steps "
                      f"({e['train_s']:.0f} s{', from the run cache' if e['cached'] else ''})"
                      + (f", features of every frame in {e['feature_views']} views{shared} ({e['features_s']:.0f} s"
                         f"{', from the run cache' if e['features_cached'] else ''})" if "features_s" in e else ""))
            if "selection" in m:
                sel = m["selection"]
                several = len(set(sel["seeds"])) > 1
                label = (lambda sd, st: f"seed {sd} step {st}") if several else (lambda sd, st: f"step {st}")
                print(f"  selection by {sel['trials']} validation rollouts of {', '.join(sel['tasks'])} (trial-seed base "
                      f"{sel['seed_base']}): success " + ", ".join(f"{label(sd, st)} {v:.2f}" for sd, st, v in
                                                           zip(sel["seeds"], sel["steps"], sel["success"]))
                      + f"; kept {label(sel['chosen_seed'], sel['chosen'])} ({sel['seconds']:.0f} s)")
        elif what == "predictor":
            print(f"predictor: held-out top-1 {m.get('top1', float('nan')):.3f}, top-3 {m.get('top3', float('nan')):.3f} "
                  f"on {m.get('val_frames', 0)} frames of {len(m.get('val_episodes', []))} episodes "
                  f"({m['train_s']:.0f} s)")
        else:
            print(f"reachability: held-out ROC AUC {m.get('val_auc', float('nan')):.3f}; delta = min R over positives "
                  f"{m['delta']:.3f}, {m['delta_q']:.0%} quantile {m['delta_quantile']:.3f} ({m['train_s']:.0f} s)")
    run.write_metrics(metrics)
    old = {}
    for name in MODULES:
        if name not in curves and run.model_path(name).exists():
            old[name] = run.load_checkpoint(name).get("losses", [])
    atomic_write(run.models / LOSS_CURVES, loss_curves_png({**old, **curves}))
    if {"predictor", "reachability"} & set(args.what):  # only what was trained is recorded
        run.update_config("train", cfg)
    if "policy" in args.what:
        run.update_config("train_policy", pcfg)
    print(f"wrote {run.models}/ " + " ".join(run.model_path(w).name for w in args.what) + f" {METRICS} {LOSS_CURVES}")
    return 0


def _select(run, candidates, args):
    """The policy's selection by validation rollouts, with a progress bar."""
    from tqdm import tqdm

    from vis2plan import selection
    from vis2plan.context import RunContext

    cfg = candidates[0].cfg
    n = sum(len(c.snapshots) for c in candidates) * len(RunContext(run).tasks(cfg.select_tasks)) * cfg.select_trials
    with executor_from_args(args) as ex, tqdm(total=n, desc="selection", unit="rollout", file=sys.stderr) as bar:
        return selection.select_policy(run, candidates, ex, lambda *_: bar.update(1))
