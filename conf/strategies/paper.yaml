# The paper's five strategies (Cherubini et al. 2010, §5): approach · control · kick.
# Add your own on the command line: '+strategies.S6=[fast_approach,gradual_reach,head_straight_kick]'
S1: [fast_approach, rotational_carry, head_straight_kick]
S2: [fast_approach, rotational_carry, head_spanning_kick]
S3: [fast_approach, gradual_reach, lateral_head_kick]
S4: [aligning_approach, gradual_reach, head_straight_kick]
S5: [aligning_approach, gradual_reach, head_spanning_kick]
