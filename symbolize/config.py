"""Settings of the symbolize stage, with their documented defaults."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SymbolizeConfig:
    """Every setting of ``vis2plan symbolize``; recorded in the run's ``config.toml``."""

    #: task objects, by their names in ``data.attrs["segmentation_ids"]``
    objects: list[str] = field(default_factory=list)
    #: feature extractor: ``embedded`` (offline, default) or ``siglip2:PATH``
    features: str = "embedded"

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
    #: the robot counts as still only when it stays so for this many frames (grey opening)
    robot_min_still: int = 7

    # --- object states
    #: largest number of states tried per object (silhouette chooses among 2..max_states)
    max_states: int = 8
    #: the fewest states whose silhouette is within this of the best are chosen
    silhouette_tolerance: float = 0.03
    #: below this best silhouette an object is taken to have one state only
    min_silhouette: float = 0.25
    #: two states' mean features must be at least this far apart (Euclidean, in normalized units:
    #: every feature block has unit variance over the dataset); closer clusters are one state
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

    def smoothing_window(self) -> int:
        """Frames spanned by the smoothing kernel (scipy truncates at 4 sigma)."""
        return 2 * int(4.0 * self.sigma + 0.5) + 1
