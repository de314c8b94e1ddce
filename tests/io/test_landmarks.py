"""The landmark map file: exact round trip and one clear error per bad row."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinenav.errors import InputError
from vinenav.io.landmarks import LandmarkTable, landmarks_text, read_landmarks

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
radius = st.floats(min_value=1e-4, max_value=10.0)


@given(st.lists(st.tuples(finite, finite, radius), min_size=0, max_size=20))
def test_round_trip_is_exact(tmp_path_factory: pytest.TempPathFactory, rows) -> None:
    table = LandmarkTable(
        tuple(f"lm{k}" for k in range(len(rows))),
        np.array([r[:2] for r in rows], dtype=np.float64).reshape(-1, 2),
        np.array([r[2] for r in rows], dtype=np.float64),
    )
    path = tmp_path_factory.mktemp("lm") / "landmarks.csv"
    path.write_text(landmarks_text(table), encoding="utf-8")
    back = read_landmarks(path)
    assert back.ids == table.ids
    assert np.array_equal(back.positions_xy, table.positions_xy)
    assert np.array_equal(back.radii_m, table.radii_m)


@pytest.mark.parametrize(
    ("text", "line", "field", "message"),
    [
        ("x,y\n", 1, None, "the header must be 'id,x_m,y_m,radius_m'"),
        ("", 1, None, "the header must be"),
        ("id,x_m,y_m,radius_m\na,1,2\n", 2, None, "expected 4 fields, got 3"),
        ("id,x_m,y_m,radius_m\na,1,two,0.1\n", 2, "y_m", "'two' is not a number"),
        ("id,x_m,y_m,radius_m\na,1,2,0.1\n\na,3,4,0.1\n", 4, "id", "duplicate landmark id 'a'"),
        ("id,x_m,y_m,radius_m\na,nan,2,0.1\n", 2, "x_m", "not finite"),
        ("id,x_m,y_m,radius_m\na,1,2,0\n", 2, "radius_m", "radius must be > 0"),
    ],
)
def test_bad_rows_name_file_line_and_field(
    tmp_path: Path, text: str, line: int, field: str | None, message: str
) -> None:
    path = tmp_path / "landmarks.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message) as info:
        read_landmarks(path)
    assert info.value.path == str(path)
    assert info.value.line == line
    assert info.value.field == field


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read the landmark map"):
        read_landmarks(tmp_path / "none.csv")
