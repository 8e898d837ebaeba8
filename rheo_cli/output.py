"""Printing results: one JSON object on stdout with --json, a short summary otherwise."""
import json
import math

import numpy as np


def to_jsonable(obj):
    """Convert numpy arrays/scalars (and NaN/inf, which JSON lacks) to plain Python."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def emit(result, as_json, summary=None):
    """Print `result` (a dict) as JSON, or `summary(result)` (default: scalar fields)."""
    if as_json:
        print(json.dumps(to_jsonable(result)))
        return
    if summary is not None:
        print(summary(result))
        return
    for key, value in result.items():
        if isinstance(value, (list, tuple, np.ndarray)) and len(value) > 6:
            print(f"{key}: array of {len(value)} values")
        else:
            print(f"{key}: {value}")
