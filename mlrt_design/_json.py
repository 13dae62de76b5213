"""JSON-safe conversion of result dicts (shared by every result's to_dict, in every layer).

Nothing here imports the rest of the package, so any layer can use it without an import cycle.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def json_safe(obj: Any) -> Any:
    """`obj` with numpy scalars as Python numbers, tuples as lists, non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    return obj
