"""One check: an observed value against its reference, with the tolerance that was stated."""
from __future__ import annotations

import math


def evaluate(spec, observed: float, expected) -> dict:
    """A check row: quantity, expected, observed, error, tolerance, passed (+ comparison, source).

    close:    passed when |obs - exp| <= atol + rtol |exp|; error is relative when rtol is given.
    at_most:  passed when obs <= max;  at_least: passed when obs >= min (error = observed).
    """
    row = dict(quantity=spec["label"], expected=None, observed=_num(observed), error=None,
               tolerance=None, passed=False, comparison=None, source=spec["source"])
    # a NaN or infinity (an observable that came out 0/0, a reference that overflowed) never
    # passes; the row holds null for it and names it under "nonfinite" (README, --json)
    bad = [f"{k}: {v!r}" for k, v in (("observed", observed), ("expected", expected))
           if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        row["nonfinite"] = bad
    finite = observed is not None and math.isfinite(observed)
    if spec["max"] is not None:
        row.update(expected=spec["max"], error=_num(observed), tolerance=spec["max"], comparison="<=",
                   passed=finite and observed <= spec["max"])
    elif spec["min"] is not None:
        row.update(expected=spec["min"], error=_num(observed), tolerance=spec["min"], comparison=">=",
                   passed=finite and observed >= spec["min"])
    else:
        rtol, atol = spec["rtol"] or 0.0, spec["atol"] or 0.0
        finite = finite and math.isfinite(expected)
        diff = abs(observed - expected) if finite else math.inf
        rel = spec["rtol"] is not None and expected != 0
        row.update(expected=_num(expected), comparison="close",
                   error=_num(diff / abs(expected) if rel else diff),
                   tolerance=spec["rtol"] if rel else atol,
                   passed=finite and diff <= atol + rtol * abs(expected))
    return row


def _num(x):
    return None if x is None or not math.isfinite(x) else float(x)
