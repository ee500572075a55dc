"""The Python side of a callable planner (``policy=f``): the request of
docs/policy-protocol.md as a dict with its arrays as float32 numpy arrays, and the answer back
as JSON text for graspbed to read as it reads an external planner's."""
import json

import numpy as np

_ARRAYS = ("points", "normals", "scores", "obstacles")


def _plain(value):
    """numpy arrays and scalars as JSON values (``json.dumps`` knows neither)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def call(f, request_text):
    request = json.loads(request_text)
    for key in _ARRAYS:
        if key in request:
            shape = (-1,) if key == "scores" else (-1, 3)
            request[key] = np.asarray(request[key], dtype=np.float32).reshape(shape)
    for camera in request.get("cameras", []):
        camera["K"] = np.asarray(camera["K"], dtype=np.float64)
        camera["pose"] = np.asarray(camera["pose"], dtype=np.float64)
    answer = f(request)
    if not isinstance(answer, dict):
        raise TypeError(f"a planner returns a dict (docs/policy-protocol.md), not {type(answer).__name__}")
    return json.dumps(answer, default=_plain, allow_nan=False)
