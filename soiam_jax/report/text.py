"""Rates, counts and outcomes as the report's text: `pct`, `num`, `outcomes_text`, and a
verdict against the paper's 90 % (Table 2, Sec. 5.7)."""

from __future__ import annotations

import math


def verdict(rate: dict, paper: float = 0.9) -> str:
    if not rate["n"] or math.isnan(rate["rate"]):
        return "no trials"
    if rate["high"] < paper:
        return f"below the paper's {100 * paper:.0f} % (the whole 95 % interval is)"
    if rate["low"] > paper:
        return f"above the paper's {100 * paper:.0f} %"
    return f"consistent with the paper's {100 * paper:.0f} % (the interval contains it)"


def pct(r: dict) -> str:
    if not r["n"] or math.isnan(r["rate"]):
        return "n/a"
    return f"{100 * r['rate']:.0f} % [{100 * r['low']:.0f}, {100 * r['high']:.0f}] ({r['k']}/{r['n']})"


def num(m: dict, digits: int = 1) -> str:
    if math.isnan(m["mean"]):
        return "n/a"
    return (f"{m['mean']:.{digits}f} [{m['low']:.{digits}f}, {m['high']:.{digits}f}] "
            f"(median {m['median']:.{digits}f}, range {m['min']:.{digits}f}-{m['max']:.{digits}f})")


def outcomes_text(o: dict) -> str:
    """Outcome counts; 'reached' is the robot's belief, so it is labelled as such."""
    names = {"reached": "believed reached"}
    return ", ".join(f"{names.get(k, k)} {v}" for k, v in o.items() if v) or "none"
