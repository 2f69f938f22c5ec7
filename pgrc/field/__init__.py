"""The field page: a web page for the person who scores a manual run's experiments (``pgrc-field RUN_DIR``,
docs/robot-in-the-loop.md).

It goes through the files ``pgrc-ask`` and ``pgrc-tell`` use (``pending.json``, ``answers.jsonl`` and its
lock, ``pgrc.evaluation.answers``): the terminal, the bridges and the page can answer one run together.

- ``pgrc.field.state``: what the page shows (the pending batch, progress, the learning curve, the race)
  and what it does with an answer, from the run's own files; no web framework.
- ``pgrc.field.app``: the Starlette application (the page, its JSON state, server-sent events, answers)
  and the token that guards a page served beyond 127.0.0.1.
- ``static/``: the page itself (HTML, CSS, plain JavaScript: no build step).
"""

#: the names of this machine's loopback: a page served there needs no token
LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")
