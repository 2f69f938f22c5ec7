# PG-RC: PG plus parameter relevance and strategy contiguity (Cherubini et al. 2010, Fig. 1).
name: pgrc
eta: 3.0                   # η: step size in units of ε
eps: 0.1                   # ε_j = 0.1·Δ_j
policies_factor: 0.7       # Λ
relevance_threshold: 0.03  # T_r on the unit gradient direction (paper 0.03)
forgetting: 0.8            # λ (paper 0.8)
relevance_warmup: null     # iterations before relevance may freeze (null: 0 = the paper; 3 for evidence)
relevance_rule: paper      # paper: T_r on the unit gradient | evidence: pgrc's test of any effect
evidence_threshold: 1.0    # evidence rule: freeze when R_j ≤ this (1 = the no-effect level)
# T_c on C = 1/(1 + d), d in normalized units. The paper's 0.002 was in raw units; here
# C > 0.75 ⇔ d < 1/3 ≈ one step (η·ε = 0.3): sessions within one step of each other are contiguous.
contiguity_threshold: 0.75
