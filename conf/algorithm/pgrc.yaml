# PG-RC: PG plus parameter relevance and strategy contiguity (Cherubini et al. 2010, Fig. 1), with
# pgrc's relevance test (relevance_rule=evidence, see the README). The paper's own rule, T_r = 0.03 on
# the unit gradient, is algorithm=pgrc_paper (or algorithm.relevance_rule=paper).
name: pgrc
eta: 3.0                   # η: step size in units of ε
eps: 0.1                   # ε_j = 0.1·Δ_j
policies_factor: 0.7       # Λ
relevance_threshold: 0.03  # T_r on the unit gradient (paper 0.03): the paper rule's threshold
forgetting: 0.8            # λ (paper 0.8)
relevance_warmup: null     # iterations before relevance may freeze (null: 3 for evidence, 0 = the paper's for paper)
relevance_rule: evidence   # evidence: pgrc's test of any effect | paper: T_r on the unit gradient
evidence_threshold: 0.5    # evidence rule: freeze when R_j ≤ this (1 = the no-effect level)
# T_c on C = 1/(1 + d), d in normalized units. The paper's 0.002 was in raw units; here
# C > 0.75 ⇔ d < 1/3 ≈ one step (η·ε = 0.3): sessions within one step of each other are contiguous.
contiguity_threshold: 0.75
