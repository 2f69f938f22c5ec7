"""The commands: ``pgrc`` (run.py, with its precheck), ``pgrc-resume``, ``pgrc-ask``/``pgrc-tell``
(manual.py), ``pgrc-compare``, ``pgrc-plugins`` and ``pgrc-bench``."""

import argparse
import sys


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose refusals are one line, ``PROG: error: MESSAGE; PROG --help shows
    the usage``, with exit code 2 (argparse's own prints its usage block first)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}; {self.prog} --help shows the usage", file=sys.stderr)
        raise SystemExit(2)
