"""Settings of the symbolize stage, with their documented defaults."""

from __future__ import annotations

from dataclasses import dataclass, field

#: the choices of :attr:`SymbolizeConfig.repeat_keyframe`
REPEAT_KEYFRAMES = ("first", "stillest")


@dataclass
class SymbolizeConfig:
    """Every setting of ``vis2plan symbolize``; recorded in the run's ``config.toml``."""

    #: task objects, by their names in ``data.attrs["segmentation_ids"]``
    objects: list[str] = field(default_factory=list)
    #: feature extractor: ``embedded`` (offline, default) or ``siglip2:PATH``
    features: str = "embedded"
    #: where the objects' masks come from (:data:`symbolize.tracks.TRACK_SOURCES`): ``segmentation``
    #: reads the dataset's instance segmentation
    tracks: str = "segmentation"

    # --- stable states: S_t = sum_o cos(f_t, f_t+1) + robot_weight * exp(-|d eef| / robot_speed)
    #: std (frames) of the Gaussian smoothing of S_t
    sigma: float = 3.0
    #: non-maximum suppression window (frames): keyframes are at least this far apart
    nms_window: int = 10
    #: a peak must stand this far above the lower of its neighbouring valleys (units of S_t)
    min_prominence: float = 0.6
    #: a stable state lasts at least this many frames (peak width at half prominence)
    min_width: float = 3.0
    #: weight of the robot's stillness in S_t (0 gives the paper's objects-only S_t); uses
    #: ``obs/robot0_eef_pos`` when the dataset has it
    robot_weight: float = 1.0
    #: end-effector speed (m per frame) at which the robot term falls to 1/e
    robot_speed: float = 0.01
    #: the robot counts as still only when it stays so for this many frames (grey opening); 5
    #: frames = 0.5 s at 10 Hz, a short pause, while holds inside a skill are shorter (the LIBERO
    #: world's play, at 20 Hz, asks for 10)
    robot_min_still: int = 5
    #: a keyframe needs the robot term at least this high (the robot at rest: moving less than
    #: ln 2 x robot_speed per frame at 0.5); 0 keeps every peak of S_t
    robot_still: float = 0.5
    #: a hand holding something is no stable state: the robot's stillness counts only while its
    #: fingers are not stopped between ``hold_low`` and ``hold_high`` of the dataset's range of
    #: finger widths (fully closed .. fully open; from ``obs/robot0_gripper_qpos``).  Off by default
    #: (the LIBERO world's play turns it on: README, "The LIBERO world")
    hold_rule: bool = False
    hold_low: float = 0.05
    hold_high: float = 0.9

    # --- object states
    #: frames searched on either side of a keyframe for the least occluded view of each object in
    #: the same state (see :mod:`symbolize.rest_views`); 0 describes it by the keyframe's own view
    rest_window: int = 40
    #: two views show an object unmoved when its masks agree this well (IoU) where both are unhidden
    rest_iou: float = 0.8
    #: ... and unchanged when at most this share of its commonly visible pixels changed color
    rest_change: float = 0.03
    #: keyframes that the images show with an object unmoved and unchanged since the keyframe
    #: before share one state of it (false: every keyframe is clustered on its features alone)
    link_states: bool = True
    #: an object's parts that change in place (a knob, a burner: where its pixels changed between
    #: unmoved views anywhere in the dataset, see :mod:`symbolize.parts`) decide its links (both
    #: views must show one) and are clustered beside its features: a stove with a pan standing on
    #: it shows on or off only by its knob.  Off by default (the LIBERO world's play turns it on:
    #: README, "The LIBERO world"; needs ``link_states``).  A keyframe whose view shows none of an
    #: object's parts (a hand resting over the stove it just turned off) cannot tell that object's
    #: state and is dropped
    state_parts: bool = False
    #: a keyframe whose view of some object shows fewer of its pixels than this is dropped (a hand
    #: resting over the bowl it just put down, 3-7 pixels of it in sight, made a state of its own)
    min_view_px: int = 1
    #: one keyframe per stable state: a keyframe that the images show with every object unmoved and
    #: unchanged since the keyframe before, and in no other state in between (a pause after a
    #: missed grasp, a second peak in one pause), is that stable state seen again and is dropped
    #: (needs ``link_states``)
    merge_repeats: bool = True
    #: which of a stable state's keyframes stands for it when repeats are merged: ``first`` (the
    #: state as first seen at rest; a later stillness in the same state is the next sub-skill's
    #: try, such as the pause after a missed grasp) or ``stillest`` (the highest smoothed S_t)
    repeat_keyframe: str = "first"
    #: largest number of states tried per object (silhouette chooses among 2..max_states)
    max_states: int = 8
    #: the fewest states whose silhouette is within this of the best are chosen (0: the best; a
    #: tolerance merges rare states, such as a bowl put on the stove twice in six episodes)
    silhouette_tolerance: float = 0.0
    #: below this best silhouette an object is taken to have one state only
    min_silhouette: float = 0.25
    #: two states' mean features must be at least this far apart (Euclidean, in normalized units:
    #: every feature block has unit variance over the dataset; an object's parts, where it has
    #: them, are one more block); closer clusters are one state
    min_separation: float = 1.0
    #: agglomerative-clustering linkage (cosine distance)
    linkage: str = "average"
    #: neighbours of the KNN classifier that labels every frame
    knn_k: int = 5

    # --- run
    seed: int = 0
    #: processes extracting features (results do not depend on it)
    workers: int = 1
    #: episodes whose similarity curves are plotted
    plot_episodes: int = 3
    #: the world whose own symbolize settings (``sim.world.symbolize_settings``) filled in what the
    #: command line left unset; "" where none did
    world_settings: str = ""

    def check(self) -> None:
        """Raise :class:`~symbolize.tracks.SymbolizeError` (one line) on a setting out of its range."""
        import math

        from symbolize.tracks import SymbolizeError

        def need(name: str, ok, what: str) -> None:
            v = getattr(self, name)
            good = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and ok(v)
            if not good:
                raise SymbolizeError(f"{name.replace('_', '-')} must be {what}, not {v!r}")

        need("sigma", lambda v: v > 0, "more than 0 (frames)")
        need("nms_window", lambda v: v >= 1 and v == int(v), "a whole number of at least 1")
        need("min_prominence", lambda v: v >= 0, "0 or more")
        need("min_width", lambda v: v >= 0, "0 or more (frames)")
        need("robot_weight", lambda v: v >= 0, "0 or more")
        need("robot_speed", lambda v: v > 0, "more than 0 (m per frame)")
        need("robot_still", lambda v: 0 <= v <= 1, "between 0 and 1")
        need("hold_low", lambda v: 0 <= v <= 1, "between 0 and 1 (a fraction of the finger range)")
        need("hold_high", lambda v: 0 <= v <= 1, "between 0 and 1 (a fraction of the finger range)")
        if self.hold_rule and self.hold_low >= self.hold_high:
            raise SymbolizeError(f"hold-low ({self.hold_low}) must be below hold-high ({self.hold_high})")
        need("robot_min_still", lambda v: v >= 1 and v == int(v), "a whole number of at least 1")
        need("rest_window", lambda v: v >= 0 and v == int(v), "a whole number, 0 or more (frames)")
        need("rest_iou", lambda v: 0 < v <= 1, "more than 0 and at most 1")
        need("rest_change", lambda v: 0 <= v <= 1, "between 0 and 1")
        need("min_view_px", lambda v: v >= 1 and v == int(v), "a whole number of at least 1 (pixels)")
        need("max_states", lambda v: v >= 1 and v == int(v), "a whole number of at least 1")
        need("silhouette_tolerance", lambda v: 0 <= v <= 2, "between 0 and 2")
        need("min_silhouette", lambda v: -1 <= v <= 1, "between -1 and 1 (a silhouette score)")
        need("min_separation", lambda v: v >= 0, "0 or more")
        need("knn_k", lambda v: v >= 1 and v == int(v), "a whole number of at least 1")
        need("workers", lambda v: v >= 1 and v == int(v), "a whole number of at least 1")
        need("plot_episodes", lambda v: v >= 0 and v == int(v), "a whole number, 0 or more")
        need("seed", lambda v: v >= 0 and v == int(v), "a whole number, 0 or more")
        if self.repeat_keyframe not in REPEAT_KEYFRAMES:
            raise SymbolizeError(f"repeat-keyframe must be {' or '.join(REPEAT_KEYFRAMES)}, not {self.repeat_keyframe!r}")
        if self.linkage not in ("average", "complete", "single"):
            raise SymbolizeError(f"linkage must be average, complete or single, not {self.linkage!r}")

    def smoothing_window(self) -> int:
        """Frames spanned by the smoothing kernel (scipy truncates at 4 sigma)."""
        return 2 * int(4.0 * self.sigma + 0.5) + 1


def with_world_settings(cfg: SymbolizeConfig, play, given: set[str] = frozenset()) -> tuple[SymbolizeConfig, dict]:
    """``(cfg, taken)``: ``cfg`` with the settings that the world ``play`` was recorded in asks for
    (:func:`sim.world.symbolize_settings`; LIBERO's: the hold rule, support-only surroundings)
    wherever ``given`` (the settings a user gave) does not name them, and the settings so taken."""
    import dataclasses

    from sim.world import symbolize_settings, world_name_of

    world = world_name_of(play)
    taken = {k: v for k, v in symbolize_settings(world).items() if k not in given and getattr(cfg, k) != v}
    if not taken:
        return cfg, {}
    cfg = dataclasses.replace(cfg, **taken, world_settings=world)
    cfg.check()
    return cfg, taken
