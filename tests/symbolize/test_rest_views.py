"""Rest views, same-state links and the clustering they feed, on synthetic frames."""

import numpy as np

from symbolize import SymbolizeConfig
from symbolize.rest_views import rest_views
from symbolize.stable import similarity_curves
from symbolize.states import cluster_object

T, H, W = 80, 48, 64
RED, BLUE, GLOW = (200, 30, 30), (30, 30, 200), (250, 160, 40)


class Scene:
    """A fake play episode and track source: two objects, a robot, drawn on a gray table."""

    objects = ["a", "b"]
    needs_segmentation = False

    def __init__(self):
        self.boxes = {o: np.zeros((T, 4), int) for o in self.objects}  # y0, x0, y1, x1 per frame
        self.boxes["a"][:] = (10, 10, 22, 22)
        self.boxes["b"][:] = (10, 40, 18, 48)
        self.colors = {"a": np.tile(RED, (T, 1)), "b": np.tile(BLUE, (T, 1))}
        self.robot = np.zeros((T, H, W), bool)

    # the play-data side
    def num_samples(self, episode):
        return T

    def images(self, episode, sl):
        img = np.full((T, H, W, 3), 120, np.uint8)
        for o in self.objects:
            for t in range(T):
                y0, x0, y1, x1 = self.boxes[o][t]
                img[t, y0:y1, x0:x1] = self.colors[o][t]
        img[self.robot] = (60, 60, 60)
        return img[sl]

    # the track-source side
    def masks(self, episode, sl, images):
        drawn = {}
        for o in self.objects:
            m = np.zeros((T, H, W), bool)
            for t in range(T):
                y0, x0, y1, x1 = self.boxes[o][t]
                m[t, y0:y1, x0:x1] = True
            drawn[o] = m
        out = {}
        for i, o in enumerate(self.objects):  # later objects are drawn over earlier ones
            m = drawn[o] & ~self.robot
            for q in self.objects[i + 1:]:
                m &= ~drawn[q]
            out[o] = m[sl]
        return out, self.robot[sl]

    def hide(self, frames, y0, x0, y1, x1):
        self.robot[frames, y0:y1, x0:x1] = True

    def views(self, keyframes, **cfg):
        return rest_views(self, self, "demo_0", np.array(keyframes), SymbolizeConfig(**cfg))


def area(scene, o, t):
    return int(scene.masks("demo_0", slice(t, t + 1), None)[0][o].sum())


def test_an_occluded_keyframe_is_described_by_the_nearest_clear_view_of_the_same_state():
    s = Scene()
    s.hide(slice(25, 36), 8, 14, 30, 30)  # the hand rests over half of a, frames 25..35
    v = s.views([30])
    u = int(v.frames["a"][0])
    assert u in (24, 36) and area(s, "a", u) == 144 > area(s, "a", 30)
    assert int(v.frames["b"][0]) == 30  # b was never hidden: its keyframe view stays
    assert int(s.views([30], rest_window=0).frames["a"][0]) == 30  # the method before rest views


def test_views_never_cross_a_state_change_of_the_object():
    s = Scene()
    s.boxes["a"][40:] = (10, 24, 22, 36)  # a is moved at frame 40
    s.hide(slice(43, 80), 8, 28, 30, 40)  # and the hand stays over it
    u = int(s.views([50]).frames["a"][0])
    assert 40 <= u < 43  # the clear frames before the move show another state


def test_views_never_cross_a_change_of_another_object():
    s = Scene()
    s.hide(slice(15, 80), 8, 14, 30, 30)  # a hidden from frame 15 on
    assert int(s.views([30]).frames["a"][0]) < 15  # clear views of a, 15 frames back
    s.colors["b"][20:] = GLOW  # b lights up at frame 20: frames before it are another scene
    assert int(s.views([30]).frames["a"][0]) >= 20


def test_links_say_whether_an_object_kept_its_state_between_keyframes():
    s = Scene()
    s.boxes["b"][30:] = (12, 12, 18, 18)  # b is put down on a (its load) at frame 30
    s.colors["a"][50:] = GLOW  # a lights up at frame 50
    s.boxes["b"][70:] = (30, 40, 38, 48)  # b moves away at frame 70
    v = s.views([10, 40, 60, 75])
    assert v.same["a"].tolist() == [True, False, True]  # a load does not change a's state; the glow does
    assert v.same["b"].tolist() == [False, True, False]
    assert s.views([10, 40, 60, 75], rest_window=0).same["a"].tolist() == [True, False, True]


def _blob(rng, center, n, spread=0.03):
    return np.asarray(center, float) + rng.normal(0, spread, (n, len(center)))


def test_groups_keep_two_looks_of_one_state_together():
    rng = np.random.default_rng(0)
    # state 0 seen in two looks (with and without a load on it), state 1 in one
    look_a, look_b, other = [1, 0, 0, 0.2], [1, 0.6, 0, 0.2], [0, 0, 1, 0.2]
    X = np.concatenate([_blob(rng, look_a, 12), _blob(rng, look_b, 12), _blob(rng, other, 12)])
    cfg = SymbolizeConfig(min_separation=0.1)
    assert len(cluster_object(X, cfg).states) == 3  # on features alone the looks are two states
    # keyframes linked by the images: each group holds both looks of state 0, or state 1
    groups = np.concatenate([np.arange(12) // 3, np.arange(12) // 3, 10 + np.arange(12) // 4])
    c = cluster_object(X, cfg, groups)
    assert len(c.states) == 2
    assert len(set(c.labels[:24].tolist())) == 1 and c.labels[0] != c.labels[30]


def test_a_still_scene_while_the_robot_creeps_is_no_stable_state():
    feats = np.ones((100, 4))
    feats[28:32:2] = feats[68:72:2] = -1  # objects flicker: two valleys around the middle stretch
    move = np.zeros(99)
    move[32:68] = 0.012  # the robot creeps through the still middle stretch
    eef = np.concatenate([[0], np.cumsum(move)])[:, None] * [1.0, 0, 0]
    cfg = SymbolizeConfig(min_prominence=0.3, robot_min_still=5)
    kf = similarity_curves({"a": feats}, {"eef_pos": eef}, cfg).keyframes
    assert len(kf) == 2 and kf[0] < 28 and kf[1] > 72
    kept = similarity_curves({"a": feats}, {"eef_pos": eef}, SymbolizeConfig(min_prominence=0.3, robot_still=0)).keyframes
    assert len(kept) == 3  # without the rule the creeping stretch is a keyframe too


def test_a_keyframe_showing_every_object_as_the_one_before_is_a_repeat():
    s = Scene()
    s.hide(slice(28, 36), 8, 14, 30, 30)  # a missed grasp: the hand over a, nothing moves
    v = s.views([10, 40, 70])
    assert v.repeat.tolist() == [False, True, True]
    kept, w = v.without_repeats()
    assert kept.tolist() == [True, False, False] and len(w.frames["a"]) == 1 and len(w.same["a"]) == 0
    no_links = rest_views(s, s, "demo_0", np.array([10, 40, 70]), SymbolizeConfig(), links=False)
    assert not no_links.repeat.any()  # --no-links: nothing is a repeat


def test_a_stable_state_seen_again_keeps_its_stillest_keyframe():
    """The brief halt that ends a skill comes before the pause it opens: of one stable state's
    keyframes the one kept is the stillest (highest S_t), and the links between states stay."""
    s = Scene()
    s.hide(slice(28, 36), 8, 14, 30, 30)
    v = s.views([10, 40, 70])  # one stable state, seen three times
    kept, w = v.without_repeats(np.array([3.7, 3.9, 3.8]))
    assert kept.tolist() == [False, True, False] and w.frames["a"].tolist() == [v.frames["a"][1]]
    assert v.without_repeats(np.array([3.9, 3.9, 3.8]))[0].tolist() == [True, False, False]  # the first of equals
    s = Scene()
    s.boxes["b"][50:55] = (30, 40, 38, 48)  # b lifted away and put back between 30 and 60
    v = s.views([10, 30, 60])
    kept, w = v.without_repeats(np.array([3.0, 3.5, 3.2]))
    assert kept.tolist() == [False, True, True] and w.same["b"].tolist() == [True] and not w.repeat.any()


def test_a_change_between_two_keyframes_in_one_state_keeps_the_second():
    s = Scene()
    s.colors["a"][25:45] = GLOW  # a lights up and goes out again between keyframes 10 and 60
    s.boxes["b"][50:55] = (30, 40, 38, 48)  # b is lifted away and put back
    v = s.views([10, 60])
    assert v.same["a"].tolist() == [True] and v.same["b"].tolist() == [True]  # the end states agree
    assert v.repeat.tolist() == [False, False]  # but the frames in between show the changes
    s = Scene()
    s.boxes["b"][50:55] = (30, 40, 38, 48)  # only b, lifted away and put back
    assert s.views([10, 60]).repeat.tolist() == [False, False]
    kept, w = s.views([10, 30, 60]).without_repeats()  # 30 repeats 10; 60 comes after b's trip
    assert kept.tolist() == [True, False, True] and w.same["b"].tolist() == [True]
