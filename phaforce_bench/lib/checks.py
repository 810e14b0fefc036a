"""Argument checks shared by every layer: a bad value raises a ValueError naming it and what was expected."""

import math
import numbers


def check_number(name, value, lo=-math.inf, hi=math.inf, unit="", lo_open=False, hi_open=False):
    """`value` as a float in [lo, hi] (open ends where asked), or a ValueError naming `name` and the range."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if isinstance(value, bool) or not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"{name}={value!r}: expected a number in {lb}{lo:g}, {hi:g}{rb}{' ' + unit if unit else ''}")
    return v


def check_range(name, value, lo, hi, unit=""):
    """`value` as a (low, high) pair with lo <= low <= high <= hi, or a ValueError naming `name`."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        low = high = math.nan
    if not (math.isfinite(low) and math.isfinite(high) and lo <= low <= high <= hi):
        raise ValueError(f"{name}={value!r}: expected (low, high) with {lo:g} <= low <= high <= {hi:g}"
                         f"{' ' + unit if unit else ''}")
    return low, high


def check_int(name, value, lo=None, hi=None):
    """`value` as an int (an integral float or a bool is refused) in [lo, hi], or a ValueError naming `name`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name}={value!r}: expected an integer")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        bounds = f">= {lo}" if hi is None else f"<= {hi}" if lo is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name}={value!r}: expected an integer {bounds}")
    return v


def check_height_jitter(height_jitter, obs_mode, name="height_jitter"):
    """Refuse a height jitter (PolicyConfig.height_jitter, PhaForceConfig.cap_height_jitter: `name`, m) outside
    [0, 0.1] or with image observations."""
    if not 0.0 <= height_jitter <= 0.1:
        raise ValueError(f"{name}={height_jitter!r}: expected a height in [0, 0.1] m")
    if height_jitter and obs_mode != "state":
        raise ValueError(f"{name}={height_jitter!r} shifts state heights; obs_mode={obs_mode!r} sees the "
                         f"scene in images, which it cannot shift: use obs_mode='state' or 0")
