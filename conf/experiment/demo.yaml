# @package _global_
# The default run: the paper's five strategies through all three layers on the soccer world,
# with a small budget (3·k evaluations per session per layer, one experiment each), in about
# two minutes on a 2-core laptop.
#   pgrc                         (same as: pgrc experiment=demo)
#   pgrc scenario=synthetic      (no physics: a second)
defaults:
  - override /evaluator: process
repeats: 1        # experiments per evaluation (paper: 2)
budget:
  factor: 5       # evaluations per session per layer = factor · k (paper 10)
final:
  repeats: 5      # re-evaluate each strategy's best on 5 fresh seeds
