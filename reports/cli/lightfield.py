"""``plenometry refocus-stack`` and ``focus-experiment``: standard-plenoptic refocusing checked on images.

Seed 000 §4.2: eq. 14–15 over a list of ``a``, eq. 38–41 in each region of interest, beside the
ray model's distances (:mod:`plenoptic.refocus`). The work is
:func:`reports.workflows.refocus_stack.run_refocus_stack`; this module parses and prints.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import typer

__all__ = ["COMMANDS", "focus_experiment_cmd", "refocus_stack_cmd"]


def refocus_stack_cmd(
    raw_or_npy: Path = typer.Argument(
        ..., help="Raw image (PNG/TIFF, or a 2-D .npy) or a decoded light field .npy of shape (T, S, M, M)."
    ),
    camera: str = typer.Option(
        ...,
        "--camera",
        help="Preset name (see `plenometry refocus --list-presets`) or a TOML file with an [spc] table.",
    ),
    a: str = typer.Option(
        ..., "--a", help="Refocusing parameters: numbers, fractions (2/9) and START:STOP:STEP ranges, e.g. 0:16/9:1/9."
    ),
    roi: list[str] = typer.Option(
        [],
        "--roi",
        help="Region of interest x0,y0,x1,y1 in micro lenses (one refocused pixel per lens at integer a); repeatable.",
    ),
    out: Path = typer.Option(
        ..., "--out", help="Output directory (refocused TIFFs, sharpness.csv, sharpness_vs_a.png/svg)."
    ),
    white: Path | None = typer.Option(
        None,
        "--white",
        help="White image for a raw input: micro-image centres are detected in it (default: the ray model's).",
    ),
    micro_image_px: int | None = typer.Option(
        None, "--micro-image-px", help="M, pixels per decoded micro image (raw input; default the camera's)."
    ),
    upsample: int | None = typer.Option(
        None, "--upsample", help="Output pixels per micro lens (default: lcm of the a denominators, the seed's choice)."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the files of a non-empty --out."),
) -> None:
    """Refocus a standard-plenoptic light field over a list of a and measure sharpness per RoI (seed 000 eq. 14-15, 38-41)."""
    from plenoptic import parse_roi
    from reports.cli.common import check_int_range
    from reports.cli.optics import parse_list
    from reports.workflows import run_refocus_stack

    check_int_range(micro_image_px, "--micro-image-px", 3, 1000)  # a micro image needs a centre and a ring
    check_int_range(upsample, "--upsample", 1, 64)
    a_values = [Fraction(v).limit_denominator(1000) for v in parse_list(a, "--a")]
    rois = [parse_roi(r) for r in roi]
    res = run_refocus_stack(
        raw_or_npy,
        camera,
        a_values,
        rois,
        out,
        white_path=white,
        micro_image_px=micro_image_px,
        upsample=upsample,
        overwrite=overwrite,
    )
    t = res["table"]
    typer.echo(
        f"light field {'x'.join(map(str, res['light_field_shape']))}, {len(t)} slices, upsampling {res['upsample']}"
    )
    for k in range(len(rois)):
        best = t.loc[t[f"sharpness_{k + 1}"].idxmax()]
        typer.echo(
            f"RoI {k + 1} {rois[k]}: sharpest at a = {best['a_fraction']} (model distance {best['distance_mm']:.1f} mm from the MLA)"
        )
    typer.echo(str(Path(out) / "sharpness.csv"))


def focus_experiment_cmd(
    setting: list[str] = typer.Option(
        ["table3a", "table3b"],
        "--setting",
        help="table3a (f197, inf, M 9), table3b (f197, 4 m, M 11), f193-inf; repeatable.",
    ),
    renderer: str = typer.Option(
        "synthetic", "--renderer", help="synthetic (exact light field) or tracer (plenoptic.raw ray-traced raws)."
    ),
    out: Path = typer.Option(..., "--out", help="Output directory (CSV tables, figures, focus_experiment.html)."),
    rays_per_pixel: int = typer.Option(8, "--rays-per-pixel", help="Rays per pixel for --renderer tracer."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the files of a non-empty --out."),
) -> None:
    """Seed 000's experiment in software: objects at the predicted d_a are sharpest at slice a (tables, figures, HTML)."""
    from reports.cli.common import check_int_range
    from reports.workflows import run_focus_experiment

    check_int_range(rays_per_pixel, "--rays-per-pixel", 1, 4096)
    res = run_focus_experiment(list(setting), renderer, out, overwrite=overwrite, rays_per_pixel=rays_per_pixel)
    for key, t in res["tables"].items():
        on = t[~t["between"]]
        typer.echo(
            f"{key}: {int((on['a_error'].abs() < 1e-9).sum())}/{len(on)} objects sharpest at their slice; "
            f"peak half-width / predicted-DoF width {t['width_ratio'].min():.2f}-{t['width_ratio'].max():.2f}"
        )
    typer.echo(str(res["html"]))


#: The commands of this group, in the order ``plenometry --help`` lists them.
COMMANDS = {"refocus-stack": refocus_stack_cmd, "focus-experiment": focus_experiment_cmd}
