# PG-RC exactly as the paper gives it (Cherubini et al. 2010, Fig. 1 and §5): a parameter leaves the
# active set for good when its relevance R_j = |λ-weighted mean of g_j| on the unit gradient falls to
# T_r = 0.03, from the first iteration on, and the step is the paper's fixed η·ε. pgrc's default PG-RC
# (algorithm=pgrc) differs in the relevance test (with what it knows exactly: unread and inert
# parameters) and in its adaptive step. The options and their defaults: pgrc/optimizers/pg_rc.py, PGRC.Options.
defaults:
  - pgrc
  - _self_
relevance_rule: paper
relevance_warmup: 0
step_rule: fixed
