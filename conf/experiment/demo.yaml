# @package _global_
# The default run: the paper's five strategies through all three layers, in a few minutes.
#   pgrc            (same as: pgrc experiment=demo)
budget:
  factor: 10      # evaluations per session per layer = factor · k (paper 10)
final:
  repeats: 10     # re-evaluate each strategy's best on 10 fresh seeds
extra_parameters:
  kick:           # the paper's 24th kick parameter, read by no kick (relevance must drop it)
    - {name: unused, low: 0.0, high: 1.0, init: 0.5}
