"""Assess many point-cloud exports at once: files and globs in, one faces table out.

The normal case is a folder of 30 PCD exports from a camera (seed 001 §3.4): each file is read
(:func:`metrology.io.read_cloud`), assessed with one or more methods
(:func:`metrology.pipeline.assess`) and its per-face rows are stacked into one table with one row
per acquisition × face × method. A file that cannot be read (or assessed) is reported in
``failures`` and skipped; nothing else is lost.

Execution: in this process (``workers=1``), on local processes (default: one per core), or on an
existing Dask distributed cluster (``scheduler="tcp://host:8786"``) for users whose hundreds of
exports outgrow one machine. The library never prints: pass ``progress(done, total, path, ok)``.
Local workers are not forks of the caller (open3d's thread pools make ``fork`` unsafe): they are
forked from a fork server that has imported the suite (:mod:`_plenometry.processes`), and, as
with spawned ones, a script that calls :func:`assess_files` with ``workers > 1`` needs the usual
``if __name__ == "__main__":`` guard.

When a ``manifest.json`` written by :func:`plenoptic.simulate.write_acquisitions` sits next to a
file, its ``distance_mm`` and ``run`` (and the run's recorded conditions ``setup_id``,
``calibration_id``, ``date``, ``operator``) are added to that file's rows.

An E57 file of several scans is one acquisition per scan, labelled ``<file label>#<index>:<scan
name>`` (the index 0-based in file order, so two scans of one name stay apart).

Resuming (``journal=``): each finished acquisition's result is written, atomically and as soon
as it arrives, to one file of a journal folder. A run that is killed leaves the finished ones
there; the next run with the same journal reads them back instead of assessing them again and
assesses only the rest, so no acquisition is lost or counted twice and the tables equal those of
an uninterrupted run. An entry is used only when its key matches: acquisition label, file path,
size and modification time, scan, methods, options and the truth table — a file that changed, or
a run with other options, is assessed afresh.
"""

from __future__ import annotations

import contextlib
import glob
import hashlib
import json
import os
import pickle
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from _plenometry import atomic_write_bytes

from .io.cloud import CloudReadError
from .io.e57 import e57_scan_names
from .pick import PlatePick
from .pipeline import ASSESS_METHODS
from .truth import BoardTruth

__all__ = [
    "METHODS",
    "BatchError",
    "BatchResult",
    "assess_files",
    "expand_inputs",
    "pose_json",
    "resolve_methods",
]

#: Assessment methods of :func:`metrology.pipeline.assess` (the one definition,
#: :data:`metrology.pipeline.ASSESS_METHODS`); ``"all"`` means every one of them.
METHODS = ASSESS_METHODS

#: Point-cloud suffixes taken from a directory given as input.
CLOUD_SUFFIXES = (".pcd", ".ply", ".xyz", ".pts", ".txt", ".csv", ".npy", ".las", ".laz", ".e57")

ProgressFn = Callable[[int, int, str, bool], None]


class BatchError(ValueError):
    """Invalid batch input; the message names the parameter."""


@dataclass
class BatchResult:
    """What a batch produced.

    Attributes
    ----------
    faces : DataFrame
        One row per acquisition × face × method: ``acquisition, method, path, distance_mm,
        run`` + the :class:`metrology.pipeline.Assessment` ``faces`` columns.
    acquisitions : DataFrame
        One row per acquisition × method: ``acquisition, method, path, sha256, n_points,
        n_unassigned, seconds, board_from_camera`` (the estimated pose in its written form,
        :func:`pose_json` text, as ``acquisitions.csv`` holds it), ``distance_mm, run``
        (+ ``diag_*`` scalar diagnostics of the assessment).
    failures : DataFrame
        One row per input that was skipped: ``input, acquisition, stage, error_type, error``.
    poses : dict of (acquisition, method) -> ndarray (4, 4)
        The estimated ``board_from_camera`` of every row of ``acquisitions`` as an array (read
        poses here, or with :meth:`board_from_camera`, rather than decoding the text).
    plate_picks : dict of run key -> PlatePick
        The one three-point pick of each run that method ``three_point`` used for all of the run's
        acquisitions (key ``"<folder>|<run>"``; empty without ``three_point``).
    """

    faces: pd.DataFrame
    acquisitions: pd.DataFrame
    failures: pd.DataFrame
    poses: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)
    #: Acquisitions read back from the journal of an interrupted run instead of assessed again.
    n_resumed: int = 0
    plate_picks: dict[str, PlatePick] = field(default_factory=dict)

    def board_from_camera(self, acquisition: str, method: str) -> np.ndarray:
        """The estimated (4, 4) pose of one acquisition assessed by one method.

        Raises
        ------
        KeyError
            No such acquisition × method (the message lists what there is).
        """
        try:
            return self.poses[(acquisition, method)]
        except KeyError:
            raise KeyError(
                f"acquisition, method: no pose for ({acquisition!r}, {method!r}); have {sorted(self.poses)[:5]}"
            ) from None

    @property
    def n_ok(self) -> int:
        return int(self.acquisitions["acquisition"].nunique()) if len(self.acquisitions) else 0


def pose_json(board_from_camera: np.ndarray) -> str:
    """A (4, 4) pose as the JSON text written in ``acquisitions.csv`` (nested lists, full precision).

    Parameters
    ----------
    board_from_camera : ndarray, shape (4, 4)

    Returns
    -------
    str
        ``json.dumps`` of the nested row lists; ``json.loads`` gives the same float64 values back.
    """
    return json.dumps(np.asarray(board_from_camera, dtype=np.float64).tolist())


def resolve_methods(methods: str | Sequence[str]) -> tuple[str, ...]:
    """Normalise ``"cad"``, ``"all"``, ``"cad,tls"`` or a sequence into a tuple of methods.

    Parameters
    ----------
    methods : str or sequence of str
        Method names, comma-separated or ``"all"``.
    """
    if isinstance(methods, str):
        items = [m.strip() for m in methods.split(",") if m.strip()]
    else:
        items = [str(m).strip() for m in methods]
    if not items:
        raise BatchError(f"methods: expected one or more of {METHODS} or 'all', got {methods!r}")
    out: list[str] = []
    for m in items:
        if m == "all":
            out.extend(x for x in METHODS if x not in out)
        elif m in METHODS:
            if m not in out:
                out.append(m)
        else:
            raise BatchError(f"methods: unknown method {m!r}; expected one of {METHODS} or 'all'")
    return tuple(out)


def expand_inputs(inputs: Iterable[str | os.PathLike]) -> tuple[list[Path], list[tuple[str, str]]]:
    """Turn files, directories and glob patterns into a sorted, de-duplicated list of files.

    Parameters
    ----------
    inputs : iterable of str or path-like
        Files, directories (their cloud files) and glob patterns.

    Returns
    -------
    files : list of Path
    missing : list of (input, reason)
        Inputs that matched nothing.
    """
    files: list[Path] = []
    seen: set[Path] = set()
    missing: list[tuple[str, str]] = []

    def add(p: Path) -> None:
        key = p.resolve()
        if key not in seen:
            seen.add(key)
            files.append(p)

    for item in inputs:
        text = os.fspath(item)
        p = Path(text)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.is_file() and q.suffix.lower() in CLOUD_SUFFIXES)
            if not found:
                missing.append((text, "directory holds no point-cloud files"))
            for q in found:
                add(q)
        elif p.exists():
            add(p)
        elif glob.has_magic(text):
            found = sorted(Path(q) for q in glob.glob(text, recursive=True) if Path(q).is_file())
            if not found:
                missing.append((text, "pattern matched no files"))
            for q in found:
                add(q)
        else:
            missing.append((text, "no such file"))
    return files, missing


def _labels(files: Sequence[Path]) -> list[str]:
    """Acquisition labels, unique: the file stem, else the file name (``good.pcd``, ``good.ply``),
    else the parent folder and name, else the whole path."""
    stems = [f.stem for f in files]
    labels = []
    for f, stem in zip(files, stems):
        twins = [g for g, s in zip(files, stems) if s == stem]
        if len(twins) == 1:
            labels.append(stem)
        elif len({g.name for g in twins}) == len(twins):
            labels.append(f.name)
        elif len({(g.parent.name, g.name) for g in twins}) == len(twins):
            labels.append(f"{f.parent.name}/{f.name}")
        else:
            labels.append(str(f))
    return labels


#: Run conditions copied from a simulation manifest into the faces table (the names
#: metrology.compare reads as a run's conditions).
_CONDITION_KEYS = ("setup_id", "calibration_id", "date", "operator")


def _manifest_info(files: Sequence[Path]) -> dict[Path, dict]:
    cache: dict[Path, dict] = {}
    info: dict[Path, dict] = {}
    for f in files:
        mpath = f.parent / "manifest.json"
        if mpath not in cache:
            entries: dict = {}
            if mpath.is_file():
                try:
                    data = json.loads(mpath.read_text())
                    entries = {e.get("file"): e for e in data.get("acquisitions", []) if isinstance(e, dict)}
                except (OSError, json.JSONDecodeError, AttributeError):
                    entries = {}
            cache[mpath] = entries
        e = cache[mpath].get(f.name)
        if e:
            cond = e.get("conditions") if isinstance(e.get("conditions"), dict) else {}
            info[f] = {"distance_mm": e.get("distance_mm"), "run": e.get("run"), "conditions": cond}
    return info


def _assess_one(
    path: str,
    label: str,
    truth: BoardTruth,
    methods: tuple[str, ...],
    reference_face: str | None,
    options: dict,
) -> dict:
    """Read one file and assess it with each method (runs in a worker)."""
    from metrology.io import read_cloud
    from metrology.pipeline import assess, initial_pose

    options = dict(options)
    units = options.pop("units", None)  # the file's unit, for the reader (not an assess option)
    scan = options.pop("scan", None)  # the scan of a multi-scan E57 file
    # the run's one pick goes to three_point only; without a pick the run's pick failed (error kept)
    run_pick, pick_error = options.pop("plate_pick", None), options.pop("_plate_pick_error", None)
    out: dict[str, Any] = {"path": path, "acquisition": label, "ok": False, "results": []}
    if scan is not None:
        out["scan"] = int(scan)  # which scan of the E57 file (a later re-read needs it)
    try:
        cloud = read_cloud(path, units=units, scan=scan)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is reported, not fatal
        out.update(stage="read", error_type=type(exc).__name__, error=str(exc))
        return out
    out["sha256"] = getattr(cloud, "sha256", None)
    points = np.asarray(cloud.points_mm, dtype=np.float64)
    errors = []
    # one automatic pose for all methods (assess(init=initial_pose(...)) is assess() exactly);
    # a Generator as rng would be advanced by the shared pose, so then each method poses itself
    shared, t_pose = None, 0.0
    if len(methods) > 1 and "init" not in options and not isinstance(options.get("rng"), np.random.Generator):
        t0 = time.perf_counter()
        pose_opts = {k: options[k] for k in ("max_fit_points", "pose_points", "rng") if k in options}
        try:
            shared = initial_pose(points, truth, **pose_opts)
        except Exception as exc:  # noqa: BLE001 - reported per method below, as assess would have
            shared = exc
        t_pose = (time.perf_counter() - t0) / len(methods)  # each method's share of the shared pose
    for method in methods:
        t0 = time.perf_counter()
        extra = {"plate_pick": run_pick} if method == "three_point" and run_pick is not None else {}
        if method == "three_point" and pick_error is not None:
            errors.append((method, "AssessmentError", pick_error))
            continue
        if isinstance(shared, Exception):
            errors.append((method, type(shared).__name__, str(shared)))
            continue
        if shared is not None:
            extra["init"] = shared[0]
        try:
            a = assess(points, truth, method=method, reference_face=reference_face, **options, **extra)
        except Exception as exc:  # noqa: BLE001 - one failing method does not lose the others
            errors.append((method, type(exc).__name__, str(exc)))
            continue
        diag = getattr(a, "diagnostics", {}) or {}
        if shared is not None:
            diag = {**diag, **{f"coarse_{k}": v for k, v in shared[1].items()}, "pose_shared": True}
        out["results"].append(
            {
                "method": method,
                "faces": a.faces,
                "n_points": int(getattr(a, "n_points", len(points))),
                "n_unassigned": int(getattr(a, "n_unassigned", 0)),
                "board_from_camera": np.array(a.board_from_camera, dtype=np.float64),
                "seconds": time.perf_counter() - t0 + t_pose,
                "diagnostics": {k: v for k, v in diag.items() if isinstance(v, (int, float, str, bool))},
            }
        )
    out["ok"] = bool(out["results"])
    if errors:
        out["method_errors"] = errors
    return out


def _acquisition_row(r: dict, res: dict, distance_mm: float, extra: dict) -> dict:
    """One row of ``BatchResult.acquisitions``: a file's (or E57 scan's) result with one method."""
    row = {
        "acquisition": r["acquisition"],
        "method": res["method"],
        "path": r["path"],
        "sha256": r.get("sha256") or "",
        **({"scan": r["scan"]} if r.get("scan") is not None else {}),
        "n_points": res["n_points"],
        "n_unassigned": res["n_unassigned"],
        "seconds": res["seconds"],
        "board_from_camera": pose_json(res["board_from_camera"]),
        "distance_mm": distance_mm,
        "run": str(extra.get("run") or ""),
    }
    for k, v in res["diagnostics"].items():
        row.setdefault(f"diag_{k}", v)
    return row


def _scan_tasks(files: Sequence[Path], labels: Sequence[str]) -> list[tuple[Path, str, int | None]]:
    """(file, label, scan) per acquisition: one per file, one per scan of a multi-scan E57 file."""
    out: list[tuple[Path, str, int | None]] = []
    for f, label in zip(files, labels):
        names: list[str] = []
        if f.suffix.lower() == ".e57":
            try:
                names = e57_scan_names(f)
            except (CloudReadError, OSError):
                names = []  # the read in the worker reports why
        if len(names) > 1:
            out += [(f, f"{label}#{i}:{name}" if name else f"{label}#{i}", i) for i, name in enumerate(names)]
        else:
            out.append((f, label, None))
    return out


def _journal_key(task: tuple) -> str:
    """What makes a journal entry valid for a task (module docstring), as a hex digest."""
    path, label, truth, methods, reference_face, options = task
    try:
        st = os.stat(path)
        stamp = [st.st_size, st.st_mtime_ns]
    except OSError:
        stamp = None
    truth_digest = hashlib.sha256(truth.faces.to_csv(index=False).encode("utf-8")).hexdigest()
    ident = [label, str(Path(path).resolve()), stamp, list(methods), reference_face, truth_digest]
    ident.append(sorted((str(k), repr(v)) for k, v in options.items()))
    return hashlib.sha256(json.dumps(ident, default=str).encode("utf-8")).hexdigest()[:32]


def _journal_read(journal: Path, key: str) -> dict | None:
    """The result recorded under ``key``, or None (absent or unreadable: it is assessed again)."""
    entry = journal / f"{key}.pkl"
    if not entry.is_file():
        return None
    try:
        # pickle keeps the faces table's dtypes and the poses' floats exactly; the journal is
        # read only from the run's own output folder, which this library wrote
        data = pickle.loads(entry.read_bytes())
    except Exception:  # noqa: BLE001 - a damaged entry is recomputed, never fatal
        return None
    return data.get("result") if isinstance(data, dict) and data.get("key") == key else None


def _journal_write(journal: Path, key: str, result: dict) -> None:
    payload = pickle.dumps({"key": key, "result": result}, protocol=pickle.HIGHEST_PROTOCOL)
    atomic_write_bytes(journal / f"{key}.pkl", payload, overwrite=True, make_parents=True)


def _run_key(f: Path, info: dict[Path, dict]) -> str:
    """A run: the files of one folder with the same manifest ``run`` (no manifest: the folder)."""
    return f"{f.parent}|{(info.get(f) or {}).get('run') or ''}"


def _pick_one(path: str, truth: BoardTruth, options: dict) -> np.ndarray:
    """The three-point pick's plate points (camera frame, mm) on one file (runs in a worker)."""
    from metrology.io import read_cloud
    from metrology.pipeline import assess

    opts = {k: v for k, v in options.items() if k not in ("units", "plate_pick", "minimum_zone")}
    points = np.asarray(read_cloud(path, units=options.get("units")).points_mm, dtype=np.float64)
    a = assess(points, truth, method="three_point", minimum_zone=False, **opts)
    return np.asarray(a.diagnostics["plane_points_camera_mm"])


def _run_picks(
    files: Sequence[Path],
    labels: Sequence[str],
    info: dict[Path, dict],
    truth: BoardTruth,
    options: dict,
    submit: Callable[..., Future] | None = None,
) -> tuple[dict[str, PlatePick], dict[str, str]]:
    """One three-point pick per run, on the run's first acquisition that allows one (seed 001 §3.4).

    The runs' picks are made side by side with ``submit`` (a pool's; default: here, one after the
    other); a run tries its next acquisition only when the one before refused the pick, so the
    pick is the serial one. Returns ``(picks, errors)`` keyed by :func:`_run_key`; a run whose
    every acquisition refuses the pick is in ``errors`` with the first acquisition's reason.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    submit = submit or _submit_here
    members: dict[str, list[tuple[Path, str]]] = {}
    for f, label in zip(files, labels):
        members.setdefault(_run_key(f, info), []).append((f, label))
    remaining = {key: iter(m) for key, m in members.items()}
    picks: dict[str, PlatePick] = {}
    errors: dict[str, str] = {}
    running: dict[Future, tuple[str, str]] = {}

    def start(key: str) -> None:
        nxt = next(remaining[key], None)
        if nxt is not None:
            running[submit(_pick_one, str(nxt[0]), truth, options)] = (key, nxt[1])

    for key in members:
        start(key)
    while running:
        done, _ = wait(list(running), return_when=FIRST_COMPLETED)
        for fut in done:
            key, label = running.pop(fut)
            exc = fut.exception()
            if exc is None:
                picks[key] = PlatePick(fut.result(), int(options.get("pick_seed", 0)), label)
            else:  # the run's next acquisition may allow the pick
                errors.setdefault(key, f"the run's three-point pick failed on {label}: {exc}")
                start(key)
    return picks, {k: v for k, v in errors.items() if k not in picks}


def _submit_here(fn: Callable, *args: Any) -> Future:
    """``fn(*args)`` run now, in this process, as a finished future (its error kept in it)."""
    fut: Future = Future()
    try:
        fut.set_result(fn(*args))
    except Exception as exc:  # noqa: BLE001 - kept in the future, as a pool's would be
        fut.set_exception(exc)
    return fut


#: What an assessment worker imports (preloaded by the fork server: _plenometry.processes)
_WORKER_MODULES = ("metrology.batch", "metrology.pipeline", "metrology.io")


def _run_local(tasks: list[tuple], pool: Any, on_result: Callable[[dict], None]) -> list[dict]:
    """The tasks on ``pool`` (None: here, one after the other), each result passed to ``on_result``."""
    from concurrent.futures import as_completed

    results: list[dict] = []
    if pool is None:
        for t in tasks:
            r = _assess_one(*t)
            results.append(r)
            on_result(r)
        return results
    futs = [pool.submit(_assess_one, *t) for t in tasks]
    for fut in as_completed(futs):
        r = fut.result()
        results.append(r)
        on_result(r)
    return results


@contextlib.contextmanager
def _local_pool(workers: int) -> Iterator[Any]:
    """Worker processes for the picks and the assessments, or None for one worker."""
    if workers <= 1:
        yield None
        return
    from concurrent.futures import ProcessPoolExecutor

    from _plenometry.processes import worker_context

    # not a fork of this process (open3d/TBB and numba/OpenMP threads do not survive one): workers
    # forked from a server that has imported what they run, or spawned where there is none
    with ProcessPoolExecutor(max_workers=workers, mp_context=worker_context(_WORKER_MODULES)) as pool:
        yield pool


#: Address schemes of Dask distributed's communication layers.
_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
#: Seconds to wait for the scheduler to answer before giving up (a wrong address fails fast).
SCHEDULER_TIMEOUT_S = 10.0


def _check_scheduler_address(address: str) -> str:
    """``scheme://host:port`` or raise :class:`BatchError` naming the parameter."""
    a = str(address).strip()
    scheme, sep, rest = a.partition("://")
    host, colon, port = rest.rpartition(":")
    networked = bool(colon and host and port.isdigit())
    # inproc:// addresses (a scheduler in this process) carry no port
    if not sep or scheme not in _SCHEMES or not (networked or (scheme == "inproc" and rest)):
        raise BatchError(
            f"scheduler: expected a Dask scheduler address like 'tcp://127.0.0.1:8786' "
            f"(scheme one of {', '.join(_SCHEMES)}, then host:port), got {address!r}"
        )
    return a


def _connect(address: str, timeout_s: float):
    """A client of the scheduler at ``address``, or a :class:`BatchError` within ``timeout_s``."""
    from distributed import Client

    try:
        return Client(_check_scheduler_address(address), set_as_default=False, timeout=timeout_s)
    except BatchError:
        raise
    except (OSError, TimeoutError) as exc:
        raise BatchError(
            f"scheduler: no Dask scheduler answered at {address!r} within {timeout_s:g} s "
            f"({type(exc).__name__}: {exc}); start one with 'dask scheduler' or check the address"
        ) from None


def _run_dask(tasks: list[tuple], scheduler: Any, on_result: Callable[[dict], None]) -> list[dict]:
    """Run the tasks on a Dask cluster; a task on a worker that dies is re-run elsewhere by Dask.

    Each acquisition is one future, so each is counted exactly once whatever the retries.
    """
    from distributed import as_completed

    own = not hasattr(scheduler, "submit")
    client = _connect(scheduler, SCHEDULER_TIMEOUT_S) if own else scheduler
    try:
        truth_f = client.scatter(tasks[0][2], broadcast=True) if tasks else None
        futs = [client.submit(_assess_one, t[0], t[1], truth_f, *t[3:], pure=False) for t in tasks]
        results = []
        # loop= : the client is not the process default (set_as_default=False)
        for fut in as_completed(futs, loop=client.loop):
            r = fut.result()
            results.append(r)
            on_result(r)
        return results
    finally:
        if own:
            client.close()


def assess_files(
    inputs: Iterable[str | os.PathLike],
    truth: BoardTruth,
    *,
    methods: str | Sequence[str] = "cad",
    reference_face: str | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    progress: ProgressFn | None = None,
    assess_options: dict | None = None,
    journal: str | os.PathLike | None = None,
) -> BatchResult:
    """Assess every cloud in ``inputs`` against a board's CAD truth.

    Parameters
    ----------
    inputs : iterable of str or path
        Files, directories (their point-cloud files) and glob patterns (``"exports/*.pcd"``).
    truth : BoardTruth
    methods : str or sequence of str
        ``"cad"``, ``"tls"``, ``"three_point"``, ``"height_lsq"``, ``"all"`` or a
        comma-separated list. Default ``"cad"``.
    reference_face : str, optional
        Face id whose height the relative heights are taken from.
    workers : int, optional
        Local worker processes; default one per core (``os.cpu_count()``); ``1`` runs in this
        process. Ignored when ``scheduler`` is given.
    scheduler : str or distributed.Client, optional
        Address of a Dask distributed scheduler (``"tcp://host:8786"``) or a connected client.
        A malformed address, or one where no scheduler answers within
        :data:`SCHEDULER_TIMEOUT_S` seconds, is a :class:`BatchError`. The files must be
        readable by the workers at the same paths (shared storage).
    progress : callable(done, total, path, ok), optional
    assess_options : dict, optional
        Extra keyword arguments for :func:`metrology.pipeline.assess`; its key ``units`` (the
        coordinates' unit in the files: ``"mm"``, ``"m"``, ...) goes to :func:`metrology.read_cloud`.
    journal : path, optional
        Folder of the resume journal (module docstring): each finished acquisition is recorded
        there, and those already recorded by an interrupted run are read back, not assessed
        again (counted in ``BatchResult.n_resumed``). The caller removes it once the outputs
        are written.
        Method ``three_point`` picks its three plate points once per run (the run's first
        acquisition that allows it; a run is a folder × manifest ``run``) and uses that pick for
        every acquisition of the run, as the thesis did; ``assess_options["plate_pick"]`` (a
        stored :class:`metrology.PlatePick`) is reused instead for every run.

    Returns
    -------
    BatchResult

    Raises
    ------
    BatchError
        No input matched any file, or an argument is invalid.
    """
    meths = resolve_methods(methods)
    if scheduler is not None and not hasattr(scheduler, "submit"):
        _check_scheduler_address(scheduler)  # before any file is expanded or read
    if workers is not None and (not isinstance(workers, (int, np.integer)) or workers < 1):
        raise BatchError(f"workers: expected an integer >= 1, got {workers!r}")
    if reference_face is not None:
        known = set(truth.faces["face"])
        if reference_face not in known:
            raise BatchError(f"reference_face: {reference_face!r} is not a face of the board (e.g. 'r0c0')")
    files, missing = expand_inputs(inputs)
    failures = [
        {"input": inp, "acquisition": "", "stage": "input", "error_type": "FileNotFoundError", "error": why}
        for inp, why in missing
    ]
    if not files:
        listed = ", ".join(repr(m[0]) for m in missing) or "nothing"
        raise BatchError(f"inputs: no point-cloud file found (given {listed})")
    labels = _labels(files)
    info = _manifest_info(files)
    opts = dict(assess_options or {})
    picks: dict[str, PlatePick] = {}
    pick_errors: dict[str, str] = {}
    given = opts.get("plate_pick") if "three_point" in meths else None
    if given is not None and not isinstance(given, PlatePick):
        raise BatchError(f"assess_options['plate_pick']: expected a metrology.PlatePick, got {type(given).__name__}")
    opts.pop("plate_pick", None)
    scans = _scan_tasks(files, labels)
    n_workers = int(workers) if workers is not None else max(1, os.cpu_count() or 1)
    local = scheduler is None and len(scans) > 1 and n_workers > 1
    # the pool is started before the picks, which run on it: the runs' picks side by side, and the
    # workers start (imports, compiled kernels) while this process would have picked alone
    with _local_pool(min(n_workers, len(scans)) if local else 1) as pool:
        if given is not None:  # a stored pick, reused for every run
            picks = {_run_key(f, info): given for f in files}
        elif "three_point" in meths:
            picks, pick_errors = _run_picks(files, labels, info, truth, opts, pool.submit if pool else None)

        def task_options(f: Path, scan: int | None) -> dict:
            key = _run_key(f, info)
            extra = {} if scan is None else {"scan": scan}
            if key in picks:
                return {**opts, "plate_pick": picks[key], **extra}
            if key in pick_errors:
                return {**opts, "_plate_pick_error": pick_errors[key], **extra}
            return {**opts, **extra}

        tasks = [(str(f), lab, truth, meths, reference_face, task_options(f, scan)) for f, lab, scan in scans]
        results, todo, on_done = _resume(tasks, journal, progress)
        if todo and scheduler is not None:
            results += _run_dask(todo, scheduler, on_done)
        elif todo:
            results += _run_local(todo, pool, on_done)
    order = {t[1]: i for i, t in enumerate(tasks)}
    results.sort(key=lambda r: order[r["acquisition"]])
    face_frames, acq_rows, poses = [], [], {}
    for r in results:
        p = Path(r["path"])
        extra = info.get(p, {})
        if not r["ok"]:
            if r.get("stage") == "read":
                failures.append(
                    {
                        "input": r["path"],
                        "acquisition": r["acquisition"],
                        "stage": "read",
                        "error_type": r["error_type"],
                        "error": r["error"],
                    }
                )
        for method, etype, msg in r.get("method_errors", []):
            failures.append(
                {
                    "input": r["path"],
                    "acquisition": r["acquisition"],
                    "stage": f"assess:{method}",
                    "error_type": etype,
                    "error": msg,
                }
            )
        for res in r["results"]:
            df = res["faces"].copy()
            df.insert(0, "acquisition", r["acquisition"])
            df.insert(1, "method", res["method"])
            df["path"] = r["path"]
            df["distance_mm"] = float(extra["distance_mm"]) if extra.get("distance_mm") is not None else np.nan
            df["run"] = str(extra.get("run") or "")
            for key in _CONDITION_KEYS:  # the run's recorded conditions (ISO 5725), when the manifest has them
                if key in (extra.get("conditions") or {}):
                    df[key] = str(extra["conditions"][key])
            face_frames.append(df)
            acq_rows.append(_acquisition_row(r, res, df["distance_mm"].iloc[0] if len(df) else np.nan, extra))
            poses[(r["acquisition"], res["method"])] = res["board_from_camera"]
    faces = (
        pd.concat(face_frames, ignore_index=True)
        if face_frames
        else pd.DataFrame(columns=["acquisition", "method", "face"])
    )
    fail_cols = ["input", "acquisition", "stage", "error_type", "error"]
    return BatchResult(
        faces=faces,
        acquisitions=pd.DataFrame(acq_rows),
        failures=pd.DataFrame(failures, columns=fail_cols),
        poses=poses,
        n_resumed=len(tasks) - len(todo),
        plate_picks=picks,
    )


def _resume(
    tasks: list[tuple], journal: str | os.PathLike | None, progress: ProgressFn | None
) -> tuple[list[dict], list[tuple], Callable[[dict], None]]:
    """(results read back from ``journal``, tasks still to run, the callback for each new result).

    The callback records a new result in the journal before it reports progress, so what was
    reported done survives a kill.
    """
    folder = None if journal is None else Path(journal)
    keys = {t[1]: _journal_key(t) for t in tasks} if folder is not None else {}
    done: list[dict] = []
    todo: list[tuple] = []
    for t in tasks:
        r = _journal_read(folder, keys[t[1]]) if folder is not None else None
        if r is not None and r.get("acquisition") == t[1]:
            done.append(r)
        else:
            todo.append(t)
    total = len(tasks)
    if progress is not None and done:
        progress(len(done), total, done[-1]["path"], done[-1]["ok"])
    count = [len(done)]

    def on_result(r: dict) -> None:
        if folder is not None:
            _journal_write(folder, keys[r["acquisition"]], r)
        count[0] += 1
        if progress is not None:
            progress(count[0], total, r["path"], r["ok"])

    return done, todo, on_result
