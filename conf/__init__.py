"""pgrc's Hydra configs, installed as the package ``pgrc_conf`` so that the ``pgrc`` command finds them
from any directory (the checkout's folder is ``conf/``). One config group per plugin kind (algorithm,
evaluator, scenario, rerun, strategies, fitness) and the presets ``experiment=NAME``: a protocol
(budgets, repeats, constants), under the name Hydra's documentation gives such presets — not one
experiment (``pgrc.evaluation.experiment``: one trial, the paper's word), nor the studies of
``experiments/`` (``pgrc-bench``)."""
