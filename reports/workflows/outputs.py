"""Output folders of the commands: whose outputs a folder holds, refusal to replace, no debris.

Every command that writes results into an ``--out`` folder goes through :func:`output_dir`:

- an ``--out`` that is a regular file is refused before any work;
- a folder holding another command's outputs (``simulate`` exports, an ``assess`` or ``demo``
  report, a ``compare`` page) is refused, with or without ``--overwrite``: mixing them is what
  turned manifests into hybrids and left stale figures beside new ones;
- a file the command would write that exists already is refused unless ``overwrite``;
- with ``overwrite``, files an earlier run of the same command listed in its ``manifest.json``
  and the new run did not write again are removed after the new run succeeded (no stale figures);
- when the run fails, the folders it created and left empty are removed again.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

__all__ = ["OUTPUT_NAMES", "check_output_dir", "output_dir", "output_kind"]

_REPORT_FILES = (
    "report.html",
    "manifest.json",
    "faces.csv",
    "faces.parquet",
    "summary.csv",
    "summary.parquet",
    "failures.csv",
    "failures.parquet",
)
#: Command -> the top-level names it writes into its ``--out`` folder.
OUTPUT_NAMES: dict[str, tuple[str, ...]] = {
    "assess": (*_REPORT_FILES, "clouds", "plate_picks.json"),
    "demo": (*_REPORT_FILES, "acquisitions"),
    "simulate": ("manifest.json",),
    "compare": ("comparison.html",),
}


def _manifest(out: Path) -> dict:
    try:
        data = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def output_kind(out: str | os.PathLike) -> str | None:
    """The command whose outputs the folder ``out`` holds, or None (empty, missing or foreign files).

    ``simulate``: a ``manifest.json`` of format ``plenometry-simulation/*``; ``demo``: a report
    with an ``acquisitions/`` folder; ``assess``: a report or its tables; ``compare``: a
    ``comparison.html``.
    """
    p = Path(out)
    if not p.is_dir():
        return None
    if str(_manifest(p).get("format", "")).startswith("plenometry-simulation"):
        return "simulate"
    report = any((p / n).exists() for n in ("report.html", "faces.csv", "summary.csv"))
    if report and (p / "acquisitions").is_dir():
        return "demo"
    if report:
        return "assess"
    if (p / "comparison.html").exists():
        return "compare"
    return None


def check_output_dir(
    out: str | os.PathLike, command: str, *, overwrite: bool = False, names: Sequence[str] | None = None
) -> Path:
    """Refuse an ``--out`` folder the command must not write into (module docstring); returns it.

    Parameters
    ----------
    out : path
        The output folder (need not exist).
    command : str
        A key of :data:`OUTPUT_NAMES`.
    overwrite : bool, default False
        Allow replacing files of an earlier run of the same command.
    names : sequence of str, optional
        The names the run will write (default: ``OUTPUT_NAMES[command]``).

    Raises
    ------
    ValueError
        ``out`` is a file, holds another command's outputs, or would lose a file without
        ``overwrite``; the message names ``--out`` and the file.
    """
    p = Path(out)
    for q in (p, *p.parents):
        if q.exists() and not q.is_dir():
            raise ValueError(f"--out: {str(q)!r} exists and is not a directory; choose another --out")
        if q.exists():
            break
    if not p.exists():
        return p
    kind = output_kind(p)
    if kind is not None and kind != command:
        raise ValueError(
            f"--out: {str(p)!r} holds the outputs of 'plenometry {kind}'; 'plenometry {command}' does not "
            "write into it (with or without --overwrite): choose another --out"
        )
    if not overwrite:
        clash = [n for n in (OUTPUT_NAMES[command] if names is None else names) if (p / n).exists()]
        if clash:
            raise ValueError(
                f"--out: {str(p / clash[0])!r} exists; give --overwrite to replace it, or choose another --out"
            )
    return p


def _remove_empty_tree(root: Path) -> None:
    """Remove ``root`` and its sub-folders bottom-up where they hold no file (never a file)."""
    if not root.is_dir():
        return
    for dirpath, _dirs, _files in sorted(os.walk(root), key=lambda t: -len(t[0])):
        try:
            Path(dirpath).rmdir()  # fails (and is ignored) when not empty
        except OSError:
            pass


def _listed_outputs(out: Path) -> set[Path]:
    """Files an earlier report run listed in ``out/manifest.json`` (inside ``out`` only)."""
    found = set()
    root = out.resolve()
    for entry in _manifest(out).get("outputs", []) or []:
        rel = entry.get("path") if isinstance(entry, dict) else None
        if not isinstance(rel, str):
            continue
        q = (out / rel).resolve()
        if q.is_file() and root in q.parents:
            found.add(q)
    return found


def _stamp(path: Path) -> tuple[int, int]:
    st = path.stat()
    return st.st_ino, st.st_mtime_ns


@contextmanager
def output_dir(
    out: str | os.PathLike, command: str, *, overwrite: bool = False, names: Sequence[str] | None = None
) -> Iterator[Path]:
    """Context manager around a run writing into ``out`` (module docstring).

    Checks ``out`` with :func:`check_output_dir` before the run; when the body raises, removes
    the folders the run created and left without files; when it succeeds with ``overwrite``,
    removes the files an earlier run's manifest listed and the new manifest does not.
    """
    p = check_output_dir(out, command, overwrite=overwrite, names=names)
    first_new = None
    for q in (p, *p.parents):
        if q.exists():
            break
        first_new = q
    before = {}
    if overwrite and p.is_dir():
        listed = _listed_outputs(p) | {q.resolve() for q in (p / "manifest.json",) if q.is_file()}
        before = {q: _stamp(q) for q in listed}
    try:
        yield p
    except BaseException:
        if first_new is not None:
            _remove_empty_tree(first_new)
        raise
    for stale, stamp in before.items():  # listed by the earlier run and not written again
        if stale.is_file() and _stamp(stale) == stamp:
            stale.unlink()
    for sub in ("figures", "tables"):
        if before and (p / sub).is_dir() and not any((p / sub).iterdir()):
            (p / sub).rmdir()
