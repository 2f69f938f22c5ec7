# @package _global_
# The default run: the paper's five strategies through all three layers on the soccer world,
# from the first try ⁰X (docs/soccer-world.md, "Starts"), PG-RC with the paper's budget (10·k
# evaluations per session per layer, 2 experiments each, common random numbers): the same run as
# `pgrc experiment=learn` (docs/reports/first_try.md measures it; half this budget learned +0.6 %,
# nothing a user could see), about 1.5 minutes on 2 free cores. It ends with a table per
# strategy: start, result, gain, and a verdict.
#   pgrc                         (same as: pgrc experiment=demo)
#   pgrc scenario=synthetic      (no physics: a second)
defaults:
  - override /evaluator: process
# every layer learns and races on its strategies' whole chains, every term (docs/algorithm.md,
# "Layers that keep what they learned"): a walk learned on f_WG alone spoiled the kick unseen
fitness:
  whole_chain: true
repeats: 2        # experiments per evaluation (paper: 2)
budget:
  factor: 10      # evaluations per session per layer = factor · k (the paper's 10)
final:
  repeats: 10     # re-evaluate each strategy's best (and its start) on 10 fresh seeds
