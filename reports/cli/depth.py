"""``plenometry depth``: virtual depth from raw micro-image files (seed 001 §2.2)."""

from __future__ import annotations

from pathlib import Path

import typer


def depth_cmd(
    raws: list[Path] = typer.Argument(..., help="Raw images (8/16-bit, mono or RGB, PNG or TIFF)."),
    calibration: Path = typer.Option(..., "--calibration", help="The camera's RayCalibData XML (micro-image grid)."),
    out: Path = typer.Option(..., "--out", help="Output directory."),
    camera: Path | None = typer.Option(
        None, "--camera", help="Camera TOML (\\[camera] table): also write a metric cloud <stem>.pcd."
    ),
    cost: str = typer.Option("ncc", "--cost", help="Matching cost: ncc, sad, ssd or census."),
    window_px: float = typer.Option(4.0, "--window-px", help="Matching patch radius, px."),
    v_min: float = typer.Option(2.0, "--v-min", help="Smallest virtual depth searched."),
    v_max: float = typer.Option(20.0, "--v-max", help="Largest virtual depth searched."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace existing output files."),
) -> None:
    """Estimate virtual depth from raw images: *_vdepth.tiff, *_totalfocus.png, *_lenses.csv (and *.pcd)."""
    from plenoptic import DepthSettings
    from reports.workflows import depth_from_raw

    for raw in raws:  # before the output folder is made
        if not Path(raw).is_file():
            raise ValueError(f"RAWS: {raw} is not a file")
    settings = DepthSettings(cost=cost, window_radius_px=window_px, virtual_depth_range=(v_min, v_max))
    for r in depth_from_raw(list(raws), calibration, out, camera=camera, settings=settings, overwrite=overwrite):
        c = r.counts
        holes = ", ".join(f"{k} {v}" for k, v in c.items() if k != "ok" and v)
        extra = f", {r.n_points} points" if camera is not None else ""
        typer.echo(
            f"{r.raw.name}: {c.get('ok', 0)} lenses measured ({holes or 'no holes'}){extra} -> {r.files[0].parent}"
        )


COMMANDS = {"depth": depth_cmd}
