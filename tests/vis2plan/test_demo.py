"""The demo's expected total: stages that ran count as they took, the rest scale with the machine."""

from dataclasses import replace

import pytest

from vis2plan.demo import PROFILES, STAGE_COSTS, expected_total, stage_units

FIRST = ("play", "symbolize", "export", "compare")


def _after_predictor(profile, predictor_s: float) -> dict:
    t = {name: {"seconds": 10.0, "status": "ran"} for name in FIRST}
    t["train predictor"] = {"seconds": predictor_s, "status": "ran"}
    return t


def _cost(profile, name: str, n_tasks: int = 9) -> float:
    fixed, per_unit = STAGE_COSTS[name]
    return fixed + per_unit * stage_units(profile, n_tasks)[name]


@pytest.mark.parametrize("name", ["quick", "default"])
def test_the_estimate_is_the_stage_costs_on_the_measured_machine_and_scales_with_a_slower_one(name):
    p = PROFILES[name]
    rest = sum(_cost(p, n) for n in STAGE_COSTS if n != "train predictor")
    own = _cost(p, "train predictor")
    total, left, speed = expected_total(p, 9, _after_predictor(p, own))
    assert speed == pytest.approx(1.0) and left == pytest.approx(rest) and total == pytest.approx(40 + own + rest)
    total, left, speed = expected_total(p, 9, _after_predictor(p, 2 * own))  # half as fast
    assert speed == pytest.approx(0.5) and left == pytest.approx(2 * rest) and total == pytest.approx(40 + 2 * own + 2 * rest)


def test_more_work_is_expected_to_take_longer_and_stages_already_done_are_not_counted_again():
    q = PROFILES["quick"]
    bigger = replace(q, reach_steps=4 * q.reach_steps, policy_steps=4 * q.policy_steps, trials=3)
    t = _after_predictor(q, _cost(q, "train predictor"))
    assert expected_total(bigger, 9, t)[1] > expected_total(q, 9, t)[1]
    t["train reachability"] = {"seconds": 5.0, "status": "ran"}
    _, left, _ = expected_total(q, 9, t)
    assert left == pytest.approx(sum(_cost(q, n) for n in STAGE_COSTS if n not in ("train predictor", "train reachability")))
