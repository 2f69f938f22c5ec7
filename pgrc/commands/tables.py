"""Tables a person reads whole, on a terminal of any width and in a file or a pipe.

rich fits a table to the console's width: piped or redirected that is 80 columns, and a wide table's
wrapping columns were squeezed to a few characters (a doc wrapped letter by letter) or its last
columns dropped without a marker. ``print_whole`` prints a table at its natural width when the
output is not a terminal (up to ``WIDE`` columns, a longer cell wrapped at its words), and on a terminal at the
terminal's width, or wider when even the table's narrowest layout does not fit (the terminal then
wraps its lines; nothing is cut).
"""

from __future__ import annotations

from typing import Any

#: the widest a table is printed to a file or a pipe (unless its narrowest layout is wider)
WIDE = 200


def print_whole(console: Any, table: Any) -> None:
    """``console.print(table)``, whole (see the module's docstring)."""
    need = console.measure(table, options=console.options.update_width(100_000))  # unclamped by the console
    if console.is_terminal:
        width = max(console.width, need.minimum)
    else:  # its natural width, up to WIDE: a longer cell wraps at its words within WIDE columns
        width = max(console.width, min(need.maximum, max(WIDE, need.minimum)))
    if width == console.width:
        console.print(table)
        return
    held = console._width  # the width the console was made with (None: its file's), given back after
    console.width = width  # Console.print(width=...) cannot exceed the console's own
    try:
        console.print(table)
    finally:
        console.width = held  # rich's setter takes None back: the file's width again
