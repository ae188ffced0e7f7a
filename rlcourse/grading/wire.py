"""A safe wire format between the checker and the process that runs student code.

Only plain data crosses the process boundary: numbers, strings, None, lists, tuples, dicts with string keys,
``fractions.Fraction`` and numeric numpy arrays. Decoding never executes code (no pickle), so a value coming
back from student code is rebuilt as a genuine ndarray or Python scalar: an object whose ``__eq__`` always
says True, or an ndarray subclass with tricks, cannot reach the comparisons.
"""
from __future__ import annotations

import base64
import json
import numbers
from fractions import Fraction
from typing import Any, Callable

import numpy as np

_NUMERIC_KINDS = "biufc"  # bool, int, uint, float, complex


class WireError(TypeError):
    """A value that cannot be sent: says what it was and what is accepted."""


def _describe(obj: Any) -> str:
    return f"an object of type {type(obj).__module__}.{type(obj).__qualname__}"


def to_plain(obj: Any, _depth: int = 0) -> Any:
    """Convert a value to JSON-compatible tagged data, rejecting anything that is not plain data."""
    if _depth > 32:
        raise WireError("a value nested more than 32 levels deep")
    if obj is None or type(obj) in (bool, str):
        return obj
    if type(obj) is int:
        return obj if abs(obj) < 2**53 else {"__int__": str(obj)}
    if type(obj) is float:
        return {"__float__": repr(obj)}  # keeps nan/inf and every bit
    if type(obj) is Fraction:
        return {"__fraction__": [str(obj.numerator), str(obj.denominator)]}
    if isinstance(obj, np.generic) and obj.dtype.kind in _NUMERIC_KINDS:
        return to_plain(np.asarray(obj).reshape(()), _depth)
    if isinstance(obj, np.ndarray):
        # a C-ordered base-class copy: drops any subclass behaviour, keeps the shape (0-d included)
        arr = np.array(obj, copy=True, subok=False, order="C")
        if arr.dtype.kind not in _NUMERIC_KINDS:
            raise WireError(f"an array of dtype {arr.dtype} (only numeric arrays are accepted)")
        return {"__ndarray__": arr.dtype.str, "shape": list(arr.shape),
                "data": base64.b64encode(arr.tobytes()).decode("ascii")}
    if type(obj) in (list, tuple):
        items = [to_plain(x, _depth + 1) for x in obj]
        return items if type(obj) is list else {"__tuple__": items}
    if type(obj) is dict:
        if obj.keys() & TOKENS:
            return dict(obj)
        if not all(type(k) is str for k in obj):
            raise WireError("a dict with non-string keys")
        return {"__dict__": {k: to_plain(v, _depth + 1) for k, v in obj.items()}}
    torch_tensor = _torch_tensor_type()
    if torch_tensor is not None and type(obj) is torch_tensor:
        return to_plain(obj.detach().cpu().numpy(), _depth)
    raise WireError(_describe(obj))


def _torch_tensor_type():
    import sys

    torch = sys.modules.get("torch")
    return getattr(torch, "Tensor", None)


def from_plain(data: Any, token: Callable[[dict], Any] | None = None) -> Any:
    """Rebuild a value from :func:`to_plain` output (never executes code).

    ``token`` resolves request tokens such as ``{"__student__": "rbf_features"}`` (see :func:`student_ref`).
    """
    if data is None or type(data) in (bool, int, float, str):
        return data
    if type(data) is list:
        return [from_plain(x, token) for x in data]
    if type(data) is dict:
        if "__float__" in data:
            return float(data["__float__"])
        if "__int__" in data:
            return int(data["__int__"])
        if "__fraction__" in data:
            num, den = data["__fraction__"]
            return Fraction(int(num), int(den))
        if "__ndarray__" in data:
            dtype = np.dtype(data["__ndarray__"])
            if dtype.kind not in _NUMERIC_KINDS:
                raise WireError(f"an array of dtype {dtype}")
            raw = base64.b64decode(data["data"])
            return np.frombuffer(raw, dtype=dtype).reshape(data["shape"]).copy()
        if "__tuple__" in data:
            return tuple(from_plain(x, token) for x in data["__tuple__"])
        if "__dict__" in data:
            return {k: from_plain(v, token) for k, v in data["__dict__"].items()}
        if token is not None and data.keys() & TOKENS:
            return token(data)
    raise WireError(_describe(data))


TOKENS = {"__student__", "__rng__"}


def student_ref(name: str) -> dict:
    """A reference to the student's function ``name``, resolved in the student's process."""
    return {"__student__": name}


def rng_ref(seed: int) -> dict:
    """A ``numpy.random.default_rng(seed)`` built in the student's process."""
    return {"__rng__": int(seed)}


def dumps(message: dict) -> bytes:
    return json.dumps(message, allow_nan=False).encode() + b"\n"


def loads(line: bytes) -> dict:
    return json.loads(line)


def is_number(x: Any) -> bool:
    return isinstance(x, numbers.Number) and not isinstance(x, bool)
