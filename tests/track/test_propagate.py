"""The weight-free tracker on a synthetic video whose true masks are known: a hand passes in front
of one object, carries another to a new place and leaves."""

from __future__ import annotations

import numpy as np

from track.propagate import PropagateConfig, Propagator

H = W = 96


def scene(n_frames: int = 90, seed: int = 0, gap: int = 0, with_hand: bool = False):
    """Frames and true labels (1 = red block, 2 = blue disc, 3 = hand): the hand comes down over the
    disc's edge to the block, carries it right and goes back up; with ``gap`` the block hangs that
    many pixels lower, below the fingers (held by a part the camera does not show as its)."""
    rng = np.random.default_rng(seed)
    table = np.array([198, 188, 168], np.uint8)
    base = np.tile(table, (H, W, 1)).astype(np.int16) + rng.integers(-6, 7, (H, W, 1))
    base[:12] = [114, 122, 129]  # a wall at the back
    base = np.clip(base, 0, 255).astype(np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    disc = (yy - 60) ** 2 + (xx - 62) ** 2 <= 8 ** 2
    frames, labels, hands = [], [], []
    block = np.array([40, 20])  # top-left of the 10x10 block
    # the hand's top-left at its waypoints: down to the block, carry it right, let go, pass in front
    # of the disc on the way out, back up to the wall
    way = [(0, (4, 16)), (24, (26 - gap, 16)), (50, (26 - gap, 50)), (60, (40, 54)), (72, (52, 56)), (n_frames - 1, (2, 70))]
    for t in range(n_frames):
        k = max(i for i, (s, _) in enumerate(way) if s <= t) if t < way[-1][0] else len(way) - 2
        (s0, p0), (s1, p1) = way[k], way[k + 1]
        hand = np.array(p0, float) + (np.array(p1) - p0) * (t - s0) / (s1 - s0)
        img = base.copy()
        lab = np.zeros((H, W), np.int8)
        if 24 <= t <= 50:  # held between the fingers
            block = np.array([int(round(hand[0])) + 14 + gap, int(round(hand[1])) + 4])
        img[disc] = [60, 90, 200]
        lab[disc] = 2
        by, bx = block
        img[by:by + 10, bx:bx + 10] = [200, 40, 40]
        lab[by:by + 10, bx:bx + 10] = 1
        hy, hx = int(round(hand[0])), int(round(hand[1]))
        hm = np.zeros((H, W), bool)
        hm[max(0, hy):hy + 6, max(0, hx):hx + 18] = True  # palm
        hm[max(0, hy):hy + 16, max(0, hx):hx + 3] = True  # fingers
        hm[max(0, hy):hy + 16, max(0, hx + 15):hx + 18] = True
        img[hm] = [150, 152, 160]
        lab[hm] = 3
        frames.append(img)
        labels.append(lab)
        hands.append((hx + 9.0, hy + 3.0))
    if with_hand:
        return np.stack(frames), np.stack(labels), np.array(hands)
    return np.stack(frames), np.stack(labels)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def track(frames, labels, cfg=PropagateConfig()):
    p = Propagator(frames[0], labels[0], 2, True, cfg)
    st = p.start(frames[0], labels[0])
    out = [st.labels]
    for f in frames[1:]:
        out.append(p.step(st, f).copy())
    return np.stack(out)


def test_objects_are_found_again_after_the_hand_passed_and_carried():
    frames, truth = scene()
    out = track(frames, truth)
    for k in (1, 2):  # at the end the hand has gone: both objects where they are
        assert iou(out[-1] == k, truth[-1] == k) >= 0.9, k
    # the carried block is followed while in the hand
    mid = [iou(out[t] == 1, truth[t] == 1) for t in range(30, 50)]
    assert np.mean(mid) >= 0.8
    # and the hand is the hand
    assert np.mean([iou(out[t] == 3, truth[t] == 3) for t in range(5, 80)]) >= 0.7


def test_with_the_robot_given_its_hand_carries_what_it_holds_a_little_below_its_fingers():
    """The rendered hand's exact mask and position carry an object within ``hand_reach`` pixels of
    it (the pan held by the end of a handle the tracker lost), not only one it touches."""
    frames, truth, hands = scene(gap=8, with_hand=True)

    def carried(cfg):
        p = Propagator(frames[0], truth[0], 2, True, cfg)
        st = p.start(frames[0], truth[0], robot=(truth[0] == 3, hands[0]))
        out = [p.step(st, f, robot=(lab == 3, xy)).copy() for f, lab, xy in zip(frames[1:], truth[1:], hands[1:])]
        return np.mean([iou(out[t - 1] == 1, truth[t] == 1) for t in range(30, 50)])

    assert carried(PropagateConfig()) >= 0.8
    assert carried(PropagateConfig(hand_reach=3)) < 0.7  # touching only: left behind, half of it refound


def test_deterministic_and_reads_only_images():
    frames, truth = scene(40)
    a = track(frames, truth)
    b = track(frames.copy(), truth.copy())
    assert np.array_equal(a, b)


def test_a_new_episode_is_laid_out_from_the_marked_frame():
    frames, truth = scene(30)
    p = Propagator(frames[0], truth[0], 2, True)
    shifted = np.roll(frames[0], (2, -3), (0, 1))  # the same scene, a little elsewhere
    st = p.start(shifted)
    for k in (1, 2):
        assert iou(st.labels == k, np.roll(truth[0] == k, (2, -3), (0, 1))) >= 0.9


def test_an_episode_tracks_the_same_whatever_was_tracked_before_it():
    """Issue 49 item 2: the tracker of the dataset's mark is shared by every unmarked episode a
    worker tracks; an episode laid out at no shift took the marked image itself as an object's look
    and tracking wrote into it, so the next episode's masks depended on which came first (and on
    the worker count)."""
    frames, truth = scene(60)
    other, _ = scene(60, seed=1)
    p = Propagator(frames[0], truth[0], 2, True)
    marked = p.marked_image.copy()
    first = p.track(frames)
    p.track(other[::-1])
    assert np.array_equal(p.marked_image, marked)
    assert np.array_equal(p.track(frames), first)
