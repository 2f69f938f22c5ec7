# Experiments scored outside pgrc: a person at the terminal, or a robot bridge through
# pgrc-ask / pgrc-tell (docs/robot-in-the-loop.md). No simulation runs.
name: manual
workers: 1
