# Analytic stand-in of the attacker task: no physics, known optimum (tests, optimizer benchmarks).
name: synthetic
options:
  noise: 0.03   # standard deviation of the per-experiment noise on every term
