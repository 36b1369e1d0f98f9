"""Exact invariants of a closed diagram, computed under a CPU-time budget.

Knot Floer homology is fast on small diagrams but can take seconds on large irreducible ones, so
diagrams above a size threshold go to a forked worker process that the kernel stops when its own
CPU time runs out (ITIMER_PROF). A CPU-time budget, unlike a wall-clock deadline, is not reached
sooner on a busy machine, so load does not turn a verdict into "unknown".
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection

import spherogram

from perception.topology.hfk import floer_summary
from perception.topology.naming import knot_name

INLINE_MAX_CROSSINGS = 12
WALL_GUARD_FACTOR = 20.0
WALL_GUARD_MARGIN_S = 5.0


@dataclass(frozen=True)
class Invariants:
    """Invariants of the knot; genus 0 holds exactly for the unknot."""

    genus: int
    fibered: bool
    crossings_simplified: int
    alexander: tuple[int, ...]
    name: str | None


def compute_invariants(pd: Sequence[Sequence[int]]) -> Invariants:
    """Simplify with spherogram ('global'), then HFK (genus, fibered, Alexander) and a name."""
    return _named(*_floer(pd))


def _floer(pd: Sequence[Sequence[int]]):
    """The expensive part, safe in a forked worker: simplification and knot Floer homology."""
    knot = spherogram.Link([tuple(crossing) for crossing in pd])
    knot.simplify("global")
    return knot.PD_code(), floer_summary(knot)


def _named(simplified_pd, floer) -> Invariants:
    """Naming runs in this process: its census look-up needs this process's census thread."""
    return Invariants(
        genus=floer.genus,
        fibered=floer.fibered,
        crossings_simplified=len(simplified_pd),
        alexander=floer.alexander,
        name=knot_name(spherogram.Link([tuple(c) for c in simplified_pd]) if simplified_pd else spherogram.Link([])),
    )


def invariants_within(pd: Sequence[Sequence[int]], time_limit_s: float) -> Invariants | None:
    """compute_invariants, or None if it needed more than `time_limit_s` of CPU time.

    Diagrams of at most INLINE_MAX_CROSSINGS crossings finish in milliseconds and run inline;
    larger ones run in a forked process (a few ms of overhead) stopped by SIGPROF at the budget.
    A worker still running after WALL_GUARD_FACTOR times the budget in wall time (a machine so
    loaded it barely runs) is killed too, so a look never hangs.
    """
    if len(pd) <= INLINE_MAX_CROSSINGS:
        return compute_invariants(pd)
    if time_limit_s <= 0:
        return None
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    worker = context.Process(target=_work, args=(pd, sender, time_limit_s), daemon=True)
    worker.start()
    sender.close()
    try:
        if not receiver.poll(WALL_GUARD_FACTOR * time_limit_s + WALL_GUARD_MARGIN_S):
            return None
        succeeded, payload = receiver.recv()
    except EOFError as error:
        worker.join()
        if worker.exitcode == -signal.SIGPROF:  # its CPU budget ran out
            return None
        raise RuntimeError(f"invariant worker exited without a result (exit code {worker.exitcode})") from error
    finally:
        if worker.is_alive():
            worker.kill()
        worker.join()
        receiver.close()
    if not succeeded:
        raise payload
    return _named(*payload)


def _work(pd: Sequence[Sequence[int]], sender: Connection, cpu_limit_s: float) -> None:
    signal.signal(signal.SIGPROF, signal.SIG_DFL)  # the default action ends this process at the budget
    signal.setitimer(signal.ITIMER_PROF, cpu_limit_s)
    try:
        sender.send((True, _floer(pd)))
    except Exception as error:  # re-raised in the parent, which owns error handling
        sender.send((False, error))
    finally:
        sender.close()
