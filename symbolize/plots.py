"""Pictures that explain a symbolization to a person; each function returns PNG bytes.

* :func:`similarity_png`: one episode's per-object similarity curves, the robot term, the smoothed
  S_t, the chosen peaks and a thumbnail of every keyframe (the paper's skill-segmentation figure);
* :func:`clusters_png`: exemplar crops of every discovered state of one object, with the
  silhouette score of every number of clusters tried;
* :func:`graph_png`: the symbolic transition graph.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from symbolize.features.base import bboxes, square_crop  # noqa: E402
from symbolize.graph import SymbolicGraph  # noqa: E402
from symbolize.stable import Curves  # noqa: E402
from symbolize.states import ObjectClusters  # noqa: E402

_COLORS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def similarity_png(episode: str, curves: Curves, keyframe_images: list[np.ndarray], robot_weight: float,
                   max_thumbs: int = 16) -> bytes:
    """Curves of ``episode`` with its keyframes; ``keyframe_images`` are the frames at the keyframes."""
    from matplotlib.patches import ConnectionPatch

    n = len(curves.keyframes)
    T = len(curves.total) + 1
    fig = plt.figure(figsize=(16, 6.2))
    ax = fig.add_axes([0.05, 0.09, 0.93, 0.58])
    x = np.arange(T - 1)
    for i, (obj, c) in enumerate(curves.objects.items()):
        ax.plot(x, c, lw=0.8, color=_COLORS[i % len(_COLORS)], label=f"cos(f_t, f_t+1) {obj}")
    if curves.robot is not None:
        ax.plot(x, curves.robot, lw=0.8, color="0.55", ls="--", label=f"robot stillness (weight {robot_weight:g})")
    k = len(curves.objects) + (robot_weight if curves.robot is not None else 0)
    ax.plot(x, curves.smooth / k, color="k", lw=1.4, label=f"smoothed S_t / {k:g}")
    for t in curves.keyframes:
        ax.axvline(t, color="tab:red", lw=0.8, alpha=0.6)
    ax.plot(curves.keyframes, curves.smooth[curves.keyframes] / k, "v", color="tab:red", ms=6,
            label=f"{n} keyframes (peaks)")
    ax.set_ylim(-0.1, 1.05)
    ax.set_xlim(0, T - 1)
    ax.set_xlabel("frame")
    ax.set_ylabel("similarity (values below -0.1 clipped)", fontsize=8)
    ax.legend(loc="lower left", fontsize=7, ncol=3, framealpha=0.85)
    fig.text(0.05, 0.965, f"{episode}: stable states found by peaks of S_t", fontsize=10)
    shown = np.unique(np.linspace(0, n - 1, min(n, max_thumbs)).round().astype(int)) if n else []
    m = max(len(shown), 1)
    w = min(0.93 / m * 0.92, 0.12)
    for j, i in enumerate(shown):
        left = 0.05 + (j + 0.5) * 0.93 / m - w / 2
        a = fig.add_axes([left, 0.73, w, 0.2])
        a.imshow(keyframe_images[i])
        a.set_xticks([])
        a.set_yticks([])
        a.set_title(f"t={curves.keyframes[i]}", fontsize=7, pad=2)
        fig.add_artist(ConnectionPatch(xyA=(0.5, 0.0), coordsA=a.transAxes,
                                       xyB=(curves.keyframes[i], 1.05), coordsB=ax.transData,
                                       color="tab:red", lw=0.6, alpha=0.6))
    return _png(fig)


def object_crop(image: np.ndarray, mask: np.ndarray, size: int = 64) -> np.ndarray:
    box, visible = bboxes(mask[None])
    if not visible[0]:
        return np.zeros((size, size, 3), np.uint8)
    return square_crop(image, box[0], 2.0, size)


def clusters_png(obj: str, clusters: ObjectClusters, crops: dict[int, list[np.ndarray]],
                 aliases: dict[str, str] | None = None) -> bytes:
    """Rows of exemplar crops per state; a side panel of silhouette score against k."""
    aliases = aliases or {}
    k = len(clusters.states)
    per_row = max([len(v) for v in crops.values()] + [1])
    height = 1.3 * k + 1.0
    fig = plt.figure(figsize=(1.3 * per_row + 4.6, height))
    counts = np.bincount(clusters.labels, minlength=k)
    left, grid_w = 0.12, 0.62
    row_h = (1 - 0.7 / height - 0.1 / height) / k
    for s in range(k):
        bottom = 1 - 0.7 / height - (s + 1) * row_h
        name = clusters.states[s] + (f"\n({aliases[clusters.states[s]]})" if clusters.states[s] in aliases else "")
        fig.text(left - 0.01, bottom + row_h / 2, f"{name}\n{counts[s]} keyframes", ha="right", va="center", fontsize=8)
        for j, crop in enumerate(crops.get(s, [])):
            a = fig.add_axes([left + j * grid_w / per_row, bottom + 0.05 * row_h, grid_w / per_row * 0.95, row_h * 0.9])
            a.imshow(crop)
            a.set_xticks([])
            a.set_yticks([])
    side = fig.add_axes([0.81, 0.2, 0.17, 0.55])
    if clusters.scores:
        ks = sorted(clusters.scores)
        side.plot(ks, [clusters.scores[q] for q in ks], "o-", color="tab:blue")
        side.axvline(k, color="tab:red", lw=1)
    side.set_xlabel("clusters k", fontsize=8)
    side.set_ylabel("silhouette (cosine)", fontsize=8)
    side.tick_params(labelsize=7)
    sil = "single state" if clusters.silhouette is None else f"silhouette {clusters.silhouette:.2f}"
    fig.text(0.01, 1 - 0.35 / height, f"{obj}: {k} states ({sil}); exemplar crops of keyframes (their least occluded views)",
             fontsize=10, va="center")
    return _png(fig)


def graph_png(graph: SymbolicGraph, aliases: dict[str, dict[str, str]] | None = None) -> bytes:
    """Nodes labeled with their object states (aliases where given), edges with their counts."""
    import networkx as nx

    aliases = aliases or {}
    G = nx.DiGraph()
    for n in graph.nodes:
        G.add_node(n.id)
    for e in graph.edges:
        G.add_edge(e.src, e.dst, count=e.count)
    pos = nx.kamada_kawai_layout(G) if len(G) > 2 else nx.circular_layout(G)
    n = len(graph.nodes)
    size = min(16.0, 5 + 0.55 * n)
    fig, ax = plt.subplots(figsize=(size, size * 0.8))
    max_count = max([e.count for e in graph.edges] + [1])
    for e in graph.edges:
        a, b = np.array(pos[e.src]), np.array(pos[e.dst])
        bidir = G.has_edge(e.dst, e.src)
        ax.annotate("", xy=b, xytext=a, arrowprops=dict(
            arrowstyle="-|>", color="tab:blue", alpha=0.25 + 0.6 * e.count / max_count,
            lw=0.6 + 2.2 * e.count / max_count, shrinkA=24, shrinkB=24,
            connectionstyle="arc3,rad=0.12" if bidir else "arc3,rad=0"))
    for node in graph.nodes:
        parts = [f"{o}={aliases.get(o, {}).get(s, s)}" for o, s in node.state.items()]
        ax.text(*pos[node.id], f"{node.id} ({node.count})\n" + "\n".join(parts), ha="center", va="center",
                fontsize=7, bbox=dict(boxstyle="round,pad=0.3", fc="#fff8e6", ec="0.4"))
    xy = np.array(list(pos.values()))
    pad = 0.18 * max(np.ptp(xy[:, 0]), np.ptp(xy[:, 1]), 1e-3)
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_title(f"symbolic graph: {n} nodes, {len(graph.edges)} edges (arrow width = times observed)", fontsize=10)
    ax.axis("off")
    return _png(fig)


def symbol_pictures(symbols, play, aliases: dict[str, dict[str, str]] | None = None,
                    exemplars: int = 6) -> dict[str, bytes]:
    """All pictures of a symbolization: ``{file name: PNG bytes}``."""
    from sim.names import file_part
    from symbolize.tracks import make_tracks

    cfg = symbols.config
    tracks = make_tracks(cfg.tracks, play, list(cfg.objects))
    out: dict[str, bytes] = {}
    for ep in play.episodes[: max(0, cfg.plot_episodes)]:
        c = symbols.curves[ep]
        images = [play.image(ep, int(t)) for t in c.keyframes]
        out[f"similarity_{ep}.png"] = similarity_png(ep, c, images, cfg.robot_weight)
    kfs = symbols.graph.keyframes
    for o in cfg.objects:
        cl = symbols.clusters[o]
        crops: dict[int, list[np.ndarray]] = {}
        for s in range(len(cl.states)):
            idx = np.nonzero(cl.labels == s)[0]
            pick = idx[np.unique(np.linspace(0, len(idx) - 1, min(exemplars, len(idx))).round().astype(int))]
            crops[s] = []
            for i in pick:  # the views that were clustered
                ep, t = kfs[i].episode, (kfs[i].t if cl.views is None else int(cl.views[i]))
                image = play.image(ep, t)
                masks, _ = tracks.masks(ep, slice(t, t + 1), image[None])
                crops[s].append(object_crop(image, masks[o][0]))
        out[f"clusters_{file_part(o)}.png"] = clusters_png(o, cl, crops, (aliases or {}).get(o))
    out["graph.png"] = graph_png(symbols.graph, aliases)
    return out
