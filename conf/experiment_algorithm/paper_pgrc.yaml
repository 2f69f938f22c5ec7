# @package algorithm
# experiment=paper with pgrc's PG-RC (algorithm=pgrc): the paper's fixed step η·ε, η = 3, instead of
# pgrc's adaptive step (docs/algorithm.md, "The step"). conf/config.yaml picks the file of the preset
# and optimizer chosen, EXPERIMENT_ALGORITHM.yaml, when there is one; the command line still wins:
#   pgrc experiment=paper algorithm.step_rule=adaptive
step_rule: fixed
