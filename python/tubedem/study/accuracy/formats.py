"""How the accuracy-cost study writes numbers in its tables, messages and recommendation: a knob
value as it was given, a relative error as a percentage, and a dash (or "n/a") for what was not
measured.
"""
from __future__ import annotations

import math


def value_text(v) -> str:
    """A knob value: an integer as it is, a number in its shortest form."""
    return str(v) if isinstance(v, int) else f"{v:g}"


def signed_pct(x) -> str:
    """A signed relative error in percent, "n/a" when not measured."""
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:+.2f}%"


def pct(x) -> str:
    """A relative error (or spread) in percent, "-" when not measured."""
    return "-" if x is None or not math.isfinite(x) else f"{100 * x:.2f}%"


def number(x, spec) -> str:
    """``x`` in the format ``spec``, "-" when not measured."""
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)
