"""Test plugin: a strategy naming a behavior that no world has (tests/test_bad_inputs.py)."""

from pgrc.hookspecs import hookimpl


@hookimpl
def pgrc_register_strategies(register):
    register("S9", ["fast_approach", "rotational_cary", "head_straight_kick"])
