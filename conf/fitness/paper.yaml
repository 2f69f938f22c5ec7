# F = K_WG·f_WG + K_BC·f_BC + K_BK·f_BK (paper eq. 2)
weights:
  approach: 1.0   # K_WG
  control: 1.0    # K_BC
  kick: 1.0       # K_BK
layers: {}        # {layer: [terms]}; empty: each layer scores the terms of the roles it runs
