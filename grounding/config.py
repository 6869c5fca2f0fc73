"""Settings of the learned modules (light: no torch, so the CLI can show their defaults)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TrainConfig:
    """Settings of ``vis2plan train`` (predictor and reachability)."""

    image_size: int = 48
    width: int = 16  # channels of the first conv layer
    embed_dim: int = 64  # dimension of phi and psi
    predictor_steps: int = 1500
    reach_steps: int = 3000
    batch: int = 256
    lr: float = 1e-3
    #: positives are future frames t + k, k ~ Geometric(1 - gamma): mean 1 / (1 - gamma) frames
    gamma: float = 0.97
    shift: int = 2  # pixels of random-shift augmentation
    val_fraction: float = 0.15
    rest_window: int = 3  # frames around a keyframe that count as resting in its node
    delta_quantile: float = 0.05  # the low quantile recorded beside delta = min R over positives
    #: largest gradient norm of a reachability update (0: no clipping); without it a run could
    #: collapse at the learning rate's peak to R = 0 everywhere (held-out AUC 0.44 on the test data)
    reach_grad_clip: float = 1.0
    seed: int = 0
    threads: int = 2


#: views of the images the closed loop averages the policy's chunk over (``Policy(views=...)``)
DEFAULT_VIEWS = 8


#: how far apart the seeds of one recipe's members and candidates are (:meth:`PolicyConfig.member_seeds`)
SEED_STRIDE = 10000

#: ``PolicyConfig.encoder``: how the ensemble's members get their image features
POLICY_ENCODERS = ("frozen", "finetune", "end-to-end")
#: ``PolicyConfig.action_space``: what a chunk is (see there)
ACTION_SPACES = ("position", "delta")
#: ``PolicyConfig.gripper_loss``: how the regression head learns the gripper command
GRIPPER_LOSSES = ("mse", "bce")


@dataclass
class PolicyConfig:
    """Settings of the goal-conditioned policy and its training."""

    image_size: int = 48
    width: int = 16
    chunk: int = 16  # actions predicted
    execute: int = 8  # actions executed before the policy is asked again
    #: "regression" (default: with this data and CPU budget it reached far higher success than
    #: flow matching, see the closing notes) or "flow" (flow matching, as the paper's AdaFlow)
    head: str = "regression"
    flow_steps: int = 10  # Euler steps when sampling the flow
    horizon_min: int = 10
    horizon_max: int = 120
    #: share of training goals that are the next keyframe (the end of the transition under way),
    #: which is what Vis2Plan gives the policy as a subgoal; the rest are H frames ahead
    keyframe_goals: float = 0.7
    #: share of those keyframe goals replaced by a keyframe of the same node from any episode (the
    #: kind of subgoal image Vis2Plan's grounding picks: a dataset image of the node, seldom the
    #: episode's own future); 0: always the episode's own next keyframe. 0.5 lifted long-horizon
    #: success by 0.063 (standard error 0.026) over 3 training seeds on 2 play seeds
    #: (docs/experiments.md). The frozen encoder always learns from the episode's own goals
    cross_episode_goals: float = 0.5
    #: share of the training samples kept whose chunk is still (the hand moves less than
    #: ``STILL_M``, the wrist turns less than ``STILL_ROTATION`` of its range and the gripper command
    #: keeps its sign over the whole chunk): the pauses of play, between sub-skills and at their
    #: starts. A policy taught to stay where play paused stalls at the same sights, sooner at a high
    #: control rate, where one chunk spans less time (LIBERO's 20 Hz: 0.8 s); 1: all kept. The
    #: closed loop, not the policy, says when a goal is reached, so staying need not be learned
    still_chunks: float = 1.0
    #: how the members get their image features. "frozen": one encoder, trained end to end by
    #: behaviour cloning for :attr:`encoder_steps` steps with the seed :attr:`encoder_seed` (the
    #: recipe's own loss, goals and augmentation), then frozen; the features of every frame in
    #: :attr:`feature_views` views (the first as it is, the others randomly shifted as in training)
    #: are computed once, and each member trains only its trunk and head on them, :attr:`steps`
    #: steps. "finetune": the members start from that encoder (their trunks and heads fresh) and
    #: train all of it, :attr:`steps` steps each. "end-to-end": each member trains its own encoder
    #: from scratch for all its :attr:`steps` (the recipe until frozen matched it: three members of
    #: 12000 steps, about 28 minutes on 2 cores, against about 5.5 minutes per training seed frozen)
    encoder: str = "frozen"
    encoder_steps: int = 8000
    #: the frozen encoder's training seed, the same whatever :attr:`seed` is: the encoder is trained
    #: once per run and play data (and kept in the run's cache), like C and R, and the training
    #: seeds vary the members; -1: each training seed's own encoder
    encoder_seed: int = 0
    #: 8 views held long-horizon success where 3 lost it (the members see as many shifted views of
    #: each frame as a few passes over the data would draw)
    feature_views: int = 8
    #: "frozen": how much of the encoder is shared and frozen. 4: all of it (its four convolutions
    #: and its linear layer), the members train their trunks and heads on its features; 1-3: its
    #: first convolutions only, the members train the remaining ones and the linear layer (their
    #: own, from their seeds) on the cached maps, which keep where things are
    frozen_convs: int = 4
    #: per member (:attr:`ensemble`): its trunk's and head's steps on the frozen features, or
    #: (``encoder="end-to-end"``) its whole network's (that recipe was measured with 12000).
    #: 16000 did as well as 20000 on held-out play, at four fifths of the time
    steps: int = 16000
    batch: int = 128
    lr: float = 1e-3
    shift: int = 3
    val_fraction: float = 0.15
    seed: int = 0
    threads: int = 2
    #: where the policy trains: "cpu", or "cuda" on a machine with a GPU (members then train in
    #: turn on it; the checkpoint and inference stay on the CPU). Weights depend on it
    device: str = "cpu"
    objects: list[str] = field(default_factory=list)  # the graph's, set at training
    use_images: bool = True  # False: proprioception and object boxes only (an ablation)
    #: "position": the chunk is the end effector's future positions relative to now (plus rotation
    #: and gripper commands), executed by moving toward each in turn; "delta": the raw actions
    action_space: str = "position"
    #: paint the robot out of goal images (training and execution): a goal then says where the
    #: objects should be, not where the gripper was when the frame was recorded, so the policy
    #: cannot take the shortcut of flying to the goal's gripper position before grasping
    robot_free_goals: bool = True
    #: a close-up of the gripper (``crop_window`` pixels of the full frame around the robot's
    #: mask, at ``crop_size``) beside the whole scene: grasping a handle or pushing a knob lever is
    #: decided by a few pixels that the scene image at ``image_size`` averages away (a stand-in for
    #: the wrist camera of LIBERO's robots); 0 turns it off
    crop_size: int = 32
    crop_window: int = 40
    #: a wrist camera's stream in the play data (e.g. ``obs/robot0_eye_in_hand_image``): its image,
    #: at ``crop_size``, is the close-up instead of the crop around the gripper; "" for the crop
    #: (the world says which, see ``World.policy_settings``)
    wrist_camera: str = ""
    #: action units per metre of error when a position chunk is steered (the world's: the
    #: kitchen's actions are metres, LIBERO's OSC deltas are normalised)
    position_gain: float = 1.0
    #: metres of end-effector displacement per unit of the position chunk the network predicts: the
    #: regression's error weighs a position by the square of its displacement in these units beside
    #: the wrist and gripper commands' (whose range is 1). At a high control rate a chunk spans little
    #: motion (LIBERO's 20 Hz: a few cm), so a smaller unit gives the positions their weight back
    position_scale: float = 0.3
    #: a gripper whose simulator acts on the command's sign (robosuite's) opens and shuts when a
    #: predicted command wavers about 0 at a grasp: > 0 sends +-1, changed only once a prediction
    #: is past this margin on the other side; 0 sends the prediction as it is (the kitchen's command
    #: is the fingers' opening)
    gripper_hold: float = 0.0
    #: how the regression head learns the gripper command: "mse" as the other values, or "bce" as
    #: open or shut (a gripper that acts on the command's sign: robosuite's), its prediction then
    #: ``2 * sigmoid(logit) - 1`` (see :class:`grounding.policy.heads.RegressionHead`)
    gripper_loss: str = "mse"
    #: learned keypoints (a spatial softmax) in each image encoder, beside the flattened features:
    #: where the gripper is relative to a rim or a handle, to a fraction of a pixel; 0 for none
    keypoints: int = 0
    #: the world's action bounds, which actions are scaled by (filled from the play data at training)
    action_high: list[float] = field(default_factory=list)
    #: selection by validation rollouts (part of training, as robomimic keeps the checkpoint with the
    #: best rollout success): this many checkpoints, evenly spaced over the second half of training
    #: and the last among them, each run closed loop (Vis2Plan-A*) ``select_trials`` times on each
    #: of ``select_tasks`` from initial states of trial-seed base ``select_seed``, which the
    #: benchmarks never use (they use base 0); the best mean success is kept (ties: subgoal rate,
    #: then the later). 0 or 1: the last checkpoint, no rollouts
    select: int = 0
    select_trials: int = 2
    select_tasks: str = "long"
    select_seed: int = 1000
    #: candidates trained, each :attr:`steps` steps, with the seeds :meth:`candidate_seeds`; the
    #: rollouts then compare the checkpoints of all of them (a few seeds of the recipe's own, as
    #: selection by validation rollouts may): a long-horizon policy's success depends on its seed
    #: far more than on its checkpoint. 1: one training, of :attr:`seed`
    select_seeds: int = 1
    #: members of the policy: it is trained this many times, each :attr:`steps` steps, with the
    #: seeds :meth:`member_seeds`, and acts on the mean of their chunks. Each seed's policy has its
    #: own (task, scene) combinations where it fails every retry the same way, and they seldom
    #: coincide across seeds: the members fill each other's gaps. 1: one network
    ensemble: int = 3
    #: members trained side by side, this many at a time (0: all of them), each with one thread
    #: (forked from the process holding the play data, which OpenMP allows only for one-thread
    #: children): on 2 cores two side by side ran at 21.6 steps/s together and three at 21.2, one
    #: with both threads at 16-18. 1: in turn, each with :attr:`threads` threads. A member's weights
    #: depend on its seed and its thread count only
    member_workers: int = 0

    def training_steps(self) -> int:
        """Optimizer steps of the whole recipe: every candidate's encoder (``frozen``) and members."""
        encoder = self.encoder_steps if self.encoder in ("frozen", "finetune") else 0
        return (encoder + self.steps * max(1, self.ensemble)) * max(1, self.select_seeds)

    def member_seeds(self) -> list[int]:
        """The training seeds of the :attr:`ensemble` members: :attr:`seed` first, then
        ``seed + SEED_STRIDE * m`` (apart from other recipe seeds' while seeds stay below the stride)."""
        return [self.seed + SEED_STRIDE * m for m in range(max(1, self.ensemble))]

    def candidate_seeds(self) -> list[int]:
        """The seeds of the :attr:`select_seeds` candidates: :attr:`seed` first, then ``SEED_STRIDE``
        apart per member (a candidate's members take the seeds from its own, :meth:`member_seeds`)."""
        return [self.seed + SEED_STRIDE * max(1, self.ensemble) * j for j in range(max(1, self.select_seeds))]

    def rolls_out(self) -> bool:
        """Whether training ends with selection rollouts (several checkpoints or candidates)."""
        return self.select > 1 or self.select_seeds > 1

    def selection_steps(self) -> list[int]:
        """The training steps whose checkpoints :attr:`select` compares (the last one included)."""
        if self.select <= 1:
            return [self.steps]
        half = self.steps // 2
        return sorted({half + round(k * (self.steps - half) / self.select) for k in range(1, self.select + 1)})


#: how ``vis2plan eval`` gives a task its goal (EvalConfig.goals)
GOAL_MODES = ("stages", "final")


@dataclass
class EvalConfig:
    """Settings of ``vis2plan eval``, recorded as ``[eval]`` in the run's ``config.toml``."""

    tasks: str = "short,long"
    trials: int = 5
    seed: int = 0  # of the trials' perturbations
    planner: str = "astar"
    method: str = "vis2plan"
    controller: str = "learned"
    #: steps a trial may take, by the task's horizon
    budget_short: int = 400
    budget_long: int = 1400
    #: steps without a new labelled state before the learned controller withdraws and retries (0: never)
    retry_after: int = 160
    #: steps without a new labelled state in which the hand stayed within ``stall_m`` of where it
    #: is before the learned controller withdraws and retries, sooner than ``retry_after`` (a policy
    #: hovering where the play's operator paused; 0: off). Read from the robot's own proprioception
    stall_after: int = 0
    stall_m: float = 0.01
    #: the learned policy's test-time augmentation (see ``DEFAULT_VIEWS``)
    views: int = DEFAULT_VIEWS
    #: metres of a position chunk's lag carried into the next chunk (``Policy(carry_m=...)``): its
    #: targets go on from the last chunk's last target, not from where the hand is; 0: off
    carry_m: float = 0.0
    #: a position chunk's targets kept inside the box of the play's hand positions grown by this many
    #: metres (the workspace the play covered: a real robot's workspace limits); None: unbounded
    workspace_m: float | None = None
    #: the GSR baseline's subgoal: this many frames ahead on its frame path
    lookahead: int = 3
    #: steps between the frames kept of each task's first rollout (the contact sheet)
    record_every: int = 25
    #: seconds a PDDL planner may take per query
    timeout: float = 60.0
    #: how a task's goal is given (:data:`GOAL_MODES`): ``stages``, its stages' goal images in order,
    #: each reached before the next is shown; ``final``, its final goal image only, the stages reached
    #: in any order the method finds
    goals: str = "stages"

    def budget(self, horizon: str) -> int:
        return {"short": self.budget_short, "long": self.budget_long}[horizon]
