"""Output helpers shared by the commands, the benchmarks and the experiments: numbers for
table cells and JSON on standard output (numpy scalars and arrays converted)."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

import numpy as np


def fmt(x: float | None, digits: int = 1) -> str:
    """A number for a table cell, ``-`` when missing (None or NaN)."""
    return "-" if x is None or math.isnan(x) else f"{x:.{digits}f}"


def to_jsonable(o: Any) -> Any:
    """``json.dump``'s ``default``: numpy scalars and arrays to Python, anything else to str."""
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def print_json(obj: Any) -> None:
    """``obj`` as indented JSON on standard output."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False, default=to_jsonable)
    sys.stdout.write("\n")
