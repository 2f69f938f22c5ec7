# F = K_WG·f_WG + K_BC·f_BC + K_BK·f_BK (paper eq. 2). The weights K come with the world: the
# scenario's defaults (attack_left, synthetic: 1 each; a term without one weighs 1); change one
# with fitness.weights.kick=2, turn a term off with fitness.weights.kick=0.
layers: {}        # {layer: [terms]}; empty: each layer scores the terms of the roles it runs
