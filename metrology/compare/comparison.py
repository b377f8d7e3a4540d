"""Comparison of runs: which pairs, which design, and the assembly of :class:`ComparisonResult`.

:func:`compare_runs` validates its settings, picks the pairs (:data:`PAIR_SELECTIONS`), tests
each pair face by face under its designs (:data:`.stat_tests.DESIGNS`) and overall, and adds the
tables over all runs (:mod:`.across_runs`), the predicted precision (:mod:`.prediction`) and the
acceptance figures (:mod:`.acceptance`).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from .acceptance import acceptance_figures
from .across_runs import REPRODUCIBILITY_COLUMNS, omnibus_table, repeatability_table, reproducibility_table
from .measured_truth import apply_measured_truth
from .prediction import SigmaModel, SigmaPredictor, predicted_vs_measured
from .repeated import (
    friedman_table,
    mixed_model_table,
    partial_overlap_notes,
    repeated_limits_of_agreement,
    reproducibility_refusal,
    shared_acquisition_groups,
)
from .result import BLAND_ALTMAN_COLUMNS, OVERALL_QUANTITIES, SKIPPED_COLUMNS, TEST_COLUMNS, ComparisonResult
from .runs import CompareError, Run, check_same_board, load_runs
from .stat_tests import DESIGNS, bland_altman, holm_adjust, independent_tests, paired_tests, run_samples, sample_reason

__all__ = ["PAIR_SELECTIONS", "compare_runs"]

HOLM_FAMILIES = ("pair", "all")


def _is_paired(a: Run, b: Run, paired: bool | None) -> bool:
    same = set(a.acquisitions) == set(b.acquisitions)
    if paired is True and not same:
        raise CompareError(
            f"paired: runs {a.label!r} and {b.label!r} do not hold the same acquisitions (only in {a.label!r}: "
            f"{sorted(set(a.acquisitions) - set(b.acquisitions))[:5]}, only in {b.label!r}: "
            f"{sorted(set(b.acquisitions) - set(a.acquisitions))[:5]}); a paired comparison needs the same "
            "captures processed twice"
        )
    if paired is not None:
        return bool(paired)
    # auto: the same captures of one source, processed by two methods ("<DataFrame>" has no identity)
    return (
        same
        and a.source == b.source
        and a.source != "<DataFrame>"
        and a.method != b.method
        and a.distance_mm == b.distance_mm
    )


def _one_factor_pairs(runs: list[Run]) -> tuple[list[tuple[Run, Run]], str]:
    """Pairs differing in exactly one factor (input, distance or method)."""
    everything = list(itertools.combinations(runs, 2))

    def n_diff(a: Run, b: Run) -> int:
        fa, fb = dict(a.factors), dict(b.factors)
        return sum(fa.get(k, "") != fb.get(k, "") for k in set(fa) | set(fb))

    chosen = [(a, b) for a, b in everything if n_diff(a, b) == 1]
    return chosen, (
        f"{len(chosen)} of {len(everything)} pairs compared: those differing in one factor "
        "(input, distance or method); pass pairs='all' for every pair"
    )


def _all_pairs(runs: list[Run]) -> tuple[list[tuple[Run, Run]], str]:
    """Every pair of runs."""
    return list(itertools.combinations(runs, 2)), ""


def _auto_pairs(runs: list[Run]) -> tuple[list[tuple[Run, Run]], str]:
    """One-factor pairs when the runs vary in two or more factors, else every pair."""
    keys = {k for r in runs for k, _ in r.factors}
    varying = [k for k in keys if len({dict(r.factors).get(k, "") for r in runs}) > 1]
    return (_one_factor_pairs if len(varying) >= 2 else _all_pairs)(runs)


#: ``pairs=`` name -> the function choosing the pairs (and a note saying how).
PAIR_SELECTIONS = {"auto": _auto_pairs, "all": _all_pairs, "one_factor": _one_factor_pairs}


def _named_pairs(runs: list[Run], pairs: Sequence) -> tuple[list[tuple[Run, Run]], str]:
    """The pairs given as (label_a, label_b) items."""
    by_label = {r.label: r for r in runs}
    chosen = []
    for item in pairs:
        try:
            la, lb = item
        except (TypeError, ValueError):
            raise CompareError(f"pairs: expected (label_a, label_b) items, got {item!r}") from None
        unknown = [x for x in (la, lb) if x not in by_label]
        if unknown or la == lb:
            raise CompareError(f"pairs: {item!r} must name two different runs among {list(by_label)}")
        chosen.append((by_label[la], by_label[lb]))
    if not chosen:
        raise CompareError("pairs: expected at least one pair of run labels, got none")
    n_all = len(runs) * (len(runs) - 1) // 2
    return chosen, f"{len(chosen)} of {n_all} pairs compared, as requested"


def _select_pairs(runs: list[Run], pairs: Any) -> tuple[list[tuple[Run, Run]], str]:
    """The pairs of runs to test and a note saying how they were chosen."""
    if isinstance(pairs, str):
        if pairs not in PAIR_SELECTIONS:
            raise CompareError(f"pairs: expected 'auto', 'all', 'one_factor' or a list of label pairs, got {pairs!r}")
        return PAIR_SELECTIONS[pairs](runs)
    return _named_pairs(runs, pairs)


def _holm(t: pd.DataFrame, alpha: float, by: Sequence[str] = ("design",)) -> pd.DataFrame:
    """Holm across the rows of each family (``by``), flags, and the minimum detectable difference.

    ``mdd_mm`` is the difference the t-test detects with 80 % power at the strictest Holm step
    (level alpha/m for a family of m): ``(t_{1-alpha/2m, df} + t_{0.8, df}) * se_mm``.
    """
    t = t.copy()
    for _, idx in t.groupby(list(by) if len(by) > 1 else by[0], sort=False).groups.items():
        m = len(idx)
        t.loc[idx, "p_holm"] = holm_adjust(t.loc[idx, "p_value"].to_numpy(np.float64))
        t.loc[idx, "rank_p_holm"] = holm_adjust(t.loc[idx, "rank_p_value"].to_numpy(np.float64))
        df = t.loc[idx, "df"].to_numpy(np.float64)
        q = stats.t.ppf(1.0 - alpha / (2.0 * m), df) + stats.t.ppf(0.8, df)
        t.loc[idx, "mdd_mm"] = q * t.loc[idx, "se_mm"].to_numpy(np.float64)
    t["significant"] = t["p_holm"] < alpha
    t["significant_rank"] = t["rank_p_holm"] < alpha
    return t


def _table(
    rows: list[dict], pair: tuple[Run, Run], scope: str, alias: dict, alpha: float, n_faces: dict | None = None
) -> pd.DataFrame:
    """Finish test rows of one pair: labels, Holm per design, flags, fixed column order."""
    if not rows:
        return pd.DataFrame(columns=list(TEST_COLUMNS))
    t = pd.DataFrame(rows)
    t["group_a"], t["group_b"], t["scope"] = pair[0].label, pair[1].label, scope
    t["alias"] = [alias.get(k, "") for k in t["item"]]
    t["n_faces"] = [n_faces[k] if n_faces else 1 for k in t["item"]]
    t = _holm(t, alpha)
    for c in ("n_a", "n_b", "n_faces"):
        t[c] = t[c].astype(np.int64)
    return t[list(TEST_COLUMNS)]


def compare_runs(
    runs: Sequence[Any],
    labels: Sequence[str] | None = None,
    *,
    metric: str = "error_mm",
    alpha: float = 0.05,
    confidence: float = 0.95,
    paired: bool | None = None,
    n_resamples: int = 9999,
    rng: np.random.Generator | int | None = 0,
    predictor: SigmaPredictor | SigmaModel | None = None,
    distances_mm: Mapping[str, float] | None = None,
    mpe_mm: float | Mapping[str, float] | None = None,
    split_by: Sequence[str] | str | None = "auto",
    pairs: str | Sequence[tuple[str, str]] = "auto",
    holm_family: str = "pair",
    truth: Any = None,
) -> ComparisonResult:
    """Compare two or more runs of one board, face by face and overall.

    Parameters
    ----------
    runs : sequence
        :class:`Run` objects, or sources for :func:`load_runs` (paths, DataFrames, Assessments).
    labels : sequence of str, optional
        Labels for the sources (for :class:`Run` objects: new labels, one per run).
    metric : str
        Per-acquisition, per-face value compared (default ``error_mm``; e.g. also
        ``relative_error_mm``, ``std_mm``, ``flatness_mm``).
    alpha : float
        Family-wise level of the Holm-corrected flags (default 0.05).
    confidence : float
        Level of the bootstrap and Bland–Altman intervals (default 0.95).
    paired : bool or None
        ``None`` (default): a pair is paired when both runs are the same acquisitions of one
        source processed by two methods; ``True``: every pair must hold the same acquisitions;
        ``False``: never. Paired pairs get both designs in ``pairwise``.
    n_resamples : int
        Bootstrap resamples (default 9999, at least 99).
    rng : numpy.random.Generator, int or None
        Seeds the bootstrap (default 0, reproducible).
    predictor, distances_mm
        Passed to :func:`predicted_vs_measured`.
    mpe_mm : float or mapping, optional
        Maximum permissible errors for :func:`metrology.compare.acceptance.acceptance_figures`.
    split_by : see :func:`load_runs`.
    pairs : "auto", "all", "one_factor" or sequence of (label, label)
        Which pairs of runs get two-group tests. ``"all"``: every pair. ``"one_factor"``: pairs
        that differ in exactly one factor (input, distance or method; see :attr:`Run.factors`),
        so a distance × method table compares each method across distances and the methods at
        each distance, never a confounded "other distance *and* other method" pair.
        ``"auto"``: ``"one_factor"`` when the runs vary in two or more factors, else ``"all"``.
        Omnibus tests always use every run.
    holm_family : {"pair", "all"}
        The family of the Holm correction: the faces of one pair (default), or every face of
        every pair (strict family-wise control over the whole comparison; per design).

    truth : DataFrame or path, optional
        Measured truth ``face, height_mm, u_mm`` (e.g. from a CMM): the runs are re-based on these
        heights (:func:`apply_measured_truth`) and their uncertainty enters the acceptance zones.

    Returns
    -------
    ComparisonResult

    Raises
    ------
    CompareError
        Fewer than two runs, a run with fewer than two acquisitions, an unknown metric, bad
        parameters; :class:`BoardMismatchError` for runs of different boards.
    """
    _check_settings(labels, alpha=alpha, confidence=confidence, holm_family=holm_family, n_resamples=n_resamples)
    all_runs = _as_runs(runs, labels, split_by)
    if truth is not None:
        all_runs = [apply_measured_truth(r, truth) for r in all_runs]
    _check_metric(all_runs, metric)
    single = [r for r in all_runs if r.n_acquisitions < 2]
    runs = [r for r in all_runs if r.n_acquisitions >= 2]
    if len(runs) < 2:
        raise CompareError(
            f"run(s) {[r.label for r in single]} have 1 acquisition only; the spread between acquisitions, "
            "and so every test and confidence interval, needs at least 2 acquisitions per run, and at least "
            f"two such runs are needed (got {len(runs)})"
        )
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    board, alias = runs[0].board_faces, {}
    for r in runs:
        alias.update({f: a for f, a in zip(r.faces["face"], r.faces["alias"]) if a})
    values = {r.label: run_samples(r, metric) for r in runs}
    skipped: list[dict] = [
        {
            "table": "runs",
            "group_a": r.label,
            "group_b": "",
            "item": "all",
            "reason": "1 acquisition only: no spread to test against (acceptance figures kept)",
        }
        for r in single
    ]
    kw = dict(n_resamples=int(n_resamples), confidence=confidence, rng=gen)
    pair_list, pair_note = _select_pairs(runs, pairs)
    notes = [pair_note] if pair_note else []
    if single:
        notes.insert(
            0,
            f"run(s) {[r.label for r in single]} left out of the tests: 1 acquisition only "
            "(their acceptance figures are reported)",
        )
    face_tables, overall_tables, ba_rows, ba_pts, paired_pairs = [], [], [], [], []
    for a, b in pair_list:
        is_paired = _is_paired(a, b, paired)
        if is_paired:
            paired_pairs.append((a.label, b.label))
        face_table, rows, pts = _compare_pair(a, b, is_paired, values, board, alias, alpha, kw, skipped)
        face_tables.append(face_table)
        ba_rows += rows
        ba_pts += pts
        overall_tables.append(_overall(a, b, is_paired, kw, alpha, skipped))
    pairwise = pd.concat(face_tables, ignore_index=True)
    if holm_family == "all" and len(pairwise):
        pairwise = _holm(pairwise, alpha)[list(TEST_COLUMNS)]
        notes.append("Holm correction across every face of every pair (holm_family='all')")
    prediction, dependence = predicted_vs_measured(runs, predictor, distances_mm, skipped=skipped)
    shared = shared_acquisition_groups(runs) if paired is not False else []
    design, omnibus, mixed, friedman = _repeated(runs, shared, values, board, alias, alpha, metric, confidence, skipped)
    notes += _design_notes(design, shared) + (partial_overlap_notes(runs) if paired is not False else [])
    refusal = reproducibility_refusal(runs)
    if refusal:
        notes.append(f"ISO 5725 reproducibility not computed: {refusal}")
        reproducibility = pd.DataFrame(columns=list(REPRODUCIBILITY_COLUMNS))
    else:
        reproducibility = reproducibility_table(runs, values, board, skipped)
    notes += _notes(runs, paired, paired_pairs, prediction, predictor, skipped)
    return ComparisonResult(
        runs=runs,
        groups=_groups_table(all_runs, distances_mm or {}),
        pairwise=pairwise,
        overall=pd.concat(overall_tables, ignore_index=True),
        omnibus=omnibus,
        bland_altman=pd.DataFrame(ba_rows, columns=list(BLAND_ALTMAN_COLUMNS)),
        bland_altman_points=pd.DataFrame(
            ba_pts, columns=["group_a", "group_b", "face", "acquisition", "mean_of_pair_mm", "diff_mm"]
        ),
        repeatability=repeatability_table(runs, values, skipped),
        reproducibility=reproducibility,
        prediction=prediction,
        distance_dependence=dependence,
        skipped=pd.DataFrame(skipped, columns=list(SKIPPED_COLUMNS)),
        acceptance=acceptance_figures(all_runs, mpe_mm=mpe_mm),
        notes=notes,
        paired_pairs=paired_pairs,
        metric=metric,
        alpha=alpha,
        confidence=confidence,
        n_resamples=int(n_resamples),
        seed=rng if isinstance(rng, int) else None,
        holm_family=holm_family,
        mixed_model=mixed,
        friedman=friedman,
        design=design,
    )


def _repeated(runs, shared, values, board, alias, alpha, metric, confidence, skipped):
    """(design, omnibus, mixed-model table, Friedman table): repeated measures where runs share acquisitions."""
    mixed = mixed_model_table(shared, metric, confidence)
    friedman = friedman_table(shared, metric, alpha)
    in_one = len(shared) == 1 and len(shared[0]) == len(runs)
    design = "repeated_measures" if in_one else ("mixed" if shared else "independent")
    if in_one:  # the groups are the same acquisitions: a one-way ANOVA across them is wrong
        omnibus = omnibus_table(runs[:0], values, board, alias, alpha, [])
    else:
        omnibus = omnibus_table(runs, values, board, alias, alpha, skipped)
    return design, omnibus, mixed, friedman


def _design_notes(design: str, shared: list) -> list[str]:
    """Say which design the comparison detected and what it did about it."""
    if not shared:
        return []
    sets = "; ".join(" | ".join(r.label for r in g) for g in shared)
    note = (
        f"repeated measures detected: runs [{sets}] are the same acquisitions processed by different methods; "
        "they are compared with paired tests, Friedman's test per face and a linear mixed model "
        "value ~ method + face + (1 | acquisition) (tables 'mixed_model', 'friedman')"
    )
    if design == "repeated_measures":
        note += "; the one-way ANOVA / Kruskal–Wallis omnibus (independent groups) is not run"
    else:
        note += "; the omnibus ANOVA / Kruskal–Wallis across all runs treats them as independent groups"
    return [note]


def _check_settings(labels: Any, *, alpha: float, confidence: float, holm_family: str, n_resamples: int) -> None:
    """Refuse levels outside (0, 1), a faces table given as labels, an unknown family, too few resamples."""
    if not 0.0 < alpha < 1.0:
        raise CompareError(f"alpha: expected a level in (0, 1), got {alpha!r}")
    if not 0.0 < confidence < 1.0:
        raise CompareError(f"confidence: expected a level in (0, 1), got {confidence!r}")
    if isinstance(labels, (pd.DataFrame, Run)) or hasattr(labels, "faces"):
        raise CompareError(
            "labels: got a faces table, not labels; pass the runs as one list: compare_runs([a, b], ['A', 'B'])"
        )
    if holm_family not in HOLM_FAMILIES:
        raise CompareError(f"holm_family: expected 'pair' or 'all', got {holm_family!r}")
    if isinstance(n_resamples, bool) or int(n_resamples) != n_resamples or n_resamples < 99:
        raise CompareError(f"n_resamples: expected an integer >= 99, got {n_resamples!r}")


def _as_runs(runs: Sequence[Any], labels: Sequence[str] | None, split_by: Any) -> list[Run]:
    """Runs given (relabelled when ``labels`` is given) or loaded; at least two, of one board."""
    if all(isinstance(r, Run) for r in runs):
        runs = list(runs)
        if labels is not None:  # relabel given runs
            labels = [str(x) for x in labels]
            if len(labels) != len(runs) or len(set(labels)) != len(labels):
                raise CompareError(f"labels: expected {len(runs)} distinct labels, one per run, got {labels}")
            runs = [dataclasses.replace(r, label=x) for r, x in zip(runs, labels)]
    else:
        runs = load_runs(runs, labels, split_by=split_by)
    if len(runs) < 2:
        raise CompareError(f"runs: a comparison needs at least two runs, got {len(runs)}: {[r.label for r in runs]}")
    check_same_board(runs)
    return runs


def _check_metric(runs: Sequence[Run], metric: str) -> None:
    """Every run has ``metric`` as a numeric column (``abs_error_mm`` is derived from ``error_mm``)."""
    for r in runs:
        if metric not in r.faces.columns and not (metric == "abs_error_mm" and "error_mm" in r.faces.columns):
            raise CompareError(f"metric: run {r.label!r} has no column {metric!r}; it has {list(r.faces.columns)}")
        if metric in r.faces.columns and not pd.api.types.is_numeric_dtype(r.faces[metric]):
            raise CompareError(
                f"metric: column {metric!r} of run {r.label!r} is not numeric "
                f"(dtype {r.faces[metric].dtype}); choose a per-face value such as 'error_mm'"
            )


def _compare_pair(
    a: Run,
    b: Run,
    is_paired: bool,
    values: dict,
    board: Sequence[str],
    alias: dict,
    alpha: float,
    kw: dict,
    skipped: list,
) -> tuple[pd.DataFrame, list[dict], list[dict]]:
    """Face-by-face tests of one pair: (face table, Bland–Altman rows, Bland–Altman points)."""
    ind, xa, xb, pa, pb, ba_rows, ba_pts = [], {}, {}, {}, {}, [], []
    for f in board:
        (ia, va), (ib, vb) = values[a.label].get(f, (None, None)), values[b.label].get(f, (None, None))
        reason = sample_reason([(a.label, va), (b.label, vb)])
        if reason:
            skipped.append({"table": "pairwise", "group_a": a.label, "group_b": b.label, "item": f, "reason": reason})
            continue
        ind.append(f)
        xa[f], xb[f] = va, vb
        if not is_paired:
            continue
        common, ka, kb = np.intersect1d(ia, ib, assume_unique=True, return_indices=True)
        d = vb[kb] - va[ka]
        reason = sample_reason([("paired differences", d)])
        if reason:
            skipped.append(
                {
                    "table": "paired",
                    "group_a": a.label,
                    "group_b": b.label,
                    "item": f,
                    "reason": f"{reason} ({len(common)} matched acquisitions)",
                }
            )
            continue
        pa[f], pb[f] = va[ka], vb[kb]
        ba_rows.append({"group_a": a.label, "group_b": b.label, "face": f, **bland_altman(d, kw["confidence"])})
        ba_pts.extend(
            {
                "group_a": a.label,
                "group_b": b.label,
                "face": f,
                "acquisition": acq,
                "mean_of_pair_mm": 0.5 * (x0 + x1),
                "diff_mm": x1 - x0,
            }
            for acq, x0, x1 in zip(common, pa[f], pb[f])
        )
    rows = DESIGNS["independent"](ind, xa, xb, **kw) if ind else []
    if pa:
        rows += DESIGNS["paired"](list(pa), pa, pb, **kw)
        all_d = np.concatenate([pb[f] - pa[f] for f in pa])
        subj = np.concatenate([np.intersect1d(values[a.label][f][0], values[b.label][f][0]) for f in pa])
        try:  # the faces of one acquisition share its pose and calibration: repeated measures
            loa = repeated_limits_of_agreement(all_d, subj, kw["confidence"])
        except ValueError:
            loa = bland_altman(all_d, kw["confidence"])
        ba_rows.append({"group_a": a.label, "group_b": b.label, "face": "all", **loa})
    order = {f: i for i, f in enumerate(board)}
    t = _table(rows, (a, b), "face", alias, alpha)
    t = t.sort_values(["design", "item"], key=lambda s: s.map(order) if s.name == "item" else s, kind="stable")
    return t, ba_rows, ba_pts


def _notes(
    runs: Sequence[Run],
    paired: bool | None,
    paired_pairs: list,
    prediction: pd.DataFrame,
    predictor: Any,
    skipped: list,
) -> list[str]:
    """The notes after the tests: design, small runs, missing prediction, skipped items."""
    notes = []
    if paired is None and not paired_pairs:
        notes.append(
            "no two runs are the same acquisitions processed twice (one source, two methods): every "
            "comparison uses the independent design; pass paired=True (--paired) if they are"
        )
    few = [r.label for r in runs if r.n_acquisitions < 10]
    if few:
        notes.append(
            f"run(s) {few} have fewer than 10 acquisitions: bootstrap intervals over so few resamplable "
            "values are coarse and rank tests have little power; read the t-tests and se_mm first"
        )
    if prediction.empty:
        notes.append(
            "predicted vs measured precision not computed: "
            + ("no predictor given" if predictor is None else "no run has a known distance_mm")
        )
    if skipped:
        notes.append(f"{len(skipped)} item(s) left out of some table; see 'skipped' for the reasons")
    return notes


def _groups_table(all_runs: Sequence[Run], dist: Mapping[str, float]) -> pd.DataFrame:
    """One row per input run: label, source, factors, acquisitions, faces, whether it was compared."""
    return pd.DataFrame(
        [
            {
                "label": r.label,
                "source": r.source,
                "method": r.method,
                "distance_mm": float(r.distance_mm if r.distance_mm is not None else dist.get(r.label, 0.0)),
                "distance_known": r.distance_mm is not None or r.label in dist,
                "n_acquisitions": r.n_acquisitions,
                "n_faces": int(r.faces["face"].nunique()),
                "compared": r.n_acquisitions >= 2,
            }
            for r in all_runs
        ]
    )


def _overall(a: Run, b: Run, is_paired: bool, kw: dict, alpha: float, skipped: list) -> pd.DataFrame:
    """Tests on per-acquisition averages over the faces complete in every acquisition of both runs."""
    rows, n_faces = [], {}
    for q in OVERALL_QUANTITIES:
        src = "error_mm" if q == "abs_error_mm" else q
        if src not in a.faces.columns or src not in b.faces.columns:
            skipped.append(
                {
                    "table": "overall",
                    "group_a": a.label,
                    "group_b": b.label,
                    "item": q,
                    "reason": f"column {src!r} missing in one run",
                }
            )
            continue
        ma, mb = a.matrix(q), b.matrix(q)
        full_a, full_b = ma.notna().all(axis=0), mb.notna().all(axis=0)
        complete = [f for f in a.board_faces if full_a.get(f, False) and full_b.get(f, False)]
        xa, xb = ma[complete].mean(axis=1), mb[complete].mean(axis=1)
        reason = (
            sample_reason([(a.label, xa.to_numpy()), (b.label, xb.to_numpy())])
            if complete
            else "no face has data in every acquisition of both runs"
        )
        if reason:
            skipped.append({"table": "overall", "group_a": a.label, "group_b": b.label, "item": q, "reason": reason})
            continue
        n_faces[q] = len(complete)
        rows += independent_tests([q], {q: xa.to_numpy()}, {q: xb.to_numpy()}, **kw)
        if is_paired:
            common = xa.index.intersection(xb.index)
            if not sample_reason([("paired differences", (xb.loc[common] - xa.loc[common]).to_numpy())]):
                rows += paired_tests([q], {q: xa.loc[common].to_numpy()}, {q: xb.loc[common].to_numpy()}, **kw)
    return _table(rows, (a, b), "overall", {}, alpha, n_faces)
