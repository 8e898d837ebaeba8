"""Printing results: one JSON object on stdout with --json, a short summary otherwise."""
import json

import numpy as np

from rheo_model.results import to_jsonable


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
