"""Worlds: the kitchen behind the World interface, and a new world added without touching
``grounding/`` or ``vis2plan/commands/`` (a wrapped kitchen whose camera sees no red)."""

from __future__ import annotations

import json

import pytest

from sim.kitchen import KitchenWorld
from sim.world import WORLDS, UnknownWorld, make_world, world_class, world_name_of


class RedlessKitchen(KitchenWorld):
    """The kitchen under a light without red: another world as far as the method can tell."""

    env_name = "Vis2PlanKitchenRedless-v1"
    made = 0

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        RedlessKitchen.made += 1

    def render(self):
        rgb, seg = super().render()
        rgb = rgb.copy()
        rgb[..., 0] = 0
        return rgb, seg


def test_the_kitchen_is_a_world():
    w = make_world("kitchen", render=False)
    assert isinstance(w, KitchenWorld) and set(w.task_objects) <= set(w.segmentation_ids)
    assert "turn_on_stove" in w.tasks and w.env_name == "Vis2PlanKitchen-v1"
    with pytest.raises(UnknownWorld, match="unknown world 'moon'"):
        make_world("moon")

    class Old:  # a dataset from before worlds were named
        env_name, env_args = "Vis2PlanKitchen-v1", {}

    assert world_name_of(Old()) == "kitchen"


@pytest.mark.slow
def test_a_new_world_runs_play_symbolize_and_eval(monkeypatch, tmp_path, capsys):
    from sim import PlayData
    from vis2plan.cli import main

    monkeypatch.setitem(WORLDS, "kitchen-redless", RedlessKitchen)
    assert world_class("kitchen-redless") is RedlessKitchen
    play, run = tmp_path / "play.h5", tmp_path / "run"
    assert main(["play", "--world", "kitchen-redless", "--episodes", "3", "--skills", "3-3", "--seed", "4",
                 "--out", str(play)]) == 0
    with PlayData(play) as p:
        assert p.env_name == RedlessKitchen.env_name and p.env_args["world"] == "kitchen-redless"
        frames = p.images(p.episodes[0], slice(0, 50))
        assert frames[..., 0].max() == 0 and frames[..., 2].max() > 0  # recorded in the new world
    assert main(["symbolize", str(play), "--objects", "bowl,pan,stove", "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 0
    assert main(["train", str(run), "--what", "predictor,reachability", "--steps", "40"]) == 0
    made = RedlessKitchen.made
    assert main(["eval", str(run), "--tasks", "turn_on_stove", "--trials", "1", "--policy", "oracle",
                 "--json"]) == 0
    out = capsys.readouterr().out
    res = json.loads(out[out.index("{"):])
    assert res["tasks"][0]["name"] == "turn_on_stove" and res["tasks"][0]["trials"] == 1
    assert RedlessKitchen.made >= made + 2  # the trial's world and the goals' photographer
