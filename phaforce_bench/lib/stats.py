"""Success rates with their uncertainty: 20 trials give wide intervals, so every SR carries one."""

import math


def wilson_interval(successes, trials, z=1.96):
    """95 % Wilson score interval (lo, hi) of a binomial proportion; (nan, nan) for 0 trials."""
    if trials <= 0:
        return float("nan"), float("nan")
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def format_rate(successes, trials):
    """'85 % [64, 95] (17/20)'."""
    if trials <= 0:
        return "n/a"
    lo, hi = wilson_interval(successes, trials)
    return f"{100 * successes / trials:.0f} % [{100 * lo:.0f}, {100 * hi:.0f}] ({successes}/{trials})"


def mcnemar_exact(only_a, only_b):
    """Two-sided exact McNemar p-value of a paired comparison from its discordant counts: the trials only A solved
    and those only B solved (a binomial test of only_a against n = only_a + only_b at 1/2). 1.0 without any."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(only_a, only_b) + 1)) / 2 ** n
    return min(1.0, 2 * tail)
