"""Training logs: TensorBoard event files and a CSV of the same scalars.

The CSV is in long form (``step,tag,value``), so training and evaluation scalars logged at
different steps share one file. On ``--resume`` both logs are cut back to the checkpoint's step, so
a killed-and-resumed run's logs equal an uninterrupted run's.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path

from torch.utils.tensorboard import SummaryWriter

CSV_NAME = "scalars.csv"


class RunLogger:
    """Writes scalars to ``OUT/tb`` (TensorBoard) and ``OUT/scalars.csv``.

    Args:
        out: the run's folder.
        resume_step: when resuming, drop everything logged after this step; None starts afresh.
    """

    def __init__(self, out: str | Path, resume_step: int | None = None) -> None:
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.out / CSV_NAME
        rows: list[list[str]] = []
        if resume_step is not None and self.csv_path.is_file():
            with self.csv_path.open(newline="") as fh:
                reader = csv.reader(fh)
                next(reader, None)
                rows = [r for r in reader if len(r) == 3 and int(r[0]) <= resume_step]
        with self.csv_path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(["step", "tag", "value"])
            writer.writerows(rows)
        self._fh = self.csv_path.open("a", newline="")
        self._csv = csv.writer(self._fh)
        purge = None if resume_step is None else resume_step + 1
        self.tb = SummaryWriter(log_dir=str(self.out / "tb"), purge_step=purge)

    def log(self, step: int, scalars: Mapping[str, float]) -> None:
        """Log finite scalars at ``step`` (NaN and infinities are skipped)."""
        for tag, value in scalars.items():
            v = float(value)
            if not math.isfinite(v):
                continue
            self.tb.add_scalar(tag, v, step)
            self._csv.writerow([step, tag, repr(v)])
        self._fh.flush()

    def flush(self) -> None:
        """Push pending events to disk."""
        self.tb.flush()
        self._fh.flush()

    def close(self) -> None:
        """Flush and close both logs."""
        self.tb.close()
        self._fh.close()


def read_scalars(path: str | Path) -> dict[str, tuple[list[int], list[float]]]:
    """Read a run's CSV (or the run folder) into {tag: (steps, values)}."""
    path = Path(path)
    if path.is_dir():
        path = path / CSV_NAME
    series: dict[str, tuple[list[int], list[float]]] = {}
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        next(reader, None)
        for step, tag, value in reader:
            steps, values = series.setdefault(tag, ([], []))
            steps.append(int(step))
            values.append(float(value))
    return series
