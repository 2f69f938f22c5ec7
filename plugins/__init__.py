"""pgrc's built-in plugins — the soccer and synthetic worlds with their behaviors, parameter groups
and fitness terms, and the Rerun sink — installed as the package ``pgrc_plugins``: the checkout's
folder is ``plugins/``, and a top-level package named ``plugins`` would collide with other projects'.
Each world registers through one entry point (``[project.entry-points.pgrc]`` in pyproject.toml)."""
