"""log.csv: one row per logging interval (step, loss, lr, samples/s, elapsed, val_loss, the policy's terms)."""

import csv
import io
import time
from pathlib import Path

from phaforce_bench.lib.io import atomic_write_text

LOG_COLUMNS = ("step", "loss", "lr", "samples_per_s", "elapsed_s", "val_loss")


class CsvLog:
    """log.csv: the LOG_COLUMNS, then the policy's loss terms (fixed by the first row written)."""

    def __init__(self, path, resume_step=None):
        self.path, self.columns = Path(path), None
        if resume_step is None or not self.path.exists():
            self.path.unlink(missing_ok=True)
            return
        with open(self.path, newline="") as f:
            reader = csv.DictReader(f)
            self.columns = reader.fieldnames
            rows = [r for r in reader if _row_step(r) is not None and _row_step(r) <= resume_step]
        if not self.columns:
            self.columns = None
            self.path.unlink()
            return
        text = io.StringIO()
        writer = csv.DictWriter(text, self.columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        atomic_write_text(self.path, text.getvalue())  # rows past the resumed step belong to the killed run

    def write(self, row):
        new = self.columns is None
        if new:
            self.columns = list(LOG_COLUMNS) + sorted(k for k in row if k not in LOG_COLUMNS)
        with open(self.path, "a", newline="") as f:
            writer = csv.DictWriter(f, self.columns, restval="", extrasaction="ignore", lineterminator="\n")
            if new:
                writer.writeheader()
            writer.writerow(row)


def last_elapsed(path):
    """The elapsed_s of the last row of a log.csv that has one (the training loop carries it across a resume), or
    None: the seconds its stage has trained over all its sessions."""
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("elapsed_s")]
    return float(rows[-1]["elapsed_s"]) if rows else None


def _row_step(row):
    try:
        return int(row["step"])
    except (TypeError, ValueError, KeyError):
        return None  # a half-written last line of a killed run


class Window:
    """Means of the loss and the policy's loss terms since the last log row."""

    def __init__(self):
        self.steps, self.samples, self.loss, self.terms = 0, 0, 0.0, {}
        self.started = time.perf_counter()

    def add(self, loss, logs, samples):
        self.steps, self.samples, self.loss = self.steps + 1, self.samples + samples, self.loss + loss
        for key, value in logs.items():
            self.terms[key] = self.terms.get(key, 0.0) + float(value)

    def row(self, step, lr, elapsed):
        seconds = max(time.perf_counter() - self.started, 1e-9)
        row = {key: value / self.steps for key, value in self.terms.items() if key not in LOG_COLUMNS}
        row.update(step=step, loss=self.loss / self.steps, lr=lr, samples_per_s=round(self.samples / seconds, 1),
                   elapsed_s=round(elapsed, 3))
        return row
