# The paper's task in a shifted world, the "real robot" of the sim-to-real check (paper Fig. 7):
# carpet friction, ball mass and damping, servo gains, a 16 ms control latency and more noise differ
# from attack_left (plugins/soccer/shifted.py). The noise options default to the shifted levels.
name: attack_left_shifted
options:
  goal_line: 0.8        # m: y of the opponent goal line, as attack_left's
