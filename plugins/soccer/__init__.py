"""The MuJoCo soccer world: an AIBO ERS-7-like quadruped, the field, the ball, the task.

``robot`` (MJCF of the robot), ``field`` (field, goals, ball, the whole scene), ``gait`` (trot
walking engine, leg IK, the ``gait`` parameter group), ``world`` (``SoccerWorld``, what behaviors
act on; imports mujoco), ``scenario`` (``attack_left``), ``plugin`` (registration). See
docs/soccer-world.md.
"""
