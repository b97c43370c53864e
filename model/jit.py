"""The one decorator of the model's compiled functions (numba), and whether numba is present.

Every part of the right-hand side (chain kinematics, mass matrix, body and fin hydrodynamics, the
flukes, the spring, the hybrid solve) is written once as a plain function over scalars and
preallocated arrays and decorated with :func:`kernel`: numba compiles it where it imports, and the
same source runs as plain Python where it does not or under ``NUMBA_DISABLE_JIT=1`` (the reference
of ``tests/test_kernels.py``).

Numerical faults never raise: ``error_model="numpy"`` makes a float division by zero give ±inf or
NaN as in numpy (numba's default "python" model would raise ``ZeroDivisionError`` out of a
deployment); a faulty row turns non-finite, which the callers' finite checks flag.
"""

from __future__ import annotations

import numpy as np

__all__ = ["kernel", "numba_available", "kernel_array", "kernel_arrays", "StructType",
           "StructProxy", "define_struct", "structs_enabled", "cached_struct"]

try:  # numba is a dependency, but the source must keep running without it
    from numba import config as _config
    from numba import njit as _njit
    from numba import types as _types
    from numba.experimental import structref as _structref
    _NUMBA = True
except ImportError:  # pragma: no cover - exercised only where numba is missing
    _NUMBA = False
    _njit = None


def numba_available() -> bool:
    """Whether numba imported (else every :func:`kernel` runs as plain Python)."""
    return _NUMBA


def kernel(func=None, *, inline: bool = False):
    """Compile ``func`` with numba (``nogil``, cached next to its module, numpy error model); the
    plain function where numba is missing (also reachable as ``.py_func`` when compiled).

    A part stays a compiled function of its own, which its callers link; thin wrappers and tiny
    parts are inlined at numba's IR level (``inline=True``).  Each compiled function that links
    the right-hand side lowers and links it again (2.5–3.5 s per function on a cold run), and
    IR-inlining a large part types it again in every caller (all parts inlined: 25 s of compile
    against 21 s linked).
    """
    if func is None:
        return lambda f: kernel(f, inline=inline)
    if not _NUMBA:
        func.py_func = func
        return func
    return _njit(nogil=True, cache=True, error_model="numpy",
                 inline="always" if inline else "never")(func)


def kernel_array(a, dtype=np.float64) -> np.ndarray:
    """``a`` as the one array type the kernels are compiled for: C-contiguous, aligned, writable.

    A read-only or unaligned argument is a different numba type and would compile every entry
    point a second time (a cached read-only table did so: 2 × 15 s on a cold run).
    """
    a = np.ascontiguousarray(a, dtype=dtype)  # ndim >= 1, as the kernels index it
    return a if a.flags.writeable and a.flags.aligned else a.copy()


def kernel_arrays(packed):
    """:func:`kernel_array` over a (nested) tuple of packed arrays, integer arrays staying int64."""
    if isinstance(packed, np.ndarray):
        return kernel_array(packed, np.int64 if packed.dtype.kind in "iu" else np.float64)
    if isinstance(packed, tuple):
        items = [kernel_arrays(x) for x in packed]
        return type(packed)(*items) if hasattr(packed, "_fields") else tuple(items)
    return packed


def structs_enabled() -> bool:
    """Whether packed tables go to the kernels as numba structs (compiled code only; plain
    Python reads the namedtuples themselves)."""
    return _NUMBA and not _config.DISABLE_JIT


if _NUMBA:
    class StructType(_types.StructRef):
        """Base of the packed tables' struct types: fields typed by value, not as literals."""

        def preprocess_fields(self, fields):
            return tuple((n, _types.unliteral(t)) for n, t in fields)

    StructProxy = _structref.StructRefProxy
else:  # pragma: no cover - without numba the namedtuples go to the plain functions
    StructType = StructProxy = object


def define_struct(type_class, proxy_class, fields) -> None:
    """Register ``type_class`` (a :class:`StructType`) as the numba type of ``proxy_class`` (a
    :class:`StructProxy`) with ``fields``, both defined at module level (the kernels' cache
    pickles the type by its class).

    The kernels take a packed table as one struct (a pointer) instead of a namedtuple, which
    numba flattens into every signature and call (ten small functions over a 60-array tuple
    compile in 7.2 s, over a struct in 0.65 s; the right-hand side and the step loop of a cold
    run in 21 s instead of 24 s).  Instances are built by a compiled, cached factory that calls
    ``proxy_class(*fields)``, so that no constructor compiles on a warm run.
    """
    if _NUMBA:
        _structref.register(type_class)
        _structref.define_proxy(proxy_class, type_class, list(fields))


_STRUCTS: dict = {}     # id(packed) -> (packed, struct): the packed tuple stays alive while listed


def cached_struct(packed, factory):
    """The struct ``factory(*packed)`` of a packed namedtuple, built once per tuple (the last 64
    kept); ``packed`` itself where the kernels run as plain Python."""
    if not structs_enabled():
        return packed
    hit = _STRUCTS.get(id(packed))
    if hit is not None and hit[0] is packed:
        return hit[1]
    struct = factory(*packed)
    if len(_STRUCTS) >= 64:
        _STRUCTS.pop(next(iter(_STRUCTS)), None)
    _STRUCTS[id(packed)] = (packed, struct)
    return struct
