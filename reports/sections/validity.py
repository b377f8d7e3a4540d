"""[validity] report content: fitted versus predicted, algorithm 1 beside its variants, repeated measures.

A builder of the report API (REPORT_API, issue 18): ``build(run) -> list[ReportContent]`` from the
run's tables (``tables/validity_*`` written by the demo, ``summary``); ``[]`` when they are absent.
Registered in :data:`reports.sections.BUILDERS`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["build"]


#: The methods of the algorithm-1 table: as the thesis did it (one pick per run), picked anew per
#: acquisition, through face means, and algorithm 2.
_ALGORITHM_ONE = ("three_point", "three_point_each", "three_face_means", "height_lsq")


def _algorithm_one(summary: Any):
    """The thesis' algorithm 1 (three single plate points) beside its face-mean variant and algorithm 2."""
    if summary is None or "method" not in summary:
        return None
    keep = summary[summary["method"].isin(list(_ALGORITHM_ONE))]
    if keep["method"].nunique() < 2:
        return None
    cols = [
        c
        for c in ("distance_mm", "method", "mean_abs_relative_error_mm", "std_mm", "range_mm", "thesis_error_mm")
        if c in keep
    ]
    return keep[cols].sort_values(["distance_mm", "method"]).reset_index(drop=True)


def _gap_sentence(t: Any) -> str:
    """One sentence on the algorithm gap, computed from the table."""
    col = "mean_abs_relative_error_mm"
    if col not in t:
        return ""
    parts, ranges = [], []
    for d, g in t.groupby("distance_mm"):
        v = dict(zip(g["method"], g[col]))
        if "three_point" in v and "height_lsq" in v:
            parts.append(f"{v['three_point'] - v['height_lsq']:+.2f} mm at {d:g} mm")
        r = dict(zip(g["method"], g["range_mm"])) if "range_mm" in g else {}
        if "three_point" in r and "three_point_each" in r:
            ranges.append(f"{r['three_point']:.2f} vs {r['three_point_each']:.2f} mm at {d:g} mm")
    text = ("Algorithm 1 minus algorithm 2 (mean |relative error|): " + ", ".join(parts) + ".") if parts else ""
    if ranges:
        text += (
            " Range of the face means with one pick per run (the thesis' way) vs a pick per acquisition: "
            + ", ".join(ranges)
            + " (thesis: ≈ 0.5 mm)."
        )
    return text.strip()


def build(run: Any) -> list:
    """The [validity] content of a run (slot "distance"); empty when its tables are absent."""
    from reports.content import ReportContent, ReportTable

    out = []
    prov = run.table("validity_scene_provenance")
    cross = run.table("validity_cross_distance_fit")
    sens = run.table("validity_sensitivity")
    if prov is not None and cross is not None:
        fitted = prov[prov["kind"] == "fitted"]
        worst = cross.loc[cross["error_mm"].abs().idxmax()] if len(cross) else None
        tables = [
            ReportTable(
                fitted,
                title="Constants fitted to the thesis' figures",
                columns=["constant", "value", "fitted_to_or_reason"],
                csv="tables/validity_scene_provenance.csv",
            ),
            ReportTable(
                cross,
                title="Fit at one distance, predict the other (within-face std)",
                columns=[
                    "variant",
                    "fit_distance_mm",
                    "fitted_value",
                    "predict_distance_mm",
                    "predicted_std_mm",
                    "thesis_std_mm",
                    "error_mm",
                ],
                csv="tables/validity_cross_distance_fit.csv",
            ),
        ]
        if sens is not None:
            tables.append(
                ReportTable(
                    sens,
                    title="Sensitivity: % change of the std per % change of a constant",
                    columns=["constant", "distance_mm", "std_mm", "elasticity"],
                    csv="tables/validity_sensitivity.csv",
                )
            )
        out.append(
            ReportContent(
                slot="distance",
                title="Fitted versus predicted",
                order=60,
                text=(
                    f"{len(fitted)} constants of the simulated scene were tuned to the thesis' figures; agreement "
                    "with a figure a constant was fitted to is a restatement. The held-out test fits one "
                    "constant at one distance and predicts the other with eq. 2.8/2.10 and the floors."
                ),
                finding=(
                    f"Largest held-out miss: {worst['error_mm']:+.2f} mm ({worst['variant']}, fitted at "
                    f"{worst['fit_distance_mm']:g} mm)."
                    if worst is not None
                    else ""
                ),
                tables=tables,
            )
        )
    alg = _algorithm_one(run.summary)
    if alg is not None:
        out.append(
            ReportContent(
                slot="distance",
                title="The thesis' algorithm 1: three single points vs face means",
                order=61,
                text=(
                    "three_point picks its three plate points once, on the run's first acquisition, and takes every "
                    "acquisition's tilt from them, as the thesis did (§3.4); three_point_each picks anew in each. With "
                    "one pick per run the run's algorithm-1 error is a single draw of the pick: "
                    "reports.workflows.validity_runs.pick_spread measures its spread over pick seeds (see the README)."
                ),
                finding=_gap_sentence(alg),
                tables=[
                    ReportTable(
                        alg,
                        title="Algorithm 1 (three_point: one pick per run; three_point_each: a pick per acquisition), "
                        "its face-mean variant, algorithm 2",
                    )
                ],
            )
        )
    recal = _recalibrated(run)
    if recal is not None:
        out.append(recal)
    mixed = run.table("validity_mixed_model")
    if mixed is not None and len(mixed):
        out.append(
            ReportContent(
                slot="comparisons",
                title="Methods on the same acquisitions: mixed model",
                order=60,
                text="value ~ method + face + (1 | acquisition), REML; Holm across the methods of one set.",
                tables=[
                    ReportTable(
                        mixed,
                        columns=[
                            "runs",
                            "term",
                            "estimate_mm",
                            "ci_low_mm",
                            "ci_high_mm",
                            "p_holm",
                            "acquisition_sd_mm",
                        ],
                        csv="tables/validity_mixed_model.csv",
                    )
                ],
            )
        )
    return out


def _recalibrated(run: Any):
    """ISO 5725 across the demo's re-calibrated runs at one distance, or None without them."""
    from reports.content import ReportContent, ReportTable

    runs = run.table("validity_recalibrated_runs")
    rep = run.table("validity_reproducibility")
    if runs is None or not len(runs):
        return None
    tables = [
        ReportTable(
            runs, title="Re-calibrated runs and their recorded conditions", csv="tables/validity_recalibrated_runs.csv"
        )
    ]
    finding = ""
    if rep is not None and len(rep):
        tables.append(
            ReportTable(
                rep,
                title="ISO 5725-2 components per face across the re-calibrated runs",
                csv="tables/validity_reproducibility.csv",
            )
        )
        finding = (
            f"Median over faces: repeatability s_r {rep['repeatability_sd_mm'].median():.3f} mm, between runs s_L "
            f"{rep['between_run_sd_mm'].median():.3f} mm, reproducibility s_R {rep['reproducibility_sd_mm'].median():.3f} mm."
        )
    return ReportContent(
        slot="comparisons",
        title="Reproducibility across re-calibrated runs (ISO 5725)",
        order=61,
        text=(
            f"{len(runs)} runs at one distance, each a new set-up, a new calibration from new captures and another "
            "day (recorded per run); the main runs differ only in method and distance, fixed effects for which "
            "reproducibility is refused."
        ),
        finding=finding,
        tables=tables,
    )
