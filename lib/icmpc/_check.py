"""Argument checks shared by the public API, so that every message has the same form.

Each check takes the name of the function (``who``) and of the argument (``name``), and
raises :class:`~icmpc.errors.DimensionError` (a ``ValueError``) with one line naming both,
what was expected and what was given, e.g.::

    DimensionError: gauge: x must be a finite vector of length 2, got [nan, 0.0]

Strings, ``None``, booleans where a number is meant, objects numpy cannot turn into floats,
NaN and inf are all rejected here, before any numerical back end sees them.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import DimensionError

__all__ = [
    "as_float_array",
    "finite_array",
    "finite_matrix",
    "finite_vector",
    "nonneg_int",
    "one_of",
    "positive_float",
    "positive_int",
    "real_float",
    "show",
]

Array = NDArray[np.float64]


def show(value: Any, limit: int = 60) -> str:
    """A short printable form of ``value`` for an error message (one line, at most ``limit``
    characters)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, precision=4, threshold=8, separator=", ")
    elif (
        isinstance(value, (list, tuple))
        and value
        and all(isinstance(v, numbers.Real) for v in value)
    ):
        text = "[" + ", ".join(repr(float(v)) for v in value) + "]"
    else:
        text = repr(value)
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _prefix(who: str) -> str:
    return f"{who}: " if who else ""


def as_float_array(who: str, name: str, value: Any, what: str) -> Array:
    """``value`` as a float array (a copy), rejecting strings, None, booleans and objects."""
    if value is None or isinstance(value, (str, bytes)):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {show(value)}")
    try:
        arr = np.array(value, dtype=float, copy=True)
    except (TypeError, ValueError) as e:
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {show(value)}") from e
    raw = np.asarray(value, dtype=object) if not isinstance(value, np.ndarray) else value
    if raw.dtype == bool or (
        raw.dtype == object and any(isinstance(v, (bool, np.bool_)) for v in raw.reshape(-1))
    ):
        raise DimensionError(
            f"{_prefix(who)}{name} must be {what}, got booleans {show(value)}; give numbers"
        )
    return arr


def finite_array(
    who: str, name: str, value: Any, shape: tuple[int | None, ...] | None = None
) -> Array:
    """A finite float array with the given ``shape`` (``None`` entries are free)."""
    what = "a finite array" if shape is None else f"a finite array of shape {_shape(shape)}"
    arr = as_float_array(who, name, value, what)
    if shape is not None and (
        arr.ndim != len(shape)
        or any(s is not None and s != a for s, a in zip(shape, arr.shape, strict=False))
    ):
        raise DimensionError(
            f"{_prefix(who)}{name} must be {what}, got shape {arr.shape}: {show(value)}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError(
            f"{_prefix(who)}{name} holds NaN or inf: {show(value)}; all entries must be finite"
        )
    return arr


def _shape(shape: tuple[int | None, ...]) -> str:
    return (
        "("
        + ", ".join("k" if s is None else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


def finite_vector(who: str, name: str, value: Any, n: int | None = None) -> Array:
    """A finite vector (1-D; a scalar counts as length 1) of length ``n`` (any if None)."""
    what = "a finite vector" + ("" if n is None else f" of length {n}")
    arr = as_float_array(who, name, value, what)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n) or arr.size == 0:
        raise DimensionError(
            f"{_prefix(who)}{name} must be {what}, got shape {arr.shape}: {show(value)}"
        )
    if not np.all(np.isfinite(arr)):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {show(arr.tolist())}")
    return arr


def finite_matrix(
    who: str, name: str, value: Any, rows: int | None = None, cols: int | None = None
) -> Array:
    """A finite, nonempty 2-D float array with ``rows`` x ``cols`` (free where None)."""
    r = "m" if rows is None else str(rows)
    c = "n" if cols is None else str(cols)
    what = f"a finite nonempty matrix of shape ({r}, {c})"
    arr = as_float_array(who, name, value, what)
    if (
        arr.ndim != 2
        or arr.size == 0
        or (rows is not None and arr.shape[0] != rows)
        or (cols is not None and arr.shape[1] != cols)
    ):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise DimensionError(
            f"{_prefix(who)}{name} holds NaN or inf: {show(arr)}; all entries must be finite"
        )
    return arr


def real_float(who: str, name: str, value: Any) -> float:
    """A finite real number (not a bool, not a string)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise DimensionError(f"{_prefix(who)}{name} must be a finite number, got {show(value)}")
    v = float(value)
    if not math.isfinite(v):
        raise DimensionError(f"{_prefix(who)}{name} must be a finite number, got {v}")
    return v


def positive_float(who: str, name: str, value: Any, allow_zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``allow_zero``)."""
    what = "a finite number >= 0" if allow_zero else "a finite positive number"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {show(value)}")
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {v}")
    return v


def positive_int(who: str, name: str, value: Any) -> int:
    """An integer >= 1; booleans and non-integral floats are rejected."""
    return _int(who, name, value, 1, "a positive integer")


def nonneg_int(who: str, name: str, value: Any) -> int:
    """An integer >= 0; booleans and non-integral floats are rejected."""
    return _int(who, name, value, 0, "a nonnegative integer")


def _int(who: str, name: str, value: Any, lo: int, what: str) -> int:
    if isinstance(value, (bool, np.bool_)):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got the boolean {value}")
    integral = isinstance(value, (int, np.integer))
    if not integral and not (
        isinstance(value, (float, np.floating)) and math.isfinite(value) and value.is_integer()
    ):
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {show(value)}")
    v = int(value)
    if v < lo:
        raise DimensionError(f"{_prefix(who)}{name} must be {what}, got {v}")
    return v


def one_of(who: str, name: str, value: Any, choices: tuple[str, ...]) -> str:
    """One of the strings ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise DimensionError(
            f"{_prefix(who)}{name} must be one of {', '.join(repr(c) for c in choices)}, "
            f"got {show(value)}"
        )
    return value
