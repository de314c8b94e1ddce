"""Unique estimate names: distinct, stable, never another input's name."""

from __future__ import annotations

from pathlib import PurePosixPath

from hypothesis import given, settings
from hypothesis import strategies as st

from vinenav.names import unique_names

stems = st.sampled_from(["est", "EST", "est_2", "est_3", "Est_2", "a", "a_2_2", ""])
paths = st.lists(
    st.tuples(st.sampled_from(["a", "b", "c/d"]), stems | st.text(max_size=6)), max_size=12
).map(lambda parts: [PurePosixPath(folder) / f"{stem}.txt" for folder, stem in parts])


@settings(max_examples=300, deadline=None)
@given(paths=paths)
def test_names_of_any_paths_are_distinct_and_stable(paths: list[PurePosixPath]):
    wanted = [p.stem for p in paths]
    names = unique_names(wanted)
    assert len({n.casefold() for n in names}) == len(names) == len(wanted)
    inputs = {w.casefold() for w in wanted}
    seen: set[str] = set()
    for want, got in zip(wanted, names, strict=True):
        if want.casefold() not in seen:
            assert got == want  # the first of its name keeps it
        else:
            assert got.casefold() not in inputs  # never another input's name
            assert got.startswith(f"{want}_")
        seen.add(want.casefold())
    assert unique_names(wanted) == names


def test_a_stem_that_looks_generated_keeps_its_name():
    assert unique_names(["est", "est", "est_2"]) == ["est", "est_3", "est_2"]
    assert unique_names(["a b", "a", "A", "a"]) == ["a b", "a", "A_2", "a_3"]
