"""Time at the bag boundary: float64 seconds <-> ``builtin_interfaces/Time`` <-> int nanoseconds.

Float64 seconds become ``(sec, nanosec)`` exactly: the binary value of the float is rounded to
the nearest nanosecond, halves away from zero. ``(sec, nanosec)`` and integer nanoseconds become
the float64 nearest to ``sec + nanosec·1e-9`` (correctly rounded). So a ``Time`` survives
Time → float → Time below 2²² s (48 days); epoch stamps (~1.7e9 s) are resolved to 2.4e-7 s by
float64 itself. A float survives float → Time → float when it is the float nearest its own
nanosecond: always from 2²³ s on (every epoch stamp), and below that for stamps made as
``ns / 1e9``, but not for sums such as ``1.0 + 0.02 * 7`` (1.1400000000000001 reads back as 1.14).

Record (log) times of a bag are integer nanoseconds; :func:`record_seconds` is their float
seconds as the fusion stage receives them.
"""

from __future__ import annotations

import math

from vinenav.errors import InputError

NS_PER_S = 1_000_000_000
"""Nanoseconds in a second."""

_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1
_S_PER_NS = 1e-9


def seconds_from_nanoseconds(stamp_ns: int) -> float:
    """The float64 nearest to ``stamp_ns`` nanoseconds, in seconds (correctly rounded)."""
    return int(stamp_ns) / NS_PER_S


def seconds_from_time(sec: int, nanosec: int) -> float:
    """The float64 nearest to ``sec + nanosec·1e-9`` seconds (correctly rounded)."""
    return seconds_from_nanoseconds(int(sec) * NS_PER_S + int(nanosec))


def record_seconds(log_ns: int) -> float:
    """A record (log) time of a bag, integer nanoseconds, as float seconds: ``log_ns · 1e-9``.

    The product is within one float64 ulp of :func:`seconds_from_nanoseconds` but not always
    equal to it; it is what the fusion stage has always received as arrival time, kept so that
    its results stay bit-identical.
    """
    return log_ns * _S_PER_NS


def nanoseconds_from_seconds(stamp_s: float) -> int:
    """The exact value of ``stamp_s`` (seconds) in integer nanoseconds, halves away from zero.

    Raises:
        InputError: the stamp is NaN or infinite (field ``stamp_s``).
    """
    if not math.isfinite(stamp_s):
        raise InputError(f"stamp {stamp_s!r} is not finite", field="stamp_s")
    numerator, denominator = stamp_s.as_integer_ratio()  # exact; denominator a power of 2
    whole, remainder = divmod(abs(numerator) * NS_PER_S, denominator)
    if 2 * remainder >= denominator:
        whole += 1
    return whole if numerator >= 0 else -whole


def time_from_seconds(stamp_s: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of a ``builtin_interfaces/Time`` for ``stamp_s`` seconds.

    ``nanosec`` is in [0, 1e9); ``sec`` may be negative but must fit ROS 2's int32.

    Raises:
        InputError: non-finite stamp or one outside the int32 seconds of ROS 2 time.
    """
    sec, nanosec = divmod(nanoseconds_from_seconds(stamp_s), NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        raise InputError(f"stamp {stamp_s!r} s is outside ROS 2 time (int32 s)", field="stamp_s")
    return sec, nanosec
