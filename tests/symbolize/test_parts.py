"""An object's parts (symbolize.parts) on a drawn stove: a knob that turns, a burner that glows, a
pan that may stand on the burner and a hand that may hide the knob."""

from __future__ import annotations

import numpy as np

from symbolize.config import SymbolizeConfig
from symbolize.parts import find_parts, link_evidence, part_descriptors, shows_parts, unlink_unseen
from symbolize.rest_views import RestViews
from symbolize.states import cluster_object

S = 64


def stove(on: bool, pan: bool = False, hand: bool = False, rng=None):
    """``(image, stove mask, covered)``: a grey plate (rows 20-49, cols 16-45) with a knob above
    it (its pointer upright when off, lying when on) and a burner in its middle, red when on; a
    pan's pixels over the burner and a hand's over the knob cover the stove there."""
    rng = rng or np.random.default_rng(0)
    img = np.full((S, S, 3), 200, np.uint8)  # the table
    m = np.zeros((S, S), bool)
    m[20:50, 16:46] = True
    m[8:20, 20:32] = True  # the knob
    img[m] = 110
    img[8:20, 20:32] = 90
    if on:
        img[13:15, 20:32] = 10
    else:
        img[8:20, 25:27] = 10
    img[30:42, 26:38] = (220, 40, 30) if on else (70, 70, 70)
    img = np.clip(img.astype(int) + rng.integers(-3, 4, img.shape), 0, 255).astype(np.uint8)
    cover = np.zeros((S, S), bool)
    if pan:
        cover[27:46, 22:42] = True
    if hand:
        cover[4:22, 17:35] = True
    img[cover] = 40
    return img, m & ~cover, cover


def _views(pairs):
    """RestViews of one episode whose consecutive keyframes are the given (view, view) pairs."""
    cfg = SymbolizeConfig()
    evidence = [link_evidence(a[1], a[2], a[0], b[1], b[2], b[0], cfg) for a, b in pairs]
    n = len(pairs) + 1
    return RestViews({"stove": np.arange(n)}, {"stove": np.ones(n - 1, bool)}, np.zeros(n, bool),
                     {"stove": evidence})


def test_the_parts_are_where_the_stove_changes_without_moving():
    views = [_views([(stove(False), stove(True)), (stove(True), stove(False, rng=np.random.default_rng(1)))])]
    parts = find_parts(views, ["stove"])["stove"]
    # the grid over the stove's box (rows 8-49, cols 16-45): the knob's cells at the top, the
    # burner's in the middle, none in the plate's corners
    assert parts[:4, 2:9].any() and parts[8:13, 5:12].any()
    assert not parts[-2:].any() and not parts[:, :2].any() and not parts[:, -2:].any()


def test_a_link_needs_a_part_in_sight_in_both_views():
    learn = _views([(stove(False), stove(True)), (stove(True), stove(False))])
    parts = find_parts([learn], ["stove"])
    # the pan on the burner in both, the knob in sight: the comparison can see the knob turn
    seen = _views([(stove(True, pan=True), stove(True, pan=True, rng=np.random.default_rng(2)))])
    # the pan on the burner, then a hand over the knob: nothing of the state is seen in both
    unseen = _views([(stove(True, pan=True), stove(False, hand=True))])
    assert unlink_unseen([learn, seen, unseen], parts) == 1
    assert seen.same["stove"].all() and not unseen.same["stove"].any() and not unseen.repeat.any()


def test_with_its_parts_a_stove_under_a_pan_is_told_on_from_off():
    """Features that cannot tell on from off once the pan stands on the burner; the parts' cells
    that both views show (the knob) can."""
    rng = np.random.default_rng(3)
    learn = _views([(stove(False), stove(True)), (stove(True), stove(False))])
    cells = find_parts([learn], ["stove"])["stove"]
    kinds = [(on, pan) for on in (False, True) for pan in (False, True) for _ in range(6)]
    shots = [stove(on, pan=pan, rng=rng) for on, pan in kinds]
    on = np.array([k[0] for k in kinds])
    pan = np.array([k[1] for k in kinds])
    # features: the pan says everything, the glow a little, and only where no pan hides it
    X = 1.0 + np.stack([pan * 3.0, (on & ~pan) * 1.0, np.zeros(len(kinds))], 1) + rng.normal(0, 0.05, (len(kinds), 3))
    cfg = SymbolizeConfig(min_separation=0.0)
    without = cluster_object(X, cfg)
    images, masks, covered = (np.array(a) for a in zip(*shots))
    P = part_descriptors(images, masks, covered, cells)
    assert np.isnan(P[pan]).any() and not np.isnan(P[~pan]).any()  # the burner's cells under the pan
    with_parts = cluster_object(X, cfg, parts=P)
    mixed = lambda labels: any(0 < on[labels == k].mean() < 1 for k in np.unique(labels))  # noqa: E731
    assert mixed(without.labels) and not mixed(with_parts.labels)


def test_an_object_that_rarely_changes_in_place_has_no_parts():
    """One colour change among many comparisons (a pan nudged once) makes no parts; the same change
    among few does."""
    change = (stove(False), stove(True))
    still = [(stove(False, rng=np.random.default_rng(i)), stove(False, rng=np.random.default_rng(i + 1)))
             for i in range(2, 13)]
    assert not find_parts([_views([change, *still])], ["stove"])["stove"].any()  # 1 in 12
    assert find_parts([_views([change, *still[:2]])], ["stove"])["stove"].any()  # 1 in 3


def test_a_view_that_hides_every_part_shows_no_state():
    """A hand over the knob and a pan on the burner leave nothing of the stove's parts in sight:
    that view is marked for dropping; a view with the knob in sight beside the pan is not."""
    views = [_views([(stove(False), stove(True)), (stove(True), stove(False, rng=np.random.default_rng(1)))])]
    parts = find_parts(views, ["stove"])["stove"]
    shots = [stove(True), stove(False), stove(False, pan=True), stove(False, pan=True, hand=True)]
    P = part_descriptors(*(np.array(a) for a in zip(*shots)), parts)
    assert shows_parts({"stove": P}, 4).tolist() == [True, True, True, False]
    assert shows_parts({}, 3).tolist() == [True] * 3  # no object with parts: every view stays


def test_only_an_object_that_changes_in_place_has_parts(small_play):
    """In kitchen play the stove turns on and off in place and has parts; the bowl and the pan,
    only ever moved, have none, and symbolizing with parts keeps the graph's nodes."""
    from sim import PlayData
    from symbolize import SymbolizeConfig, symbolize

    with PlayData(small_play) as play:
        s = symbolize(play, SymbolizeConfig(objects=["bowl", "pan", "stove"], state_parts=True, plot_episodes=0))
        off = symbolize(play, SymbolizeConfig(objects=["bowl", "pan", "stove"], plot_episodes=0))
    assert set(s.parts) == {"stove"} and s.parts["stove"].sum() >= 2 and off.parts == {}
    def states(sy):
        return {tuple(sorted(n.state.items())) for n in sy.graph.nodes}

    assert states(s) == states(off)


def test_two_states_apart_by_their_parts_alone_are_two():
    """Features that barely differ (a stove's tracked mask, its look at large) and parts that
    clearly do (its burner lit or not): the states must lie apart on both together, not on the
    features alone."""
    rng = np.random.default_rng(4)
    on = np.repeat([False, True], 12)
    X = 1.0 + rng.normal(0, 0.05, (len(on), 3))
    P = np.where(on[:, None], 0.8, 0.2) + rng.normal(0, 0.02, (len(on), 6))
    P[::5, :3] = np.nan  # some cells hidden in some views
    cfg = SymbolizeConfig()
    assert cluster_object(X, cfg).states == ["s0"]
    c = cluster_object(X, cfg, parts=P)
    assert len(c.states) == 2 and (c.labels == c.labels[0]).sum() == 12 and len(set(c.labels[on])) == 1
