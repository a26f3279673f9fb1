"""The time loop: initialise in static equilibrium, step the algorithm, call the observers.

Call order: ``ex.initialize()`` → for every observer ``start(ex)``, ``observe(ex, 0)`` → per
macro step n: ``algorithm.step(ex, n)``, ``ex.check(n + 1)``, every ``observe(ex, n + 1)`` →
every ``finish(ex, n)``, also when the loop stops on an error. Time is an integer step counter:
t_n = t0 + n·h.
"""
from __future__ import annotations

from dataclasses import dataclass

from master.cosim.exchange import Exchange
from master.cosim.interrupt import STOP

@dataclass
class LoopResult:
    steps_done: int
    init_iterations: int


def simulate(ex: Exchange, algorithm, n_steps, observers=()) -> LoopResult:
    """Initialize the coupled system in static equilibrium and run ``n_steps`` macro
    steps (an int, or a function of the initialized Exchange, e.g. of the train's
    extent). ``ex.n_steps`` holds the count. Observers get ``start(ex)``,
    ``observe(ex, n)`` after every step (n = steps done), and ``finish(ex, n)`` also
    when the loop stops on an error or on a requested stop (``master.cosim.interrupt``)."""
    n = 0
    try:
        it = ex.initialize()
        ex.n_steps = n_steps = int(n_steps(ex) if callable(n_steps) else n_steps)
        for obs in observers:
            obs.start(ex)
            obs.observe(ex, 0)
        for n in range(n_steps):
            STOP.check(ex.time(n))          # a requested stop ends the loop between steps
            algorithm.step(ex, n)
            ex.check(n + 1)
            for obs in observers:
                obs.observe(ex, n + 1)
        n = n_steps
    finally:
        for obs in observers:
            obs.finish(ex, n)
    return LoopResult(n, it)
