"""The training loop every method shares (library layer): stages, EMA, schedule, resumable state, log.

The assembly of a run from a dataset file and a profile (`train_method`) is in the application
layer, phaforce_bench/app/train.py.
"""

from phaforce_bench.core.training.csvlog import LOG_COLUMNS
from phaforce_bench.core.training.ema import EMA
from phaforce_bench.core.training.loop import CONFIG_FILE, LOG_FILE, POLICY_FILE, STATE_FILE, TrainStage, train

__all__ = ["CONFIG_FILE", "EMA", "LOG_COLUMNS", "LOG_FILE", "POLICY_FILE", "STATE_FILE", "TrainStage", "train"]
