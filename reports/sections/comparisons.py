"""Comparisons (forest plots per pair of runs, the significant findings in one sentence, tables
folded) and the acceptance figures (a bar chart against the MPE, the verdict per figure)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from reports.content import ReportContent, ReportFigure, ReportTable, RunTables

__all__ = ["own_design", "pair_finding", "comparisons", "acceptance_section"]

_PAIR_COLUMNS = ["item", "diff_mm", "ci_low_mm", "ci_high_mm", "p_holm", "hedges_g", "significant"]


def own_design(pairwise: pd.DataFrame) -> pd.DataFrame:
    """Face rows of each pair in its own design: paired where the pair has paired rows, else independent."""
    faces = pairwise[pairwise["scope"].astype(str) == "face"] if "scope" in pairwise else pairwise
    keep = []
    for _, g in faces.groupby(["group_a", "group_b"], sort=False):
        design = "paired" if (g["design"] == "paired").any() else "independent"
        keep.append(g[g["design"] == design])
    return pd.concat(keep, ignore_index=True) if keep else faces.iloc[0:0]


def _short(label: str) -> str:
    return str(label).split(" · ", 1)[-1] if " · " in str(label) else str(label)


def pair_finding(t: pd.DataFrame, a: str, b: str) -> str:
    """One sentence: how many faces differ after Holm, and the size and sign of the differences."""
    n, sig = len(t), t["significant"].astype(bool)
    head = f"{_short(b)} − {_short(a)}"
    if not sig.any():
        mdd = float(t["mdd_mm"].median()) if "mdd_mm" in t and len(t) else float("nan")
        return (
            f"{head}: no face differs significantly after Holm (a difference of {mdd:.2f} mm would have been "
            "detected with 80 % power)."
        )
    d = t.loc[sig, "diff_mm"].to_numpy(float)
    k = int(np.argmax(np.abs(d)))
    worst = t.loc[sig, "item"].iloc[k]
    sign = "higher" if np.median(d) > 0 else "lower"
    return (
        f"{head}: {int(sig.sum())} of {n} faces differ significantly after Holm, B {sign} by a median "
        f"{abs(float(np.median(d))):.2f} mm (largest {d[k]:+.2f} mm at {worst})."
    )


def comparisons(run: RunTables) -> list[ReportContent]:
    """One sentence per pair of runs, the forest plots as small multiples, the table folded
    (from ``tables/comparison_pairwise``)."""
    from reports.charts import forest_figure

    pw = run.table("comparison_pairwise")
    if pw is None or not len(pw):
        return []
    t_all = own_design(pw)
    alpha = float(run.manifest.get("report", {}).get("comparison_alpha", 0.05))
    pairs = list(t_all.groupby(["group_a", "group_b"], sort=False))
    findings = [pair_finding(t, a, b) for (a, b), t in pairs]
    n_sig = sum(bool(t["significant"].any()) for _, t in pairs)
    panels = [(f"{_short(b)} − {_short(a)}", t) for (a, b), t in pairs]
    table = t_all.assign(pair=[f"{_short(b)} − {_short(a)}" for a, b in zip(t_all["group_a"], t_all["group_b"])])
    intro = ReportContent(
        slot="comparisons",
        text="Runs (distance × method) are compared face by face on the per-acquisition error (the "
        "acquisition is the unit of replication): the difference B − A with a bootstrap confidence "
        "interval, Welch's or (same acquisitions, two methods) the paired t-test, Holm-corrected over "
        "the faces of each pair. Each pair differs in one factor only. Significance is the corrected "
        "test's: with few acquisitions a bootstrap interval can clear zero while the test does not.",
        finding=f"{n_sig} of {len(pairs)} pairs of runs have faces that differ significantly.",
        order=0,
    )
    sentences = [ReportContent(slot="comparisons", finding=f, order=10 + k) for k, f in enumerate(findings)]
    plots = ReportContent(
        slot="comparisons",
        title="Per-face differences",
        figures=[
            ReportFigure(
                lambda: forest_figure(panels, alpha=alpha),
                title="Forest plots, one panel per pair",
                caption="Each line is a face (r0c0 at the top, board order); dot: difference of the mean "
                "error, line: its bootstrap CI; orange: significant after Holm.",
                name="comparison_forest",
            )
        ],
        tables=[
            ReportTable(
                table,
                columns=["pair", *[c for c in _PAIR_COLUMNS if c in table.columns]],
                labels={"item": "face", "diff_mm": "B − A [mm]", "p_holm": "p (Holm)"},
                title="Every face of every pair",
                csv="tables/comparison_pairwise.csv",
            )
        ],
        order=100,
    )
    return [intro, *sentences, plots]


def _u_series(run: RunTables, groups: list[str]) -> pd.Series | None:
    from reports.sections.first_screen import u_by_group

    u = u_by_group(run, groups)
    return pd.Series(u) if u else None


def acceptance_section(run: RunTables, acc: Any = None) -> list[ReportContent]:
    """The acceptance figures as bars against the MPE; the per-group summary folded."""
    from reports.charts import acceptance_figure
    from reports.sections.first_screen import U_FIGURES, acceptance

    acc = acc if acc is not None else acceptance(run)
    if acc is None or not len(acc.summary):
        return []
    s = acc.summary
    u = _u_series(run, list(acc.summary["group"]))
    mpe = ", ".join(f"{k.replace('_', ' ')} {v:g} mm" for k, v in acc.mpe_mm.items()) or "none given"
    return [
        ReportContent(
            slot="acceptance",
            text="After VDI/VDE 2634 Part 2: flatness per face, probing form and size per face, step height "
            "for every face pair; each item is judged by its worst acquisition. MPE: " + mpe + ".",
            figures=[
                ReportFigure(
                    lambda: acceptance_figure(s, uncertainty_mm=u, uncertainty_figures=U_FIGURES),
                    title="Worst value per acceptance figure",
                    caption="Bars: worst |value| per figure and run; orange line: the MPE"
                    + (
                        "; error bars: U (k = 2) of a face height, on the figures it is the uncertainty of "
                        f"({', '.join(f.replace('_', ' ') for f in U_FIGURES)})."
                        if u is not None
                        else "."
                    ),
                    name="acceptance",
                )
            ],
            tables=[
                ReportTable(
                    s,
                    columns=["group", "figure", "n_items", "worst_mm", "worst_item", "mpe_mm", "n_fail", "verdict"],
                    labels={"group": "run", "n_items": "items", "n_fail": "failed"},
                    title="Per run and figure",
                    fold=True,
                )
            ],
            order=0,
        )
    ]
