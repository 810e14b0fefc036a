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


def kendall_tau_b(x, y):
    """Kendall's tau-b of paired values x, y (ties allowed: tau-b divides by the untied pairs of each side), the
    rank agreement of two orderings: 1 the same order, -1 reversed, 0 none. nan with fewer than 2 pairs or where one
    side is all ties."""
    if len(x) != len(y):
        raise ValueError(f"kendall_tau_b needs paired values: {len(x)} x against {len(y)} y")
    concordant = discordant = ties_x = ties_y = 0
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            dx, dy = x[i] - x[j], y[i] - y[j]
            if dx == 0 and dy == 0:
                continue  # tied on both sides: in neither count (scipy's tau-b alike)
            if dx == 0:
                ties_x += 1
            elif dy == 0:
                ties_y += 1
            elif (dx > 0) == (dy > 0):
                concordant += 1
            else:
                discordant += 1
    denom = math.sqrt((concordant + discordant + ties_x) * (concordant + discordant + ties_y))
    return (concordant - discordant) / denom if denom else float("nan")
