"""_plenometry: TOML, jsonable, rng, validators and the PCD encoder, against independent readings."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from _plenometry import (
    as_generator,
    check_number,
    jsonable,
    pcd_bytes,
    read_toml_table,
    toml_table_string,
    toml_value,
)


class SpecError(ValueError):
    pass


def test_read_toml_table_errors_name_the_file(tmp_path):
    good = tmp_path / "a.toml"
    good.write_text("[board]\nx_mm = 1.5\n[other]\ny = 2\n")
    assert read_toml_table(good, "board", SpecError) == {"x_mm": 1.5}
    with pytest.raises(SpecError, match=r"a\.toml: expected a \[camera\] table"):
        read_toml_table(good, "camera", SpecError)
    bad = tmp_path / "b.toml"
    bad.write_text("[board\n")
    with pytest.raises(SpecError, match=r"b\.toml: not valid TOML"):
        read_toml_table(bad, "board", SpecError)
    binary = tmp_path / "c.toml"
    binary.write_bytes(b"\xff\xfe\x00[board]")
    with pytest.raises(SpecError, match=r"c\.toml: not a UTF-8 text file"):
        read_toml_table(binary, "board", SpecError)
    with pytest.raises(SpecError, match="cannot read"):
        read_toml_table(tmp_path / "missing.toml", "board", SpecError)


def test_commented_table_reads_back_with_tomllib():
    data = {"size_mm": 2.5, "matrix_mm": [[1.0, 2.0], [3.0, 4.0]], "aliases": {"r0c0": "A"}, "extra": 7}
    docs = {
        "size_mm": "edge length",
        "matrix_mm": "heights",
        "absent": ("an optional key", "absent = 3"),
        "aliases": ("user names", "[t.aliases]"),
    }
    text = toml_table_string("t", data, docs, header="# header line")
    parsed = tomllib.loads(text)["t"]
    # every value survives, the unknown key too (never dropped), the absent one stays commented out
    assert parsed == {"size_mm": 2.5, "matrix_mm": [[1.0, 2.0], [3.0, 4.0]], "aliases": {"r0c0": "A"}, "extra": 7}
    assert "# absent = 3" in text and text.startswith("# header line")


def test_toml_value_numpy_scalars_and_inline_tables():
    assert tomllib.loads("v = " + toml_value({"a": np.float64(0.5), "b": [np.int64(2), 3]}))["v"] == {
        "a": 0.5,
        "b": [2, 3],
    }


@dataclasses.dataclass
class _Rec:
    a: float
    p: Path


def test_jsonable_produces_what_json_writes():
    obj = {1: np.arange(3), "nan": float("nan"), "rec": _Rec(np.float32(0.5), Path("/x/y")), "s": {np.int64(4)}}
    out = json.loads(json.dumps(jsonable(obj), allow_nan=False))  # allow_nan=False: no NaN may remain
    assert out == {"1": [0, 1, 2], "nan": None, "rec": {"a": 0.5, "p": "/x/y"}, "s": [4]}


def test_as_generator_is_reproducible_and_refuses_non_seeds():
    assert as_generator(7).random() == np.random.default_rng(7).random()
    assert as_generator(None).random() == np.random.default_rng(0).random()
    g = np.random.default_rng(1)
    assert as_generator(g) is g  # a shared stream is passed through, not re-seeded
    for bad in (1.5, True, "3", -1):
        with pytest.raises(SpecError, match="seed_x"):
            as_generator(bad, error=SpecError, name="seed_x")


@pytest.mark.parametrize(
    ("value", "kw", "ok"),
    [
        (0.0, {"minimum": 0}, True),
        (0.0, {"minimum": 0, "strict": True}, False),
        (5, {"maximum": 5}, True),
        (math.inf, {}, False),
        (math.nan, {}, False),
        (True, {}, False),
        ("2", {}, True),
        ("two", {}, False),
        (None, {}, False),
    ],
)
def test_check_number(value, kw, ok):
    if ok:
        assert check_number("depth_mm", value, **kw) == float(value)
    else:
        with pytest.raises(SpecError, match=r"^depth_mm: expected a finite number"):
            check_number("depth_mm", value, error=SpecError, **kw)


def test_pcd_bytes_layout_matches_the_pcd_spec():
    pts = np.array([[1.0, 2.0, 3.0], [-4.5, 5.25, 1e6]])
    intensity = np.array([0.5, 1.5], dtype=np.float32)
    data = pcd_bytes(pts, dtype="f8", extra={"intensity": intensity})
    head, _, body = data.partition(b"DATA binary\n")
    lines = dict(line.split(" ", 1) for line in head.decode().splitlines() if not line.startswith("#"))
    assert lines["FIELDS"] == "x y z intensity" and lines["SIZE"] == "8 8 8 4" and lines["TYPE"] == "F F F F"
    assert lines["POINTS"] == "2" and lines["WIDTH"] == "2" and lines["HEIGHT"] == "1"
    rec = np.frombuffer(body, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("i", "<f4")])
    np.testing.assert_array_equal(np.column_stack([rec["x"], rec["y"], rec["z"]]), pts)
    np.testing.assert_array_equal(rec["i"], intensity)
    ascii_rows = pcd_bytes(pts, data="ascii").partition(b"DATA ascii\n")[2].decode().split()
    # float32 coordinates: 1e6 and the halves are exact in float32
    assert [float(v) for v in ascii_rows] == pts.ravel().tolist()


def test_pcd_bytes_refuses_bad_shapes():
    with pytest.raises(ValueError, match="points_mm"):
        pcd_bytes(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="width, height"):
        pcd_bytes(np.zeros((6, 3)), width=4, height=2)
    with pytest.raises(ValueError, match=r"extra\['rgb'\]"):
        pcd_bytes(np.zeros((2, 3)), extra={"rgb": np.zeros(3, dtype=np.uint32)})


def test_pcd_header_is_the_head_of_pcd_bytes():
    """A writer streaming points after pcd_header writes the file pcd_bytes makes."""
    import numpy as np

    from _plenometry import pcd_bytes, pcd_header

    pts = np.arange(36, dtype=float).reshape(12, 3) / 7.0
    for dtype in ("f4", "f8"):
        whole = pcd_bytes(pts, dtype=dtype, width=4, height=3)
        assert pcd_header(12, dtype=dtype, width=4, height=3) + pts.astype("<" + dtype).tobytes() == whole
    with pytest.raises(ValueError, match="width, height"):
        pcd_header(12, width=5, height=3)
