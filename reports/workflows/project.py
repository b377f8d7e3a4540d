"""``plenometry project`` as a function: virtual-depth maps in, organised metric PCDs out.

Each map is read (:func:`plenoptic.images.read_depth_map`), checked against the camera
(:func:`plenoptic.images.check_depth_map`: size, virtual-depth range) and projected through the
calibrated :class:`plenoptic.ProjectionModel` (:func:`plenoptic.images.cloud_from_depth_map`);
the cloud is written as an organised PCD (``WIDTH`` × ``HEIGHT`` = the strided map, NaN where a
pixel gives no point), atomically, never over an input. A map that cannot be read or does not
fit the camera is reported and skipped; the rest are processed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["ProjectionOutput", "project_maps", "expand_map_inputs"]


@dataclass(frozen=True)
class ProjectionOutput:
    """One row per input map: ``map, status, pcd, width, height, ok, no_depth, below_v_min,
    behind_lens, not_converged, outside_sensor, message``."""

    table: pd.DataFrame

    @property
    def n_ok(self) -> int:
        return int((self.table["status"] == "ok").sum())

    @property
    def n_skipped(self) -> int:
        return int((self.table["status"] != "ok").sum())


def expand_map_inputs(items: Sequence[str | Path]) -> list[Path]:
    """Files, directories (their depth maps) and glob patterns → unique map paths.

    Parameters
    ----------
    items : sequence of str or path

    Returns
    -------
    list of Path
        In the given order (directories and globs sorted), duplicates removed.
    """
    import glob

    from plenoptic import DEPTH_MAP_SUFFIXES

    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            out += sorted(q for q in p.iterdir() if q.suffix.lower() in DEPTH_MAP_SUFFIXES and q.is_file())
        elif any(ch in str(item) for ch in "*?["):
            out += [Path(q) for q in sorted(glob.glob(str(item)))]
        else:
            out.append(p)
    seen, unique = set(), []
    for p in out:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            unique.append(p)
    return unique


def _write_pcd(target: Path, pts: np.ndarray, dtype: str, w: int, h: int, overwrite: bool) -> None:
    """The organised PCD, atomically, the points converted a slice at a time: a 12 MP cloud
    converted whole needs two more map-sized buffers, and fresh memory cost more than the
    conversion on the shared build machine (1.5 s vs 0.2 s for 144 MB)."""
    from _plenometry import atomic_output, pcd_header

    step = 1 << 18
    with atomic_output(target, overwrite=overwrite) as tmp, open(tmp, "wb") as fh:
        fh.write(pcd_header(len(pts), dtype=dtype, width=w, height=h))
        buf = np.empty((min(step, len(pts)), 3), dtype="<" + dtype)
        for i in range(0, len(pts), step):
            part = buf[: min(step, len(pts) - i)]
            np.copyto(part, pts[i : i + step], casting="same_kind")
            fh.write(part.data)


def project_maps(
    maps: Sequence[str | Path],
    camera: Any,
    out_dir: str | Path,
    *,
    pixel_stride: int = 1,
    depth_scale: float | None = None,
    depth_offset: float | None = None,
    pcd_dtype: str = "f4",
    overwrite: bool = False,
    on_skipped: Callable[[str, str, str], None] | None = None,
) -> ProjectionOutput:
    """Project each virtual-depth map to ``out_dir/<stem>.pcd``.

    Parameters
    ----------
    maps : sequence of path (files, directories, globs)
    camera : ProjectionModel
    out_dir : path
        Created if missing; must not be a file or an input.
    pixel_stride : int, default 1
    depth_scale, depth_offset : float, optional
        Integer map decoding (else the sidecar).
    pcd_dtype : {"f4", "f8"}, default "f4"
        The PCD's coordinate type; ``f8`` keeps the points of ``to_metric`` bit for bit.
    overwrite : bool, default False
    on_skipped : callable(input, stage, message), optional

    Returns
    -------
    ProjectionOutput

    Raises
    ------
    ValueError
        ``out_dir`` is a file or an input; no map could be projected.
    """
    from plenoptic import ImageReadError, check_depth_map, cloud_from_depth_map, read_depth_map

    if pcd_dtype not in ("f4", "f8"):
        raise ValueError(f"pcd_dtype: expected 'f4' or 'f8', got {pcd_dtype!r}")
    paths = expand_map_inputs(maps)
    if not paths:
        raise ValueError("MAP: no depth-map files given")
    out_dir = Path(out_dir)
    if any(out_dir.resolve() == p.resolve() for p in paths):
        raise ValueError(f"--out: {out_dir} is one of the inputs; refusing to write over an input")
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out: {out_dir} exists and is not a directory")
    names = [p.stem for p in paths]
    if len(set(names)) != len(names):
        raise ValueError("MAP: two inputs share a file name stem; their PCDs would collide in --out")
    depth_kw = {} if depth_scale is None else {"scale": depth_scale, "offset": depth_offset}
    rows = []
    for path in paths:
        row = {"map": str(path), "status": "ok", "pcd": "", "message": ""}
        try:
            dm = read_depth_map(path, **depth_kw)
            chk = check_depth_map(dm, camera)
        except (ImageReadError, OSError) as exc:
            row.update(status="skipped", message=str(exc))
            rows.append(row)
            if on_skipped is not None:
                on_skipped(str(path), "read", str(exc))
            continue
        v, step = dm.virtual_depth, int(chk.step_px)
        if step > 1:  # a map of every step-th sensor pixel: on the sensor grid, projected at that stride
            cw, ch = camera.sensor_size_px
            full = np.full((int(ch), int(cw)), np.nan, dtype=np.float32)
            full[::step, ::step] = v
            v = full
        cloud = cloud_from_depth_map(camera, v, pixel_stride=step * int(pixel_stride))
        row["map_step_px"] = step
        h, w = cloud.status.shape
        target = out_dir / f"{path.stem}.pcd"
        out_dir.mkdir(parents=True, exist_ok=True)
        _write_pcd(target, cloud.points_mm.reshape(-1, 3), pcd_dtype, w, h, overwrite)
        row.update(pcd=str(target), width=w, height=h, **cloud.counts)
        rows.append(row)
    table = pd.DataFrame(rows)
    if not (table["status"] == "ok").any():
        raise ValueError("project: no map could be projected (see the messages above)")
    return ProjectionOutput(table=table)
