"""Names for knots: SnapPy's census look-up for hyperbolic summands, a torus-knot table otherwise.

SnapPy must be imported on the main thread. Its knot tables are SQLite databases, and a SQLite
connection serves only the thread that opened it, so each thread that names a knot (a session
analyses on its worker threads) opens its own connections to the two knot tables, once.
"""

from __future__ import annotations

import re
import threading

import snappy  # also registers Link.exterior with spherogram
import spherogram

from perception.topology.hfk import floer_summary

# Prime knots up to 10 crossings that are not hyperbolic are exactly these torus knots; the
# Alexander polynomial tells them apart (SnapPy's identify() cannot: no hyperbolic structure).
_TORUS_KNOTS: dict[tuple[int, ...], str] = {
    (1, -1, 1): "3_1",
    (1, -1, 1, -1, 1): "5_1",
    (1, -1, 1, -1, 1, -1, 1): "7_1",
    (1, -1, 0, 1, 0, -1, 1): "8_19",
    (1, -1, 1, -1, 1, -1, 1, -1, 1): "9_1",
    (1, -1, 0, 1, -1, 1, 0, -1, 1): "10_124",
}
_ROLFSEN = re.compile(r"^(\d+)_(\d+)\(0,0\)$")
_HOSTE_THISTLETHWAITE = re.compile(r"^(K\d+[an]\d+)\(0,0\)$")


def knot_name(knot: spherogram.Link) -> str | None:
    """'0_1', a prime name like '5_2', or summands joined by '#' (sorted); None if unknown.

    Chirality is ignored: a knot and its mirror get the same name. `knot` is not modified.
    """
    if not knot.crossings:
        return "0_1"
    names = []
    for summand in knot.deconnect_sum(destroy_original=False):
        summand.simplify("global")
        name = _prime_name(summand)
        if name is None:
            return None
        names.append(name)
    return "#".join(sorted(names, key=_table_order))


_THREAD_TABLES = threading.local()


def _knot_tables() -> tuple:
    """This thread's Rolfsen and Hoste-Thistlethwaite tables (SnapPy's table classes open a connection when made)."""
    if not hasattr(_THREAD_TABLES, "tables"):
        _THREAD_TABLES.tables = (type(snappy.LinkExteriors)(), type(snappy.HTLinkExteriors)())
    return _THREAD_TABLES.tables


def _census(knot: spherogram.Link) -> tuple[list[str], str]:
    exterior = knot.exterior()
    found = [table.identify(exterior) for table in _knot_tables()]
    return [str(manifold) for manifold in found if manifold], exterior.solution_type()


def _prime_name(knot: spherogram.Link) -> str | None:
    candidates, solution_type = _census(knot)
    for candidate in candidates:
        match = _ROLFSEN.match(candidate)
        if match and int(match.group(1)) <= 10:
            return f"{match.group(1)}_{match.group(2)}"
    for candidate in candidates:
        match = _HOSTE_THISTLETHWAITE.match(candidate)
        if match:
            return match.group(1)
    if solution_type == "all tetrahedra positively oriented":
        return None
    return _TORUS_KNOTS.get(floer_summary(knot).alexander)


def _table_order(name: str) -> tuple[int, int, str]:
    match = re.match(r"^(\d+)_(\d+)$", name)
    return (int(match.group(1)), int(match.group(2)), name) if match else (99, 0, name)
