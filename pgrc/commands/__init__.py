"""The commands: ``pgrc`` (run.py, with its precheck), ``pgrc-resume``, ``pgrc-ask``/``pgrc-tell``
(manual.py), ``pgrc-compare``, ``pgrc-plugins`` and ``pgrc-bench``."""
