# @package _global_
# The paper's real-robot protocol (§5): layer L3 of the best simulated strategy, S4, learned on
# the robot from the simulator's result, 120 evaluations, every parameter set tried twice, each
# experiment scored outside pgrc (a supervisor at the terminal, or a bridge: pgrc-ask / pgrc-tell).
#   pgrc experiment=robot start=outputs/DATE/TIME            (the simulated run's directory)
#   pgrc experiment=robot algorithm=pg start=...              (the paper's PG arm)
# Layers 1 and 2 are not learned: their sessions evaluate the start point once each (4 experiments)
# before layer 3's 120 evaluations (10·k/2 with k = 24: the 23 kick parameters and the 24th, unused one).
# A run stopped or killed goes on with pgrc-resume RUN_DIR, answers already given are kept.
defaults:
  - override /strategies: null
  - override /scenario: attack_left   # the soccer world's terms score the supervisor's measurements
  - override /evaluator: manual
  - override /rerun: "off"
strategies:
  S4: [aligning_approach, gradual_reach, head_straight_kick]
layers: [3]
repeats: 2          # every parameter set evaluated twice, the fitness averaged (paper §5)
budget:
  factor: 5         # 5·24 = 120 evaluations at layer 3
final:
  repeats: 0        # no re-evaluation on the robot: the result is the race's (docs/robot-in-the-loop.md)
common_random_numbers: false  # a robot cannot replay an experiment's seed (so no inert probes either)
selection:
  budget: 12        # the end-of-session race: at most 12 robot evaluations (24 experiments)
  reuse: true       # it counts the start's evaluation instead of repeating it
  race: all         # 12 evaluations are too few to screen and then confirm: every candidate on every seed
# start=RUN_DIR (start.from=RUN_DIR): the simulated run whose S4 parameters start learning (pgrc/learning/start.py)
