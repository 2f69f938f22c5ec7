"""The learning-curve sink: ``learning_curves.png`` in the run directory at the end of a run.

One panel per layer; per session, the fitness of every center evaluation (dots) and the best so
far (line) against the evaluation index, and the relevance-frozen share of its parameters in the
legend. Drawn with matplotlib's Agg canvas (no display needed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pgrc.runs.sinks import RunInfo, Sink


class PlotSink(Sink):
    """learning_curves.png at the end of the run: center fitness and best so far per session and layer."""

    def __init__(self, run_dir: str | Path, name: str = "learning_curves.png") -> None:
        self.path = Path(run_dir) / name
        self.centers: dict[tuple[int, str], list[tuple[int, float]]] = {}
        self.labels: dict[str, str] = {}

    def open(self, info: RunInfo) -> None:
        for layer in info.layers:
            for s in layer["sessions"]:
                self.labels[s["id"]] = f"{s['id']} ({', '.join(s['strategies'])})"

    def evaluation(self, record: dict[str, Any], traces: list) -> None:
        if record.get("role") in ("center", "contiguity") and record.get("fitness") is not None:
            key = (record["layer"], record["session"])
            self.centers.setdefault(key, []).append((record["index"], record["fitness"]))

    def close(self, results: dict[str, Any]) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        layers = sorted({layer for layer, _ in self.centers})
        if not layers:
            return
        fig = Figure(figsize=(5 * len(layers), 4), constrained_layout=True)
        FigureCanvasAgg(fig)
        for k, layer in enumerate(layers):
            ax = fig.add_subplot(1, len(layers), k + 1)
            for (l, sid), points in sorted(self.centers.items()):
                if l != layer:
                    continue
                xs = [i for i, _ in points]
                fs = [f for _, f in points]
                best = [max(fs[: n + 1]) for n in range(len(fs))]
                line, = ax.plot(xs, best, label=self.labels.get(sid, sid))
                ax.plot(xs, fs, ".", color=line.get_color(), alpha=0.4)
            ax.set_title(f"layer {layer}")
            ax.set_xlabel("evaluation")
            ax.set_ylabel("center fitness (line: best so far)")
            ax.legend(fontsize=7)
        fig.suptitle(f"pgrc · {results['algorithm']} · seed {results['seed']} · {results['scenario']}")
        import io

        from pgrc.runs import runfiles

        png = io.BytesIO()
        fig.savefig(png, dpi=110, format="png")
        runfiles.write_atomic(self.path, png.getvalue())  # never through a link, never half written
