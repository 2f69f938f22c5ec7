# @package _global_
# The paper's protocol (§5): ε = 0.1Δ, η = 3, Λ = 0.7; T_r 0.03, λ 0.8; 10·k evaluations per
# layer (110 + 40 + 240 = 390 with the 24th kick parameter); every point evaluated twice.
#   pgrc experiment=paper                      (PG-RC)
#   pgrc experiment=paper algorithm=pg         (PG)
#   pgrc -m experiment=paper algorithm=pg,pgrc seed=0,1,2,3,4
repeats: 2
# every experiment its own seed, as on the paper's robot (pgrc's default shares them within an
# iteration: docs/algorithm.md, "Seeds and common random numbers")
common_random_numbers: false
budget:
  factor: 10
final:
  repeats: 10
