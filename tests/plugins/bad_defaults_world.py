"""Test plugin: the cart world's scenario again, with a misspelled key in its ``defaults``
(``strategy`` for ``strategies``): refused in one line when the plugin is loaded
(tests/test_world_defaults.py)."""

from cart_world import Cart

from pgrc.hookspecs import hookimpl


class TypoCart(Cart):
    name = "cart_typo"
    defaults = {"strategy": {"C1": ["drive", "brake"]}}


@hookimpl
def pgrc_register_scenarios(register):
    register(TypoCart)
