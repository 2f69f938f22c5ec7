# @package _global_
# The default run: the paper's five strategies through all three layers on the soccer world,
# from the first try ⁰X (docs/soccer-world.md, "Starts"), with half the paper's budget (5·k
# evaluations per session per layer, 2 experiments each, common random numbers), in about a
# minute on 2 cores. It ends with a table per strategy: start, result, gain, and a verdict.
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
  factor: 5       # evaluations per session per layer = factor · k (paper 10)
final:
  repeats: 5      # re-evaluate each strategy's best on 5 fresh seeds
