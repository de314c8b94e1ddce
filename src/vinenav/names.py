"""Distinct names for things the user named alike: estimates that share a file stem, and the
report files made from their names."""

from __future__ import annotations

from collections.abc import Iterable


def unique_names(names: Iterable[str]) -> list[str]:
    """The names, made distinct (case-insensitively, as they become file names) by adding ``_2``,
    ``_3``… to a name an earlier one already has.

    Stable: the first occurrence of a name keeps it, and a generated name is never one that any
    input has, so ``est est est_2`` give ``est est_3 est_2`` and no estimate hides another.

    Args:
        names: the wanted names, in input order.

    Returns:
        One distinct name per input, in the same order.
    """
    wanted = list(names)
    inputs = {name.casefold() for name in wanted}
    used: set[str] = set()
    result: list[str] = []
    for name in wanted:
        unique, k = name, 1
        while unique.casefold() in used or (k > 1 and unique.casefold() in inputs):
            k += 1
            unique = f"{name}_{k}"
        used.add(unique.casefold())
        result.append(unique)
    return result
