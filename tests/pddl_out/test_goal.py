import pytest

from pddl_out import GoalError, parse_goal

STATES = {"bowl": ["s0", "s1", "s2"], "pan": ["s0", "s1"], "stove": ["s0", "s1"]}
ALIASES = {"bowl": {"s2": "on_stove"}, "stove": {"s1": "on"}}


@pytest.mark.parametrize("text, expected", [
    ("bowl=s2 & stove=s1", {"bowl": "s2", "stove": "s1"}),
    ("bowl is on_stove and stove is on", {"bowl": "s2", "stove": "s1"}),
    ("bowl = on_stove, pan is s0", {"bowl": "s2", "pan": "s0"}),
    ("BOWL... ".replace("BOWL... ", "bowl=s1 AND stove IS s0"), {"bowl": "s1", "stove": "s0"}),
    ("bowl=s2 & bowl=s2", {"bowl": "s2"}),
])
def test_valid_goals(text, expected):
    assert parse_goal(text, STATES, ALIASES) == expected


@pytest.mark.parametrize("text, needles", [
    ("cup=s1", ["column 1", "unknown object 'cup'", "bowl, pan, stove"]),
    ("bowl=s1 & pan=s7", ["column 15", "pan has no state 's7'", "s0, s1"]),
    ("bowl is hot", ["bowl has no state 'hot'", "s2 (on_stove)"]),
    ("bowl=s1 & bowl=s2", ["contradicts itself", "bowl", "s1", "s2"]),
    ("bowl=", ["malformed", "ends early"]),
    ("bowl=s2 stove=s1", ["malformed", "column 9", "'stove'"]),
    ("bowl=s2 # x", ["malformed", "column 9", "'#'"]),
    ("", ["empty goal"]),
])
def test_bad_goals_name_the_problem(text, needles):
    with pytest.raises(GoalError) as e:
        parse_goal(text, STATES, ALIASES)
    msg = str(e.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg
