"""Units of the symbolizer on hand-made inputs."""

import numpy as np
import pytest

from symbolize import SymbolizeConfig
from symbolize.features.base import Block
from symbolize.graph import ObjectInfo, SymbolicGraph, build_graph
from symbolize.normalize import BlockNormalizer, cosine_consecutive
from symbolize.stable import find_keyframes, robot_motion, robot_term, similarity_curves
from symbolize.states import cluster_object


def test_keyframes_are_the_plateaus_including_the_ends():
    cfg = SymbolizeConfig(sigma=1.0, min_prominence=0.3, min_width=4, nms_window=5)
    s = np.full(100, 2.0)
    s[0:12] = 3.0  # stable at the very start
    s[40:55] = 3.0
    s[60:62] = 2.9  # too brief to be a stable state
    s[88:] = 3.0  # and at the very end
    from scipy.ndimage import gaussian_filter1d
    kf = find_keyframes(gaussian_filter1d(s, 1.0), cfg)
    assert len(kf) == 3
    assert 0 <= kf[0] < 12 and 40 <= kf[1] < 55 and kf[2] >= 88


def test_robot_term_ignores_brief_stops():
    v = np.full(40, 0.03)
    v[10:13] = 0.0  # 3 still frames inside a motion
    v[25:35] = 0.0  # a real pause
    r = robot_term(v, 0.01, 7)
    assert r[10:13].max() < 0.1
    assert r[27:33].min() > 0.99


def test_robot_motion_counts_rotation_and_fingers():
    pos = np.zeros((3, 3))
    quat = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [np.cos(0.1), 0, 0, np.sin(0.1)]])
    grip = np.array([[0.06, -0.06], [0.03, -0.03], [0.03, -0.03]])
    m = robot_motion({"eef_pos": pos, "eef_quat": quat, "gripper_qpos": grip})
    assert m[0] == pytest.approx(0.06)  # fingers closed by 3 cm each
    assert m[1] == pytest.approx(0.05 * 0.2, rel=1e-3)  # 0.2 rad about z


def test_cosine_consecutive_and_normalizer():
    X = np.array([[1, 0, 5.0], [1, 0, 5.0], [0, 1, 5.0], [np.nan, np.nan, np.nan]], np.float32)
    norm = BlockNormalizer.fit(X, [Block("a", 0, 2), Block("b", 2, 3)])
    c = cosine_consecutive(norm(X))
    assert c[0] == pytest.approx(1.0) and c[1] < 0 and c[2] == 0.0


def _blobs(rng, centers, n):
    return np.concatenate([c + 0.05 * rng.normal(size=(n, len(c))) for c in centers])


def test_clustering_finds_the_number_of_states_by_silhouette():
    rng = np.random.default_rng(0)
    centers = [np.eye(6)[i] * 3 for i in range(3)]
    X = _blobs(rng, centers, 20)
    order = rng.permutation(len(X))
    cl = cluster_object(X[order], SymbolizeConfig())
    assert len(cl.states) == 3 and cl.silhouette > 0.8
    assert cl.labels[0] == 0  # named by first appearance
    truth = np.repeat(np.arange(3), 20)[order]
    from sklearn.metrics import adjusted_rand_score
    assert adjusted_rand_score(truth, cl.labels) == 1.0


def test_an_object_seen_in_one_state_only_has_one_state():
    rng = np.random.default_rng(1)
    X = 0.01 * rng.normal(size=(30, 5)) + 1.0
    cl = cluster_object(X - X.mean(0), SymbolizeConfig())
    assert cl.states == ["s0"] and cl.silhouette is None and set(cl.labels) == {0}
    assert cluster_object(np.ones((5, 3)), SymbolizeConfig()).states == ["s0"]


def test_build_graph_counts_transitions_within_episodes_only():
    objs = {"bowl": ObjectInfo(["s0", "s1"]), "stove": ObjectInfo(["s0", "s1"])}
    kf = [("demo_0", 5, {"bowl": "s0", "stove": "s0"}), ("demo_0", 50, {"bowl": "s1", "stove": "s0"}),
          ("demo_0", 90, {"bowl": "s1", "stove": "s0"}), ("demo_0", 120, {"bowl": "s0", "stove": "s0"}),
          ("demo_1", 3, {"bowl": "s0", "stove": "s0"}), ("demo_1", 40, {"bowl": "s1", "stove": "s0"}),
          ("demo_1", 80, {"bowl": "s1", "stove": "s1"})]
    g = build_graph(objs, kf)
    assert [n.id for n in g.nodes] == ["n0", "n1", "n2"]
    assert [(n.count) for n in g.nodes] == [3, 3, 1]
    assert [(e.src, e.dst, e.count, e.episodes) for e in g.edges] == [
        ("n0", "n1", 2, 2), ("n1", "n0", 1, 1), ("n1", "n2", 1, 1)]
    back = SymbolicGraph.from_json(g.to_json())
    assert back.to_json() == g.to_json()
    d = g.to_dict()
    assert list(d) == ["version", "objects", "nodes", "edges", "keyframes"]
    assert d["keyframes"][0] == {"episode": "demo_0", "t": 5, "node": "n0"}


def test_similarity_curves_without_robot_are_the_papers():
    cfg = SymbolizeConfig(sigma=1.0, robot_weight=0.0)
    f = {"a": np.tile(np.array([[1.0, 0.0]], np.float32), (40, 1))}
    c = similarity_curves(f, {"eef_pos": np.zeros((40, 3))}, cfg)
    assert c.robot is None and np.allclose(c.total, 1.0)


def test_a_hand_holding_something_is_no_stable_state():
    """Two pauses of a still scene: the hand holding an object pressed onto the table (fingers
    stopped part-way), then resting with its fingers shut on nothing. Only the second is a stable
    state; without the hold rule both are."""
    from symbolize.stable import finger_width, hold_band, holding

    T = 120
    feats = {"a": np.tile(np.array([[1.0, 0.0]], np.float32), (T, 1))}
    eef = np.zeros((T, 3))
    eef[:, 2] = np.concatenate([np.linspace(0.3, 0.1, 30), np.full(25, 0.1), np.linspace(0.1, 0.3, 20),
                                np.full(25, 0.3), np.linspace(0.3, 0.5, 20)])
    width = np.full(T, 0.04)  # open while moving
    width[25:58] = 0.011  # closed on the object, before, during and after the first pause
    width[75:100] = 0.0  # shut on nothing while resting
    grip = np.stack([width / 2, -width / 2], 1)
    np.testing.assert_allclose(finger_width(grip), width)
    band = hold_band(np.concatenate([width, [0.0, 0.04]]), 0.05, 0.9)
    assert band[0] < 0.011 < band[1] and not holding(grip, band)[85] and not holding(grip, band)[0]
    cfg = SymbolizeConfig(sigma=1.0, min_prominence=0.3, nms_window=5)
    proprio = {"eef_pos": eef, "gripper_qpos": grip}
    with_rule = similarity_curves(feats, proprio, cfg, band).keyframes
    without = similarity_curves(feats, proprio, cfg).keyframes
    assert [bool(30 <= k < 55) for k in without].count(True) == 1
    assert not any(30 <= k < 55 for k in with_rule)
    assert sum(75 <= k < 100 for k in with_rule) == 1
    assert hold_band(np.full(10, 0.04), 0.05, 0.9) is None  # fingers that never move
