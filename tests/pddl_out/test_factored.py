"""Encodings of hand-built graphs whose correct operators are known."""

import pytest

from pddl_out import EncodeError, encode, explain_rows, factored_model
from symbolize.graph import ObjectInfo, build_graph


def kitchen_graph():
    """bowl: table (t) / stove (s); stove: off/on; lamp: always 'dim' (never changes).

    The bowl is moved to the stove with the stove off and with it on (several contexts); the
    stove is only ever turned on while the bowl is on the table.
    """
    objs = {"bowl": ObjectInfo(["t", "s"]), "stove": ObjectInfo(["off", "on"]), "lamp": ObjectInfo(["dim"])}

    def st(b, s):
        return {"bowl": b, "stove": s, "lamp": "dim"}

    kf = [("demo_0", 0, st("t", "off")), ("demo_0", 10, st("s", "off")), ("demo_0", 20, st("t", "off")),
          ("demo_0", 30, st("t", "on")), ("demo_0", 40, st("s", "on")),
          ("demo_1", 0, st("t", "off")), ("demo_1", 10, st("s", "off")),
          ("demo_2", 0, st("t", "off")), ("demo_2", 10, st("t", "on"))]
    return build_graph(objs, kf)


def test_one_operator_per_kind_of_change_with_intersected_preconditions():
    m = factored_model(kitchen_graph())
    ops = {op.key: op for op in m.operators}
    assert set(ops) == {(("bowl", "t", "s"),), (("bowl", "s", "t"),), (("stove", "off", "on"),)}
    to_stove = ops[(("bowl", "t", "s"),)]
    # seen with the stove off and on: no precondition on the stove; the lamp was always dim
    assert to_stove.pre_pos == {"bowl": "t", "lamp": "dim"} and to_stove.pre_neg == {}
    assert to_stove.transitions == 3 and to_stove.episodes == 2 and len(to_stove.contexts) == 2
    turn_on = ops[(("stove", "off", "on"),)]
    assert turn_on.pre_pos == {"stove": "off", "bowl": "t", "lamp": "dim"}
    back = ops[(("bowl", "s", "t"),)]
    assert back.pre_pos == {"bowl": "s", "stove": "off", "lamp": "dim"}


def test_negative_preconditions_from_states_never_seen():
    objs = {"bowl": ObjectInfo(["a", "b"]), "pan": ObjectInfo(["x", "y", "z"])}
    kf = [("demo_0", 0, {"bowl": "a", "pan": "x"}), ("demo_0", 5, {"bowl": "b", "pan": "x"}),
          ("demo_1", 0, {"bowl": "a", "pan": "y"}), ("demo_1", 5, {"bowl": "b", "pan": "y"}),
          ("demo_2", 0, {"bowl": "a", "pan": "z"})]
    g = build_graph(objs, kf)
    a_to_b = next(op for op in factored_model(g).operators if op.key == (("bowl", "a", "b"),))
    # seen with the pan in x and in y, never in z: "pan is not z"
    assert a_to_b.pre_pos == {"bowl": "a"} and a_to_b.pre_neg == {"pan": ("z",)}
    assert not a_to_b.applicable({"bowl": "a", "pan": "z"}) and a_to_b.applicable({"bowl": "a", "pan": "x"})
    enc = encode(g, "factored", {"bowl": "a", "pan": "x"}, {"bowl": "b"})
    pre = enc.domain_text().split(":precondition")[1].split(":effect")[0]
    assert "(not_state pan z)" in pre  # compiled into a positive fluent for STRIPS planners
    assert "not_state(pan, z)" in str(enc.problem.initial_values)


def test_factored_reaches_unseen_combinations_and_the_graph_does_not():
    g = kitchen_graph()
    m = factored_model(g)
    # the stove is turned on only with the bowl on the table; moving the bowl works either way,
    # so (bowl on stove, stove on) is observed but (bowl on stove, stove off -> on) is not possible
    unseen = m.unobserved_reachable()
    assert unseen == []
    # "a" flips with (b, c) = (0, 0) and (1, 1): no precondition on b or c; "b" flips with a = c = 0.
    objs = {o: ObjectInfo(["0", "1"]) for o in "abc"}

    def st(a, b, c):
        return {"a": a, "b": b, "c": c}

    kf = [("demo_0", 0, st("0", "0", "0")), ("demo_0", 5, st("1", "0", "0")),
          ("demo_1", 0, st("0", "1", "1")), ("demo_1", 5, st("1", "1", "1")),
          ("demo_2", 0, st("0", "0", "0")), ("demo_2", 5, st("0", "1", "0"))]
    g2 = build_graph(objs, kf)
    m2 = factored_model(g2)
    assert m2.unobserved_reachable() == [st("1", "1", "0")]  # flip b, then a: never seen
    enc = encode(g2, "factored", st("0", "0", "0"), {"a": "1", "b": "1", "c": "0"})
    assert len(enc.problem.actions) == 2
    with pytest.raises(EncodeError, match="not a node"):
        encode(g2, "graph", st("1", "1", "0"), {"a": "0"})


def test_graph_encoding_is_exactly_the_graph_and_names_are_readable():
    g = kitchen_graph()
    enc = encode(g, "graph", g.nodes[0].state, {"bowl": "s", "stove": "on"},
                 aliases={"bowl": {"t": "on_table", "s": "on_stove"}})
    assert len(enc.problem.actions) == len(g.edges)
    text = enc.domain_text()
    assert "bowl_on_table_to_on_stove__when__stove_off_lamp_dim" in text
    assert "n0" not in text and "n1" not in text
    for a in enc.problem.actions:
        step = enc.step(a.name)
        assert step.edge in {(e.src, e.dst) for e in g.edges}
    rows = explain_rows(enc)
    assert sum(r["transitions"] for r in rows) == sum(e.count for e in g.edges)


def test_a_state_that_is_not_a_node_needs_the_factored_encoding():
    objs = {"a": ObjectInfo(["0", "1"]), "b": ObjectInfo(["0", "1"])}
    kf = [("demo_0", 0, {"a": "0", "b": "0"}), ("demo_0", 5, {"a": "1", "b": "0"}),
          ("demo_1", 0, {"a": "0", "b": "0"}), ("demo_1", 5, {"a": "0", "b": "1"})]
    g = build_graph(objs, kf)
    with pytest.raises(EncodeError, match="not a node of the observed graph"):
        encode(g, "graph", {"a": "1", "b": "1"}, {"a": "0"})
    enc = encode(g, "factored", {"a": "1", "b": "1"}, {"a": "0"})
    assert {a.name for a in enc.problem.actions} == {"a_0_to_1", "b_0_to_1"}
