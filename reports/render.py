"""3-D deviation map: a pyvista off-screen render of a cloud over the CAD board.

The cloud (board frame) is coloured by its signed vertical deviation from the CAD top surfaces
and drawn over the grey CAD mesh. Rendering is off-screen: without an X display VTK is told to
use its EGL window (Mesa's ``libEGL_mesa`` + ``swrast``/llvmpipe; Debian packages ``libegl1``,
``libegl-mesa0``, ``libgl1-mesa-dri``, ``libgbm1``), which needs no X server and no xvfb.

Because a broken OpenGL stack can abort the whole process (not just raise), the render runs in
a short-lived child process by default (:func:`render_deviation_map`); when it fails, the
caller gets ``None`` and a reason, and the report falls back to the 2-D matplotlib map.
"""

from __future__ import annotations

import io
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "vertical_deviation_mm",
    "render_deviation_png",
    "render_deviation_map",
    "top_face_of_triangle",
    "render_face_values_png",
    "render_face_values",
]


def vertical_deviation_mm(points_board_mm: np.ndarray, truth: Any) -> tuple[np.ndarray, np.ndarray]:
    """Signed vertical deviation of board-frame points from the CAD top surfaces.

    Returns
    -------
    points : ndarray (M, 3)
        The points where the deviation is well defined (on the plate, away from walls).
    deviation_mm : ndarray (M,)
        ``z - z_cad(x, y)``.
    """
    p = np.asarray(points_board_mm, dtype=np.float64).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    z, clean = truth.top_z_at(p[:, 0], p[:, 1])
    keep = clean & np.isfinite(z)
    return p[keep], p[keep, 2] - z[keep]


def render_deviation_png(
    points_board_mm: np.ndarray,
    deviation_mm: np.ndarray,
    vertices_mm: np.ndarray,
    triangles: np.ndarray,
    *,
    window_size: tuple[int, int] = (1000, 760),
    clim_mm: float | None = None,
) -> bytes:
    """Render in this process and return PNG bytes (needs a working off-screen VTK)."""
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import pyvista as pv

    pts = np.asarray(points_board_mm, dtype=np.float64)
    dev = np.asarray(deviation_mm, dtype=np.float64)
    tris = np.asarray(triangles, dtype=np.int64)
    faces = np.hstack([np.full((len(tris), 1), 3, dtype=np.int64), tris]).ravel()
    board = pv.PolyData(np.asarray(vertices_mm, dtype=np.float64), faces)
    lim = float(clim_mm) if clim_mm else float(np.nanpercentile(np.abs(dev), 99) if len(dev) else 1.0) or 1.0
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    try:
        plotter.set_background("white")
        plotter.add_mesh(board, color="#bbbbbb", opacity=0.35, smooth_shading=False)
        cloud = pv.PolyData(pts + np.array([0.0, 0.0, 0.05]))
        cloud["deviation [mm]"] = dev
        plotter.add_mesh(
            cloud,
            scalars="deviation [mm]",
            cmap="RdBu_r",
            clim=[-lim, lim],
            point_size=2.0,
            render_points_as_spheres=False,
            scalar_bar_args={
                "title": "deviation [mm]",
                "color": "black",
                "vertical": True,
                "position_x": 0.87,
                "position_y": 0.1,
                "height": 0.8,
                "width": 0.06,
            },
        )
        _oblique_view(plotter, board.points, back=0.45, height=1.2, zoom=1.15)
        img = plotter.screenshot(None, return_img=True)
    finally:
        plotter.close()
    return _png(img)


def _oblique_view(plotter: Any, points: np.ndarray, *, back: float, height: float, zoom: float) -> None:
    """Look at the board from the front left, above it: the camera ``back`` spans to the left,
    0.9 spans in front and ``height`` spans up (span = the points' x extent), aimed at its centre."""
    cx, cy = float(np.mean(points[:, 0])), float(np.mean(points[:, 1]))
    span = float(np.ptp(points[:, 0]))
    plotter.camera_position = [(cx - back * span, cy - 0.9 * span, height * span), (cx, cy, 5.0), (0.0, 0.0, 1.0)]
    plotter.reset_camera()
    plotter.camera.zoom(zoom)


def _png(img: np.ndarray) -> bytes:
    """A screenshot (H, W, 3|4) uint8 as PNG bytes."""
    import matplotlib.image as mpimg

    buf = io.BytesIO()
    mpimg.imsave(buf, np.ascontiguousarray(img), format="png")
    return buf.getvalue()


def render_deviation_map(
    points_board_mm: np.ndarray,
    deviation_mm: np.ndarray,
    truth: Any,
    *,
    max_points: int = 250_000,
    window_size: tuple[int, int] = (1000, 760),
    timeout_s: float = 120.0,
    in_process: bool = False,
) -> tuple[bytes | None, str]:
    """Render the deviation map off-screen; returns ``(png_bytes or None, renderer/reason)``.

    Parameters
    ----------
    points_board_mm : ndarray (N, 3)
    deviation_mm : ndarray (N,)
    truth : BoardTruth
    max_points : int
        Points drawn (a seeded random subset beyond that).
    in_process : bool
        Render here instead of in a child process (faster; a broken GL stack may abort).
    """
    p = np.asarray(points_board_mm, dtype=np.float64)
    d = np.asarray(deviation_mm, dtype=np.float64)
    if len(p) > max_points:
        idx = np.random.default_rng(0).choice(len(p), max_points, replace=False)
        p, d = p[idx], d[idx]
    if in_process:
        try:
            return render_deviation_png(p, d, truth.vertices_mm, truth.triangles, window_size=window_size), "pyvista"
        except Exception as exc:  # noqa: BLE001 - any GL failure falls back to the 2-D map
            return None, f"pyvista failed: {exc}"
    with tempfile.TemporaryDirectory(prefix="plenometry-render-") as tmp:
        src = Path(tmp) / "in.npz"
        dst = Path(tmp) / "out.png"
        np.savez(
            src,
            points=p,
            deviation=d,
            vertices=truth.vertices_mm,
            triangles=truth.triangles,
            window=np.asarray(window_size),
        )
        env = dict(os.environ)
        if not env.get("DISPLAY"):
            env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "reports.render", str(src), str(dst)],
                capture_output=True,
                text=True,
                timeout=timeout_s,
                env=env,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return None, f"pyvista render did not finish: {exc}"
        if proc.returncode != 0 or not dst.is_file():
            tail = (proc.stderr or "").strip().splitlines()[-1:] or [f"exit code {proc.returncode}"]
            return None, f"pyvista render failed: {tail[0]}"
        return dst.read_bytes(), "pyvista (off-screen, child process)"


def top_face_of_triangle(truth: Any) -> np.ndarray:
    """For each triangle of the CAD mesh, the row of ``truth.faces`` whose top it lies on (-1: none).

    A triangle is on a face's top when it faces up (+z normal), lies at the face's ``z_mm`` and its
    centroid is inside the face's footprint.
    """
    v = np.asarray(truth.vertices_mm, dtype=np.float64)
    t = np.asarray(truth.triangles, dtype=np.int64)
    p = v[t]  # (T, 3, 3)
    centre = p.mean(axis=1)
    normal_z = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 2]
    flat_up = (normal_z > 0) & (np.ptp(p[:, :, 2], axis=1) < 1e-9)
    out = np.full(len(t), -1, dtype=np.int64)
    for k, f in enumerate(truth.faces.itertuples(index=False)):
        on = (
            flat_up
            & (np.abs(centre[:, 2] - f.z_mm) < 1e-6)
            & (centre[:, 0] > f.x_min_mm)
            & (centre[:, 0] < f.x_max_mm)
            & (centre[:, 1] > f.y_min_mm)
            & (centre[:, 1] < f.y_max_mm)
        )
        out[on] = k
    return out


def render_face_values_png(
    vertices_mm: np.ndarray,
    triangles: np.ndarray,
    triangle_face: np.ndarray,
    values: np.ndarray,
    titles: list[str],
    *,
    label: str = "E_n",
    flag_abs_above: float | None = 1.0,
    outlines_mm: np.ndarray | None = None,
    window_size: tuple[int, int] = (1100, 480),
) -> bytes:
    """The CAD board with each top face coloured by a per-face value, one view per row of ``values``.

    ``triangle_face[t]`` is the face (column of ``values``, shape (P, F)) of triangle ``t`` or -1
    (drawn grey). One symmetric diverging scale (``RdBu_r``, ±max|value|) for every view; faces with
    |value| > ``flag_abs_above`` get a black outline (``outlines_mm[f]``: the face's x_min, x_max,
    y_min, y_max, z). Needs a working off-screen VTK.
    """
    if not os.environ.get("DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import matplotlib

    matplotlib.use("Agg", force=True)
    import pyvista as pv

    vals = np.atleast_2d(np.asarray(values, dtype=np.float64))
    tri_face = np.asarray(triangle_face, dtype=np.int64)
    tris = np.asarray(triangles, dtype=np.int64)
    cells = np.hstack([np.full((len(tris), 1), 3, dtype=np.int64), tris]).ravel()
    finite = vals[np.isfinite(vals)]
    lim = float(np.max(np.abs(finite))) if finite.size else 1.0
    lim = lim if lim > 0 else 1.0
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size), shape=(1, len(vals)), border=False)
    try:
        for k, row in enumerate(vals):
            plotter.subplot(0, k)
            plotter.set_background("white")
            board = pv.PolyData(np.asarray(vertices_mm, dtype=np.float64), cells)
            board.cell_data[label] = np.where(tri_face >= 0, row[np.clip(tri_face, 0, None)], np.nan)
            plotter.add_mesh(
                board,
                scalars=label,
                cmap="RdBu_r",
                clim=[-lim, lim],
                nan_color="#cccccc",
                show_scalar_bar=k == len(vals) - 1,
                scalar_bar_args={
                    "title": label,
                    "color": "black",
                    "vertical": True,
                    "position_x": 0.9,
                    "position_y": 0.12,
                    "height": 0.7,
                    "width": 0.05,
                },
            )
            if flag_abs_above is not None and outlines_mm is not None:
                for f in np.flatnonzero(np.abs(row) > flag_abs_above):
                    x0, x1, y0, y1, z = outlines_mm[f]
                    ring = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z], [x0, y0, z]]) + [0, 0, 0.2]
                    plotter.add_mesh(pv.lines_from_points(ring), color="black", line_width=2)
            plotter.add_text(titles[k], font_size=10, color="black", position="upper_left")
            _oblique_view(plotter, board.points, back=0.3, height=1.3, zoom=1.1)
        img = plotter.screenshot(None, return_img=True)
    finally:
        plotter.close()
    return _png(img)


def render_face_values(
    truth: Any,
    panels: list[tuple[str, Any]],
    *,
    value: str = "En",
    timeout_s: float = 120.0,
    in_process: bool = False,
) -> tuple[bytes | None, str]:
    """Render the CAD board with its faces coloured by ``value``, one view per panel; ``(png or None, how)``.

    Parameters
    ----------
    truth : BoardTruth
    panels : list of (title, DataFrame)
        Each frame has ``face`` and ``value`` columns (e.g. :func:`reports.sections.uncertainty.en_panels`).
    value : str
        The column to colour by (``En``: |E_n| > 1 outlined).
    timeout_s : float
        Limit of the child process's render.
    in_process : bool
        Render here instead of in a child process (a broken GL stack may abort).
    """
    order = {f: k for k, f in enumerate(truth.faces["face"])}
    vals = np.full((len(panels), len(order)), np.nan)
    for k, (_, df) in enumerate(panels):
        for f, x in zip(df["face"], df[value]):
            if f in order:
                vals[k, order[f]] = float(x)
    cols = ["x_min_mm", "x_max_mm", "y_min_mm", "y_max_mm", "z_mm"]
    args = {
        "vertices": truth.vertices_mm,
        "triangles": truth.triangles,
        "tri_face": top_face_of_triangle(truth),
        "values": vals,
        "titles": np.array([t for t, _ in panels]),
        "outlines": truth.faces[cols].to_numpy(float),
        "label": np.array("E_n" if value == "En" else value),
        "flag": np.array(1.0 if value == "En" else np.nan),
    }
    if in_process:
        try:
            return _face_png(args), "pyvista"
        except Exception as exc:  # noqa: BLE001 - any GL failure: no 3-D view, the heat map stays
            return None, f"pyvista failed: {exc}"
    return _in_child(["faces"], args, timeout_s)


def _face_png(a: Any) -> bytes:
    flag = float(a["flag"])
    return render_face_values_png(
        a["vertices"],
        a["triangles"],
        a["tri_face"],
        a["values"],
        [str(t) for t in a["titles"]],
        label=str(a["label"]),
        flag_abs_above=flag if np.isfinite(flag) else None,
        outlines_mm=a["outlines"],
    )


def _in_child(mode: list[str], arrays: dict, timeout_s: float) -> tuple[bytes | None, str]:
    """Run ``python -m reports.render MODE in.npz out.png`` with ``arrays``; ``(png or None, how)``."""
    with tempfile.TemporaryDirectory(prefix="plenometry-render-") as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.png"
        np.savez(src, **arrays)
        env = dict(os.environ)
        if not env.get("DISPLAY"):
            env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
        try:
            proc = subprocess.run(
                [sys.executable, "-m", "reports.render", *mode, str(src), str(dst)],
                capture_output=True,
                text=True,
                timeout=timeout_s,
                env=env,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return None, f"pyvista render did not finish: {exc}"
        if proc.returncode != 0 or not dst.is_file():
            tail = (proc.stderr or "").strip().splitlines()[-1:] or [f"exit code {proc.returncode}"]
            return None, f"pyvista render failed: {tail[0]}"
        return dst.read_bytes(), "pyvista (off-screen, child process)"


def _main(argv: list[str]) -> int:  # pragma: no cover - exercised through render_deviation_map
    if argv[0] == "faces":
        _, src, dst = argv
        Path(dst).write_bytes(_face_png(np.load(src)))
        return 0
    src, dst = argv
    data = np.load(src)
    png = render_deviation_png(
        data["points"],
        data["deviation"],
        data["vertices"],
        data["triangles"],
        window_size=tuple(int(v) for v in data["window"]),
    )
    Path(dst).write_bytes(png)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main(sys.argv[1:]))
