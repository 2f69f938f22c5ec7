# @package _global_
# pgrc's own protocol for the soccer world (docs/reports/learn-protocol.md): the
# paper's five strategies and its 10·k evaluations per session per layer (390 with the 24th kick
# parameter), with what a simulator allows and the kick's learnability figures call for
# (experiments/kick_learnability.py, docs/soccer-world.md):
#   - common random numbers on: the policies of an iteration share their seeds, so their
#     differences are the parameters' effects, not the noise of one experiment (sd 0.2–0.4 at ⁰X);
#   - ε = 0.1·Δ and 2 experiments per policy, the paper's: with the calmer contact F is smooth at ε/4 (noise-free
#     neighbor jumps ≤ 0.01 on S4), so a larger ε is not needed to step over contact chaos, and at
#     ⁰X the best per-iteration z of a gradient component was 0.70 (ε 0.1, 2 experiments), 0.51
#     (ε 0.2) and 0.86 (4 experiments, twice the cost): neither buys a visible gradient per iteration.
#   pgrc experiment=learn algorithm=pg evaluator=process evaluator.workers=2
#   pgrc -m experiment=learn algorithm=pg,pgrc seed=0,1,2
# experiment=paper stays the paper's protocol (ε 0.1, 2 experiments, every experiment its own seed).
# every layer learns and races on its strategies' whole chains, every term (docs/algorithm.md,
# "Layers that keep what they learned"): a walk learned on f_WG alone spoiled the kick unseen
fitness:
  whole_chain: true
common_random_numbers: true
repeats: 2
algorithm:
  eps: 0.1
budget:
  factor: 10
final:
  repeats: 10
