# Kohl & Stone's policy gradient (ICRA 2004), as Cherubini et al. configure it.
name: pg
eta: 3.0              # η: step size in units of ε
eps: 0.1              # ε_j = 0.1·Δ_j
policies_factor: 0.7  # Λ: p = max(2, round(Λ·k))
