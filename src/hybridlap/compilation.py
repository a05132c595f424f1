"""The numba kernels' compilation: a notice when it starts, its time, and compiling ahead.

numba compiles a kernel the first time it is called with new argument types
and keeps the result in its on-disk cache (under ``NUMBA_CACHE_DIR``; see
:func:`hybridlap._numba_cache_dir`), so that later processes load it in a
fraction of a second. This module watches numba's ``numba:compile`` events
(which fire only for a real compilation, not for a load from the cache):

* :data:`CLOCK` counts the time numba spends compiling kernels or loading them
  from its cache, so that a result's run time can exclude it
  (:func:`compile_seconds`);
* at the first compilation of a process it calls the notice callback once
  (:func:`set_notice`): the CLI prints to stderr that the kernels are being
  compiled for the first time and about how long that takes; the library's
  default only logs it;
* :func:`compile_all` compiles every kernel ahead of time, on small built-in
  cases (``hybridlap compile``).
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from numba.core import event

log = logging.getLogger("hybridlap")

FIRST_RUN_ESTIMATE = "about 10-20 s for a lap and about 1-2 min for every command"
"""What the notice says the first compilation costs (measured on a 2-core machine; the
README gives the figures and the command that measured them)."""


class _Notice(event.Listener):
    """Calls the notice callback at the first real compilation of a hybridlap kernel."""

    def __init__(self) -> None:
        self.compiled = 0
        self.callback: Callable[[str], None] | None = None
        self._lock = threading.Lock()

    @staticmethod
    def _ours(ev) -> bool:
        dispatcher = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        return module.startswith("hybridlap")

    def on_start(self, ev) -> None:
        if not self._ours(ev):
            return
        with self._lock:
            self.compiled += 1
            first = self.compiled == 1
        if first:
            message = ("compiling the numba kernels for the first time "
                       f"({FIRST_RUN_ESTIMATE}; `hybridlap compile` does it ahead); they are "
                       f"cached in {os.environ.get('NUMBA_CACHE_DIR', 'numba cache')}")
            if self.callback is not None:
                self.callback(message)
            else:
                log.info(message)

    def on_end(self, ev) -> None:
        pass


class _Clock(event.Listener):
    """Sums the wall time numba holds its compiler lock: compiling kernels, or loading
    them from the disk cache [s]. The lock is re-entrant, so only the outermost
    holding counts."""

    def __init__(self) -> None:
        self.total = 0.0
        self._depth = 0
        self._start = 0.0

    def on_start(self, ev) -> None:
        if self._depth == 0:
            self._start = time.perf_counter()
        self._depth += 1

    def on_end(self, ev) -> None:
        if self._depth == 0:
            return
        self._depth -= 1
        if self._depth == 0:
            self.total += time.perf_counter() - self._start


NOTICE = _Notice()
CLOCK = _Clock()
event.register("numba:compile", NOTICE)
event.register("numba:compiler_lock", CLOCK)


def set_notice(callback: Callable[[str], None] | None) -> None:
    """Call ``callback(message)`` (once per process) when the first compilation starts;
    None restores the default, a log message."""
    NOTICE.callback = callback


def compile_seconds() -> float:
    """Wall time this process has spent in numba so far, compiling kernels or loading them
    from the disk cache [s]."""
    return CLOCK.total


def compilations() -> int:
    """How many hybridlap kernels this process has compiled (not loaded) so far."""
    return NOTICE.compiled


@dataclass(frozen=True)
class CompileStep:
    """One group of kernels compiled (or loaded) by :func:`compile_all`."""

    name: str
    seconds: float          # wall time of the step [s]
    compile_seconds: float  # of which numba compiled or loaded kernels [s]
    compiled: int           # kernels compiled (0: all loaded from the cache)


def _steps():
    """(name, callable) for every group of kernels, on small built-in cases."""
    import numpy as np

    import hybridlap as hl
    from .analysis import braking_manoeuvre, recoverable_energy
    from .optimisers.energy import EnergyProblem
    from .optimisers.fco import FCOProblem
    from .optimisers.lto import LTOProblem
    from .optimisers.pso import RaceProblem
    from .optimisers.stint import LapTable, solve_stint

    car = hl.load_car("f1-2009")
    track = hl.load_track("two-straights", step=5.0)

    def lap():
        hl.simulate_lap(car, track)
        hl.simulate_lap(car, track, standing_start=True).channels

    def kers_lap():
        for layout in ("E2", "M1"):
            hl.simulate_lap(car, track, kers=layout, rules="fia-2009").summary()

    def fco():
        FCOProblem(car, track, energy_step=40e3, power_levels=3).solve()

    def lto():
        problem = LTOProblem(car, track, zones=2, energy_unit=0.5, workers=1)
        problem.solve("exact")
        problem.solve("brute-force")

    def energy():
        car26 = hl.load_car("f1-2026")
        EnergyProblem(car26, track, mode="sustaining", unit=400e3, state_unit=400e3,
                      clip_points=1, lift_points=1).solve()

    def stint():
        solve_stint(2, LapTable(np.array([0.0, 1.0]), np.ones((2, 2))), 0.0)

    def race():
        problem = RaceProblem(car, track, strategy="none", settings={"laps": 8})
        problem.solve("exact")
        problem.solve("brute-force")

    def analysis():
        recoverable_energy(hl.simulate_lap(car, track), 60e3, 0.7)
        braking_manoeuvre(car, "E2", "fia-2009", 300 / 3.6, 100 / 3.6, step=1.0)
        np.zeros(1)

    return [("lap", lap), ("KERS lap", kers_lap), ("fuel consumption optimiser", fco),
            ("lap-time optimiser", lto), ("energy optimiser", energy), ("stint DP", stint),
            ("race and pit stop optimiser", race),
            ("power flows and recoverable energy", analysis)]


def compile_all(progress: Callable[[CompileStep], None] | None = None) -> list[CompileStep]:
    """Compile (or load from the cache) every kernel of hybridlap ahead of time.

    Each group runs once on a small built-in case; ``progress`` is called after
    each. Returns the steps with their times.
    """
    out = []
    for name, step in _steps():
        c0, k0 = compile_seconds(), compilations()
        t0 = time.perf_counter()
        step()
        done = CompileStep(name, time.perf_counter() - t0, compile_seconds() - c0,
                           compilations() - k0)
        out.append(done)
        if progress is not None:
            progress(done)
    return out


class Stopwatch:
    """Wall time of a block, without the time numba spent compiling inside it.

    >>> with Stopwatch() as sw:
    ...     pass
    >>> sw.runtime >= 0.0
    True
    """

    def __enter__(self) -> "Stopwatch":
        self._c0 = compile_seconds()
        self._t0 = time.perf_counter()
        self.runtime = 0.0
        self.compile_time = 0.0
        return self

    def __exit__(self, *exc) -> None:
        elapsed = time.perf_counter() - self._t0
        self.compile_time = compile_seconds() - self._c0
        self.runtime = max(elapsed - self.compile_time, 0.0)

    def lap(self) -> float:
        """The run time so far, without compilation [s]."""
        return max(time.perf_counter() - self._t0 - (compile_seconds() - self._c0), 0.0)


def run_clock() -> tuple[float, float]:
    """A start mark for :func:`run_time`: the wall clock and the compile time so far [s]."""
    return time.perf_counter(), compile_seconds()


def run_time(mark: tuple[float, float]) -> float:
    """Wall time since ``mark`` (:func:`run_clock`) without the compilation in it [s]."""
    t0, c0 = mark
    return max(time.perf_counter() - t0 - (compile_seconds() - c0), 0.0)
