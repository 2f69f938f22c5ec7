"""Evaluation: one experiment (a chain, a point, a seed → a scored trace) and the evaluators that run
batches of them — in this process, in worker processes, on Ray, or by hand (a robot)."""
