# The paper's task in the MuJoCo soccer world: robot at the origin facing +x, ball 0.5 m ahead,
# the opponent goal to the robot's left. Noise per experiment so that two repeats differ.
name: attack_left
options:
  ball_distance: 0.5    # m ahead of the robot
  robot_jitter: 0.01    # σ (m) of the robot's start x, y
  heading_jitter: 0.03  # σ (rad) of its start heading
  ball_jitter: 0.02     # σ (m) of the ball's start x, y
  friction_noise: 0.1   # friction scale drawn uniformly in [1 − a, 1 + a]
  servo_bias: 0.01      # σ (rad) of each servo's calibration error, per experiment
  servo_noise: 0.005    # σ (rad) of each servo's target noise, per tick
  settle: 0.2           # s of standing before the first behavior starts
  goal_line: 0.8        # m: y of the opponent goal line, mouth centered at x = 0.5 (the ball starts at y = 0)
