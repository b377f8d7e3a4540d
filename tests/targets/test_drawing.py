"""The 1:1 printable circle-grid drawings: SVG, PDF and DXF measured after writing."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
import zlib

import numpy as np
import pytest

from targets import BoardSpec, CircleGridSpec, board_truth, circle_grid_truth, export
from targets.drawing import DrawingError, circle_grid_drawing

SVG_NS = {"s": "http://www.w3.org/2000/svg"}
PT_PER_MM = 72.0 / 25.4


def _mm(length: str) -> float:
    assert length.endswith("mm"), length
    return float(length[:-2])


@pytest.fixture(scope="module")
def spec():
    return CircleGridSpec(rows=5, cols=7, pitch_mm=12.0, dot_diameter_mm=5.0)


@pytest.fixture(scope="module")
def svg_root(spec, tmp_path_factory):
    path = export(spec, tmp_path_factory.mktemp("svg") / "grid.svg")
    return ET.parse(path).getroot()


def svg_mm_per_unit(root) -> tuple[float, float]:
    vb = [float(v) for v in root.get("viewBox").split()]
    return _mm(root.get("width")) / vb[2], _mm(root.get("height")) / vb[3]


def test_svg_scale_bar_measures_100_mm(svg_root):
    sx, sy = svg_mm_per_unit(svg_root)
    assert (sx, sy) == (1.0, 1.0)  # 1 user unit = 1 mm in both directions
    bar = svg_root.find(".//s:line[@id='scale-bar']", SVG_NS)
    length_mm = np.hypot(
        (float(bar.get("x2")) - float(bar.get("x1"))) * sx, (float(bar.get("y2")) - float(bar.get("y1"))) * sy
    )
    assert length_mm == pytest.approx(100.0, abs=1e-9)  # coordinates written with 4 decimals of mm
    # the 10 mm ticks sit at the bar's ends and every 10 mm between
    ticks = sorted(float(svg_root.find(f".//s:line[@id='scale-tick-{k}']", SVG_NS).get("x1")) for k in range(11))
    # tick positions of this layout have <= 4 decimals of mm, which the writer keeps exactly
    np.testing.assert_allclose(np.diff(ticks) * sx, 10.0, atol=1e-9)
    text = " ".join(t.text or "" for t in svg_root.iter("{http://www.w3.org/2000/svg}text"))
    assert "SCALE 1:1" in text and "100 mm" in text


def test_svg_dots_match_truth(spec, svg_root):
    truth = circle_grid_truth(spec)
    circles = svg_root.findall(".//s:circle", SVG_NS)
    assert len(circles) == len(truth.dots) == 35
    by_id = {c.get("id"): c for c in circles}
    pts = []
    for row in truth.dots.itertuples():
        c = by_id[f"dot-r{row.row}c{row.col}"]
        # the radii have <= 4 decimals of mm, which the writer keeps exactly
        assert 2 * float(c.get("r")) == pytest.approx(row.diameter_mm, abs=1e-9)
        assert (c.get("class") == "mark") == row.is_mark
        pts.append((float(c.get("cx")), -float(c.get("cy"))))  # SVG y grows downward
    pts = np.array(pts)
    # same geometry up to the page offset: differences equal the truth's differences
    np.testing.assert_allclose(pts - pts[0], truth.centres_mm[:, :2] - truth.centres_mm[0, :2], atol=1e-9)
    # the page is an ISO sheet that holds the whole drawing
    assert (_mm(svg_root.get("width")), _mm(svg_root.get("height"))) == (210.0, 297.0)


def test_pdf_page_is_true_size_with_a_100_mm_bar(spec, tmp_path):
    path = export(spec, tmp_path / "grid.pdf")
    data = path.read_bytes()
    assert data.startswith(b"%PDF")
    box = [float(v) for v in re.search(rb"/MediaBox\s*\[([^\]]+)\]", data).group(1).split()]
    assert box[2] - box[0] == pytest.approx(210 * PT_PER_MM, abs=0.01)  # A4 in points
    # 0.01 pt (3.5 µm) only absorbs mm -> inch -> pt float rounding of the page size
    assert box[3] - box[1] == pytest.approx(297 * PT_PER_MM, abs=0.01)
    # decompress the content streams and look for the check bar: a horizontal 283.46 pt stroke
    streams = []
    for m in re.finditer(rb"stream\r?\n(.*?)\r?\nendstream", data, re.S):
        try:
            streams.append(zlib.decompress(m.group(1)))
        except zlib.error:
            streams.append(m.group(1))
    content = b"\n".join(streams).decode("latin-1")
    segs = re.findall(r"([-\d.]+) ([-\d.]+) m\s+([-\d.]+) ([-\d.]+) l", content)
    lengths = [np.hypot(float(x2) - float(x1), float(y2) - float(y1)) for x1, y1, x2, y2 in segs]
    horizontal = [L for (x1, y1, x2, y2), L in zip(segs, lengths) if abs(float(y2) - float(y1)) < 1e-6]
    # matplotlib writes coordinates rounded to ~1e-3 pt
    assert any(abs(L - 100 * PT_PER_MM) < 0.01 for L in horizontal), sorted(horizontal)[-5:]


def test_dxf_in_target_frame_with_mm_units(spec, tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    path = export(spec, tmp_path / "grid.dxf")
    doc = ezdxf.readfile(path)
    assert doc.header["$INSUNITS"] == 4  # millimetres
    msp = doc.modelspace()
    circles = msp.query("CIRCLE")
    truth = circle_grid_truth(spec)
    assert len(circles) == len(truth.dots)
    got = np.array(sorted((c.dxf.center.x, c.dxf.center.y, 2 * c.dxf.radius) for c in circles))
    exp = np.array(sorted(map(tuple, truth.dots[["x_mm", "y_mm", "diameter_mm"]].to_numpy())))
    np.testing.assert_allclose(got, exp, atol=1e-12)  # written and read as doubles
    assert len(msp.query("HATCH")) == len(truth.dots)  # filled dots when plotted
    assert len(msp.query("CIRCLE[layer=='MARK']")) == 1
    bars = [ln for ln in msp.query("LINE[layer=='SCALEBAR']") if ln.dxf.start.y == ln.dxf.end.y]
    assert [round(ln.dxf.end.x - ln.dxf.start.x, 9) for ln in bars] == [100.0]


def test_page_choice():
    small = circle_grid_drawing(CircleGridSpec(rows=3, cols=4, pitch_mm=10, dot_diameter_mm=4))
    assert small.page_name == "A4 portrait"
    big = circle_grid_drawing(CircleGridSpec(rows=8, cols=14, pitch_mm=25, dot_diameter_mm=10))
    w, h = big.page_size_mm
    assert big.page_name.startswith(("A3", "A2")) and w >= 350 + 20 and h >= 225
    fit = circle_grid_drawing(CircleGridSpec(), page="fit")
    assert fit.page_name == "custom" and fit.page_size_mm[0] < 210
    with pytest.raises(DrawingError, match="does not fit"):
        circle_grid_drawing(CircleGridSpec(rows=8, cols=14, pitch_mm=25, dot_diameter_mm=10), page="A4")
    with pytest.raises(DrawingError, match="page"):
        circle_grid_drawing(CircleGridSpec(), page="B5")
    land = circle_grid_drawing(CircleGridSpec(), page="A4-landscape")
    assert land.page_size_mm == (297.0, 210.0)
    # the content sits inside the page with the 10 mm margin
    for d in (small, big, fit, land):
        x0, x1, y0, y1 = d.window_mm
        xs = [c.x_mm for c in d.circles] + [ln.x0_mm for ln in d.lines] + [ln.x1_mm for ln in d.lines]
        ys = [c.y_mm for c in d.circles] + [ln.y0_mm for ln in d.lines] + [t.y_mm for t in d.texts]
        assert min(xs) >= x0 + 9.99 and max(xs) <= x1 - 9.99
        assert min(ys) >= y0 + 9.99 and max(ys) <= y1 - 9.99


def test_board_sheet_blocks_at_truth_footprints(tmp_path):
    spec = BoardSpec(aliases={"r3c3": "D"})
    root = ET.parse(export(spec, tmp_path / "board.svg")).getroot()
    assert svg_mm_per_unit(root) == (1.0, 1.0)
    assert (_mm(root.get("width")), _mm(root.get("height"))) == (297.0, 420.0)  # A3: 210 mm + notes
    bar = root.find(".//s:line[@id='scale-bar']", SVG_NS)
    # the bar ends of this layout have <= 4 decimals of mm, which the writer keeps exactly
    assert float(bar.get("x2")) - float(bar.get("x1")) == pytest.approx(100.0, abs=1e-9)
    outline = [root.find(f".//s:line[@id='outline-{k}']", SVG_NS) for k in range(4)]
    x_left = min(float(ln.get("x1")) for ln in outline)
    y_bottom = max(float(ln.get("y1")) for ln in outline)  # SVG y down: the plate's y = 0 edge
    faces = board_truth(spec).faces
    for f in faces.itertuples():
        lines = [root.find(f".//s:line[@id='block-{f.face}-{k}']", SVG_NS) for k in range(4)]
        xs = [float(ln.get(a)) - x_left for ln in lines for a in ("x1", "x2")]
        ys = [y_bottom - float(ln.get(a)) for ln in lines for a in ("y1", "y2")]
        # board frame recovered from the page: block footprints equal the truth to 1e-4 mm (4 decimals)
        assert (min(xs), max(xs), min(ys), max(ys)) == pytest.approx(
            (f.x_min_mm, f.x_max_mm, f.y_min_mm, f.y_max_mm), abs=1e-4
        )
    labels = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    assert "r3c3" in labels and "h 18 mm" in labels and "D" in labels
    assert sum(lbl.startswith("h ") and lbl.endswith(" mm") for lbl in labels) == 49
