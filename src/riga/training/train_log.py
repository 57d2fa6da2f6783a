"""``train_log.csv``: one row per optimizer step (kind ``train``) and per validation (``val``)."""

from __future__ import annotations

import csv
from pathlib import Path

LOG_FIELDS = ("kind", "step", "epoch", "loss", "coarse", "fine", "lr", "num_pairs", "node_pairs", "time_s",
              "val_loss", "val_coarse", "val_fine", "val_ir", "val_fmr", "val_rr", "val_rmse",
              "overlap", "val_overlap_auc")  # the last two with network.overlap_head


class TrainLog:
    """Appends rows to ``path``; a log begun by an older riga keeps its own columns."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fields: tuple[str, ...] | None = None  # the file's columns, once known

    def append(self, row: dict) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists()
        if new:
            self._fields = LOG_FIELDS
        elif self._fields is None:  # read the header once, not at every step
            with open(self.path, newline="") as f:
                self._fields = tuple(next(csv.reader(f), LOG_FIELDS)) or LOG_FIELDS
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self._fields, extrasaction="ignore")
            if new:
                w.writeheader()
            w.writerow({k: (f"{v:.8g}" if isinstance(v, float) else v) for k, v in row.items()})

    def truncate(self, step: int) -> None:
        """Drop the rows of steps after ``step`` (after a resume: they will be redone)."""
        if not self.path.exists():
            return
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))
        keep = [r for r in rows if r.get("step", "") == "" or int(r["step"]) <= step]
        with open(self.path, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=LOG_FIELDS, extrasaction="ignore")
            w.writeheader()
            w.writerows(keep)
        self._fields = LOG_FIELDS
