"""Bisection for the largest admissible value, as a chain of probes run as Dask futures.

A :class:`Bisection` finds the boundary of ``ok(x)`` on ``[lo, cap]`` assuming ``ok(lo)``
(the unperturbed case, checked separately) and a single change from ok to not ok: it probes
``cap`` first (ok: the answer is ``cap``, reported as capped); otherwise it halves ``[lo, hi]``
(arithmetically, or geometrically for ``geometric=True``) until ``hi - lo <= tol`` (or
``hi / lo <= 1 + tol``). The answer is ``lo``: the largest value *verified* ok. Many bisections
run side by side: :func:`run_bisections` keeps one probe of each in flight.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .cluster import TaskRunner


@dataclass
class Bisection:
    """State of one bisection.

    Parameters
    ----------
    name
        Label (e.g. ``"m_b+"``).
    lo
        A value known (assumed) ok; for ``geometric`` it must be > 0.
    cap
        The largest value searched.
    tol
        Stop when ``hi - lo <= tol`` (or ``hi / lo <= 1 + tol`` when ``geometric``).
    geometric
        Halve in log scale (for a range spanning decades).
    """

    name: str
    lo: float
    cap: float
    tol: float
    geometric: bool = False
    hi: float = math.nan
    capped: bool = False
    done: bool = False
    probes: list[tuple[float, bool, dict[str, Any] | None]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.geometric and self.lo <= 0:
            raise ValueError(f"{self.name}: a geometric bisection needs lo > 0, got {self.lo}")
        if not self.cap > self.lo:
            raise ValueError(f"{self.name}: cap ({self.cap}) must be above lo ({self.lo})")

    def next_value(self) -> float | None:
        """The value to probe next (None when done)."""
        if self.done:
            return None
        if math.isnan(self.hi):
            return self.cap
        return math.sqrt(self.lo * self.hi) if self.geometric else 0.5 * (self.lo + self.hi)

    def update(self, x: float, ok: bool, result: dict[str, Any] | None = None, error: str | None = None) -> None:
        """Record probe ``x`` (a failed task, ``error``, counts as not ok and is kept)."""
        self.probes.append((x, ok, result))
        if error is not None:
            self.errors.append(f"{x!r}: {error}")
        if math.isnan(self.hi):
            if ok:
                self.lo, self.capped, self.done = x, True, True
                return
            self.hi = x
        elif ok:
            self.lo = x
        else:
            self.hi = x
        width = self.hi / self.lo - 1.0 if self.geometric else self.hi - self.lo
        if width <= self.tol:
            self.done = True

    @property
    def value(self) -> float:
        """The largest value verified ok (``lo`` until a probe succeeds)."""
        return self.lo

    def expected_probes(self) -> int:
        """Probes needed at most (cap probe included)."""
        span = math.log(self.cap / self.lo) / math.log1p(self.tol) if self.geometric else (self.cap - self.lo) / self.tol
        return 1 + max(0, math.ceil(math.log2(max(span, 1.0))))


def run_bisections(runner: TaskRunner, bisections: Sequence[Bisection],
                   task: Callable[[Bisection, float], tuple[Callable[..., Any], tuple]],
                   ok: Callable[[dict[str, Any]], bool],
                   on_probe: Callable[[Bisection, float, dict[str, Any] | None, str | None], None] | None = None
                   ) -> None:
    """Run every bisection to the end, one probe of each in flight at a time.

    Parameters
    ----------
    runner
        Submits and collects the probes.
    bisections
        The searches (advanced in place).
    task
        ``task(bisection, x) -> (fn, args)``: the probe of value x.
    ok
        Judges a probe's result.
    on_probe
        Called after each probe (e.g. to save it).
    """
    runner.add_total(sum(b.expected_probes() for b in bisections))
    counter = [0]

    def submit(b: Bisection) -> None:
        x = b.next_value()
        if x is None:
            return
        fn, args = task(b, x)
        counter[0] += 1
        runner.submit((b, x), fn, *args, key=f"bisect-{b.name}-{counter[0]}-{id(runner)}")

    for b in bisections:
        submit(b)
    for (b, x), value, error in runner:
        good = error is None and bool(ok(value))
        b.update(x, good, value, error)
        if on_probe is not None:
            on_probe(b, x, value, error)
        submit(b)
