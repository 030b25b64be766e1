"""A training run's folder on disk, one layout for EPL, PPO and the experiments: the settings it ran with
(JSON), its metrics (CSV, one row per step or iteration, followed as the run goes) beside a plot of them
(PNG), and checkpoints that a run resumes from.

A checkpoint is written into a `.tmp` folder and swapped in only when whole, so a run killed while saving
still leaves the previous checkpoint (or this one) complete. Every checkpoint holds the model's
`save_pretrained` folder(s) and `trainer_state.pt`: optimizer, schedule, random generators and the place
in the run, which is what makes a resume exact.
"""
from __future__ import annotations

import contextlib
import csv
import json
import math
import shutil
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

STATE_FILE = "trainer_state.pt"


class RunFolder:
    def __init__(self, path: str | Path):
        self.path = Path(path)

    def create(self) -> RunFolder:
        self.path.mkdir(parents=True, exist_ok=True)
        return self

    def write_json(self, name: str, data) -> Path:
        path = self.path / name
        path.write_text(json.dumps(data, indent=2, default=str) + "\n")
        return path

    def write_csv(self, name: str, rows: Sequence[dict], fields: Sequence[str] | None = None,
                  append: bool = False) -> None:
        """The rows as a CSV file with a header (the first row's keys unless ``fields`` are given);
        ``append`` adds them below a header written before."""
        fields = list(fields or (rows[0] if rows else ()))
        with (self.path / name).open("a" if append else "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            if not append:
                writer.writeheader()
            writer.writerows(rows)

    def plot(self, name: str, rows: Sequence[dict], x: Callable[[dict], float], xlabel: str,
             panels: Sequence[tuple[str, str]], title: str, group: Callable[[dict], str] | None = None) -> None:
        """Curves of the rows, one panel per (key, label), against ``x``; with ``group``, one line per group
        (a curriculum stage, say) with a legend. matplotlib is imported here so that `era --help` does not
        pay for it; the Agg canvas draws without a display."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import MaxNLocator

        columns = 1 if len(panels) == 1 else 2
        fig = Figure(figsize=(6.4, 3.6) if columns == 1 else (8, 5), dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        lines: dict[str, list[dict]] = {}
        for row in rows:
            lines.setdefault(group(row) if group else "", []).append(row)
        for i, (key, label) in enumerate(panels):
            ax = fig.add_subplot(math.ceil(len(panels) / columns), columns, i + 1)
            for line, line_rows in lines.items():
                ax.plot([x(r) for r in line_rows], [r[key] for r in line_rows], label=line or None,
                        marker="o" if len(line_rows) == 1 or not group else None)
            ax.set_xlabel(xlabel)
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if group:
                ax.legend()
        fig.suptitle(title)
        fig.savefig(self.path / name)

    @contextlib.contextmanager
    def checkpoint(self, name: str) -> Iterator[Path]:
        """The folder to write checkpoint ``name`` into; it replaces the old one only once the body ends."""
        final, tmp = self.path / name, self.path / f"{name}.tmp"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        yield tmp
        shutil.rmtree(final, ignore_errors=True)
        tmp.rename(final)

    def numbered_checkpoints(self, prefix: str = "checkpoint-") -> list[Path]:
        """PREFIX-N/ folders holding a trainer state, oldest first."""
        found = [p for p in self.path.glob(f"{prefix}*")
                 if p.name[len(prefix):].isdigit() and (p / STATE_FILE).is_file()]
        return sorted(found, key=lambda p: int(p.name[len(prefix):]))

    def keep_newest(self, count: int, prefix: str = "checkpoint-") -> None:
        """Delete all but the newest ``count`` numbered checkpoints (0: keep them all)."""
        for old in self.numbered_checkpoints(prefix)[:-count] if count > 0 else []:
            shutil.rmtree(old)
