"""A safe wire format between the checker and the process that runs student code.

Only plain data crosses the process boundary: numbers, strings, None, lists, tuples, dicts with string keys,
``fractions.Fraction`` and numeric numpy arrays. Decoding never executes code (no pickle), so a value coming
back from student code is rebuilt as a genuine ndarray or Python scalar: an object whose ``__eq__`` always
says True, or an ndarray subclass with tricks, cannot reach the comparisons.

A message is one binary frame: ``MAGIC``, the payload's length, then a JSON header in which each array's
bytes are a reference ``{"__buf__": i}`` to a raw buffer that follows it (no base64: a 100 x 198 batch of
boards costs a copy, not an encoding). The reader refuses a frame larger than its limit before reading it.
"""

from __future__ import annotations

import json
import math
import numbers
import struct
from collections.abc import Callable
from fractions import Fraction
from typing import Any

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
    kind = type(obj)  # the common kinds first: a learning check sends tens of thousands of these a minute
    if kind is np.ndarray or isinstance(obj, np.ndarray):
        # a base-class copy in C order: drops any subclass behaviour, keeps the shape (0-d included)
        arr = obj if kind is np.ndarray else np.array(obj, copy=True, subok=False)
        if arr.dtype.kind not in _NUMERIC_KINDS:
            raise WireError(f"an array of dtype {arr.dtype} (only numeric arrays are accepted)")
        return {"__ndarray__": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes(order="C")}
    if kind is float:
        return obj if math.isfinite(obj) else {"__float__": repr(obj)}  # JSON keeps every bit of a finite float
    if kind is list:
        return [to_plain(x, _depth + 1) for x in obj]
    if obj is None or kind is bool or kind is str:
        return obj
    if kind is int:
        return obj if abs(obj) < 2**53 else {"__int__": str(obj)}
    if kind is tuple:
        return {"__tuple__": [to_plain(x, _depth + 1) for x in obj]}
    if kind is dict:
        if obj.keys() & TOKENS:
            return dict(obj)
        if not all(type(k) is str for k in obj):
            raise WireError("a dict with non-string keys")
        return {"__dict__": {k: to_plain(v, _depth + 1) for k, v in obj.items()}}
    if kind is Fraction:
        return {"__fraction__": [str(obj.numerator), str(obj.denominator)]}
    if isinstance(obj, np.generic) and obj.dtype.kind in _NUMERIC_KINDS:
        return to_plain(np.asarray(obj).reshape(()), _depth)
    torch_tensor = _torch_tensor_type()
    if torch_tensor is not None and kind is torch_tensor:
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
    kind = type(data)
    if kind is list:
        return [from_plain(x, token) for x in data]
    if kind is dict:
        if "__ndarray__" in data:
            dtype = np.dtype(data["__ndarray__"])
            if dtype.kind not in _NUMERIC_KINDS:
                raise WireError(f"an array of dtype {dtype}")
            raw = data["data"]
            if type(raw) not in (bytes, memoryview):
                raise WireError("an array without its bytes")
            try:
                return np.frombuffer(raw, dtype=dtype).reshape(data["shape"]).copy()
            except (TypeError, ValueError) as exc:
                raise WireError(f"an array whose bytes do not match its shape ({exc})") from None
        if "__float__" in data:
            return float(data["__float__"])
        if "__tuple__" in data:
            return tuple(from_plain(x, token) for x in data["__tuple__"])
        if "__dict__" in data:
            return {k: from_plain(v, token) for k, v in data["__dict__"].items()}
        if "__int__" in data or "__fraction__" in data:
            return _exact_number(data)
        if token is not None and data.keys() & TOKENS:
            return token(data)
    elif data is None or kind is bool or kind is int or kind is float or kind is str:
        return data
    raise WireError(_describe(data))


def _exact_number(data: dict) -> int | Fraction:
    """A big int or a Fraction from its decimal digits; one too long to read (Python's limit on converting
    digits, 4300 by default) or malformed is the sender's error, not the reader's."""
    try:
        if "__int__" in data:
            return int(data["__int__"])
        num, den = data["__fraction__"]
        return Fraction(int(num), int(den))
    except (TypeError, ValueError, ZeroDivisionError) as exc:
        raise WireError(f"a number that cannot be read ({str(exc)[:80]})") from None


TOKENS = {"__student__", "__rng__", "__object__", "__callback__"}


def student_ref(name: str) -> dict:
    """A reference to the student's function ``name``, resolved in the student's process."""
    return {"__student__": name}


def rng_ref(seed: int) -> dict:
    """A ``numpy.random.default_rng(seed)`` built in the student's process."""
    return {"__rng__": int(seed)}


MAGIC = b"RLW2"
HEADER_LIMIT = 8 * 2**20
_LENGTH = struct.Struct("<Q")
HEAD = len(MAGIC) + _LENGTH.size


def dumps(message: dict) -> bytes:
    """One frame: MAGIC, payload length, header length, JSON header, then each raw buffer with its length."""
    buffers: list[bytes] = []

    def buffer_ref(obj: Any) -> dict:
        if type(obj) is bytes:
            buffers.append(obj)
            return {"__buf__": len(buffers) - 1}
        raise TypeError(f"{_describe(obj)} is not plain data")

    header = json.dumps(message, allow_nan=False, default=buffer_ref).encode()
    parts = [_LENGTH.pack(len(header)), header]
    for buf in buffers:
        parts += [_LENGTH.pack(len(buf)), buf]
    payload = b"".join(parts)
    return MAGIC + _LENGTH.pack(len(payload)) + payload


def frame_length(head: bytes, limit: int) -> int:
    """The payload length announced by a frame's first :data:`HEAD` bytes; refuses bad or oversized frames."""
    if head[: len(MAGIC)] != MAGIC:
        raise WireError(
            "a message that is not a frame of the grading protocol (was something else written to the grader's pipe?)"
        )
    (length,) = _LENGTH.unpack_from(head, len(MAGIC))
    if length > limit:
        raise WireError(f"a message of {length / 2**20:.0f} MB (the limit is {limit / 2**20:.0f} MB)")
    return length


def loads_payload(payload: bytes) -> dict:
    """The message of a frame's payload (everything after :data:`HEAD`)."""
    view = memoryview(payload)
    try:
        (size,) = _LENGTH.unpack_from(view, 0)
        if size > HEADER_LIMIT:  # parsed, JSON grows ~15x: large data comes as arrays, in raw buffers
            raise ValueError(
                f"a header of {size / 2**20:.0f} MB (at most {HEADER_LIMIT / 2**20:.0f} MB of "
                "numbers, strings and lists: return large data as a numpy array)"
            )
        header, offset = bytes(view[8 : 8 + size]), 8 + size
        buffers = []
        while offset < len(view):
            (n,) = _LENGTH.unpack_from(view, offset)
            buffers.append(view[offset + 8 : offset + 8 + n])
            offset += 8 + n
        if offset != len(view):
            raise ValueError("the buffers overrun the frame")

        def resolve(obj: dict) -> Any:
            if obj.keys() == {"__buf__"}:
                index = obj["__buf__"]
                if type(index) is not int or not 0 <= index < len(buffers):
                    raise ValueError(f"a reference to buffer {index!r} of {len(buffers)}")
                return buffers[index]
            return obj

        message = json.loads(header, object_hook=resolve)
    except (struct.error, ValueError, RecursionError) as exc:
        raise WireError(f"a damaged message ({exc})") from None
    if type(message) is not dict:
        raise WireError("a message that is not a JSON object")
    return message


def loads(frame: bytes) -> dict:
    """The message of one whole frame (as :func:`dumps` makes it)."""
    return loads_payload(frame[HEAD : HEAD + frame_length(frame[:HEAD], len(frame))])


def is_number(x: Any) -> bool:
    return isinstance(x, numbers.Number) and not isinstance(x, bool)
