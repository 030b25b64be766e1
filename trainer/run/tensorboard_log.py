"""TensorBoard event files beside a run's CSV, for users who watch runs as CleanRL and verl users do
(`tensorboard --logdir OUT`). The CSV stays the run's record (its plot, `era` reports and resume read it);
the events repeat its numeric columns under the same names, one scalar per column and step."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field
from pathlib import Path

from era_ros.errors import InputError

LOGGERS = ("csv", "tensorboard")
EVENTS_DIR = "tensorboard"


def logger_field():
    """The `--logger` setting of every run config (EPL, PPO, the pipeline's budgets)."""
    return field(default="csv", metadata={
        "help": "where the metrics go: csv (the run's record), or csv,tensorboard for TensorBoard events under "
                "OUT/tensorboard as well, with the CSV's column names (`tensorboard --logdir OUT`)"})


def parse_loggers(value: str) -> tuple[str, ...]:
    """`--logger csv` or `--logger csv,tensorboard` as a tuple of names; the CSV cannot be left out."""
    names = tuple(dict.fromkeys(n.strip() for n in value.split(",") if n.strip()))
    unknown = [n for n in names if n not in LOGGERS]
    if unknown:
        raise InputError(f"--logger: unknown logger {', '.join(unknown)}; choose from {', '.join(LOGGERS)}")
    if "csv" not in names:
        raise InputError("--logger: csv is the run's record (its plot and resume read it); keep it and add "
                         "tensorboard beside it: --logger csv,tensorboard")
    return names


class TensorBoardLog:
    """Rows of scalars as TensorBoard events under OUT/tensorboard, or nothing when not asked for.

    A resumed run appends a new event file to the same folder, and TensorBoard joins them by step."""

    def __init__(self, out: str | Path, loggers: str):
        self.writer = None
        if "tensorboard" in parse_loggers(loggers):
            from torch.utils.tensorboard import SummaryWriter   # imports tensorboard: only when asked for

            self.writer = SummaryWriter(log_dir=str(Path(out) / EVENTS_DIR))

    def write(self, row: Mapping[str, object], step: int) -> None:
        """Every finite number of ``row`` (bools and strings are not scalars) at ``step``, flushed at once so
        a live TensorBoard follows the run."""
        if self.writer is None:
            return
        for key, value in row.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
                self.writer.add_scalar(key, value, global_step=step)
        self.writer.flush()

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
