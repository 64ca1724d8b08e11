"""Scalar time functions f(t) (dimensionless, t in s) that scale loads, with the formulas and the
validation messages of the Rust FEM's (fem-server/src/timefn.rs), so that a ``function = {...}``
table means the same in both participants:

- ``constant``: f = value (default 1);
- ``ramp``: 0 before ``t_start`` (default 0), linear to ``value`` (default 1) at ``t_end``, then held;
- ``sine``: f = offset + amplitude sin(2 pi frequency t + phase) (amplitude 1, phase 0 rad, offset 0);
- ``haversine``: a train of ``count`` (default unlimited) pulses, one per ``period`` (default
  ``duration``) from ``t_start`` (default 0): f = amplitude sin^2(pi tau / duration) for
  0 <= tau < duration within each period, else 0;
- ``table``: piecewise linear through (times[i], values[i]), held constant outside.

The operations are those of the Rust code in the same order (f64 throughout), so both evaluate
the same bits for the same t.
"""

import bisect
import math
from dataclasses import dataclass
from decimal import Decimal


class TimeFunctionError(Exception):
    """Invalid parameters; the message is the Rust FEM's (without the key, which the caller adds)."""


def rust_display(x):
    """``x`` as Rust's ``{}`` prints an f64 (shortest round trip, no exponent, "1" for 1.0), so that
    messages read as the Rust FEM's."""
    if isinstance(x, int):
        return str(x)
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = format(Decimal(repr(x)), "f")
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return s


@dataclass(frozen=True)
class Constant:
    """f(t) = value."""

    value: float = 1.0

    def validate(self):
        """Always valid."""

    def eval(self, t):
        """f(t) (-)."""
        return self.value


@dataclass(frozen=True)
class Ramp:
    """0 before t_start (s), linear to value at t_end (s), then held."""

    t_end: float
    t_start: float = 0.0
    value: float = 1.0

    def validate(self):
        """Raises unless t_end > t_start."""
        if not self.t_end > self.t_start:
            raise TimeFunctionError(
                f"ramp needs t_end > t_start (got {rust_display(self.t_start)} .. {rust_display(self.t_end)})"
            )

    def eval(self, t):
        """f(t) (-)."""
        return self.value * min(max((t - self.t_start) / (self.t_end - self.t_start), 0.0), 1.0)


@dataclass(frozen=True)
class Sine:
    """f(t) = offset + amplitude sin(2 pi frequency t + phase); frequency in Hz, phase in rad."""

    frequency: float
    amplitude: float = 1.0
    phase: float = 0.0
    offset: float = 0.0

    def validate(self):
        """Raises unless the frequency is finite."""
        if not math.isfinite(self.frequency):
            raise TimeFunctionError("sine frequency must be finite")

    def eval(self, t):
        """f(t) (-)."""
        return self.offset + self.amplitude * math.sin(2.0 * math.pi * self.frequency * t + self.phase)


@dataclass(frozen=True)
class Haversine:
    """Pulses amplitude sin^2(pi tau / duration) of ``duration`` (s), one per ``period`` (s, None:
    = duration) from ``t_start`` (s); ``count`` pulses (None: unlimited)."""

    duration: float
    amplitude: float = 1.0
    period: float = None
    count: int = None
    t_start: float = 0.0

    def validate(self):
        """Raises unless duration > 0 and period (if given) >= duration."""
        if not self.duration > 0.0:
            raise TimeFunctionError(f"haversine duration must be > 0 s, got {rust_display(self.duration)}")
        if self.period is not None and self.period < self.duration:
            raise TimeFunctionError(
                f"haversine period {rust_display(self.period)} s is shorter than its duration "
                f"{rust_display(self.duration)} s"
            )

    def eval(self, t):
        """f(t) (-)."""
        p = self.duration if self.period is None else self.period
        s = t - self.t_start
        if s < 0.0:
            return 0.0
        k = math.floor(s / p)
        if self.count is not None and k >= self.count:
            return 0.0
        tau = s - k * p
        if tau < self.duration:
            x = math.sin(math.pi * tau / self.duration)
            return self.amplitude * (x * x)
        return 0.0


@dataclass(frozen=True)
class Table:
    """Piecewise linear through (times[i] (s), values[i] (-)); held constant outside."""

    times: tuple
    values: tuple

    def validate(self):
        """Raises unless times and values are equally long and non-empty, times strictly increasing."""
        if not self.times or len(self.times) != len(self.values):
            raise TimeFunctionError(
                f"table needs equally long, non-empty times and values (got {len(self.times)} and {len(self.values)})"
            )
        if any(not b > a for a, b in zip(self.times, self.times[1:])):
            raise TimeFunctionError("table times must increase strictly")

    def eval(self, t):
        """f(t) (-)."""
        times, values = self.times, self.values
        if t <= times[0]:
            return values[0]
        if t >= times[-1]:
            return values[-1]
        i = bisect.bisect_right(times, t)
        t0, t1, v0, v1 = times[i - 1], times[i], values[i - 1], values[i]
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


# type name -> (class, required keys, optional keys with their kind)
KINDS = {
    "constant": (Constant, (), ("value",)),
    "ramp": (Ramp, ("t_end",), ("t_start", "value")),
    "sine": (Sine, ("frequency",), ("amplitude", "phase", "offset")),
    "haversine": (Haversine, ("duration",), ("amplitude", "period", "count", "t_start")),
    "table": (Table, ("times", "values"), ()),
}
