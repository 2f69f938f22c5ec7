# pgrc's primary config. Every group below is swappable on the command line:
#   pgrc algorithm=pg seed=3 evaluator=process evaluator.workers=2 rerun=off
# `pgrc --help` lists the groups and their options; `pgrc --cfg job` prints the composed config.
defaults:
  - pgrc_schema           # the typed schema (pgrc.config.RunConfig): typos and wrong types fail here
  - _self_                # the keys below: a world's defaults and the preset may change them
  - algorithm: pgrc       # pgrc (PG-RC, pgrc's relevance rule) | pgrc_paper (PG-RC as the paper gives it) | pg | cmaes | random
  - scenario: attack_left # attack_left (MuJoCo soccer world) | synthetic (analytic, no physics); with its world's defaults
  - strategies: ${scenario}  # the chains to learn: the world's own (attack_left, synthetic: paper, S1..S5); strategies=NAME replaces them
  - fitness: paper        # weights K_WG, K_BC, K_BK of paper eq. 2, and the terms per layer
  - evaluator: serial     # serial | process | ray (docs/cluster.md)
  - rerun: save           # off | save | spawn | connect
  - experiment: demo      # a preset that sets budgets and repeats: demo | paper | ...
  - optional experiment_algorithm: ${experiment}_${algorithm}  # what a preset sets for one optimizer

seed: 0                   # run seed: every experiment's seed derives from it
repeats: 2                # experiments per evaluation (paper: 2)
sinks: [journal, plots, progress, rerun]  # what a run writes, in order (rerun: the group above)

hydra:
  help:
    app_name: pgrc
    header: |
      pgrc: learn which strategy a robot should use and the parameters of its behaviors at once
      (PG and PG-RC, Cherubini et al. 2010), layer by layer: walk, ball control, kick.

        pgrc                                   the demo (PG-RC, the paper's five strategies)
        pgrc experiment=paper algorithm=pg     the paper's protocol with plain PG
        pgrc -m algorithm=pg,pgrc seed=0,1,2   a multirun; then: pgrc-compare multirun/DATE/TIME
        pgrc-plugins                           installed behaviors, parameter groups, terms, scenarios
    footer: |
      Override any key: pgrc algorithm.eta=2 budget.factor=5 evaluator=process evaluator.workers=2
      Add a strategy: pgrc '+strategies.S6=[fast_approach,gradual_reach,head_straight_kick]'
      Show the composed config: pgrc --cfg job
  job:
    name: pgrc
    chdir: false
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  job_logging:
    root:
      level: WARNING
