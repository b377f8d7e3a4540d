"""Three single plate points picked as a person would: the thesis' algorithm 1 (seed 001 §3.4).

The thesis reads the coordinates of three points of the base plate off a plot with the data-tip
tool and puts the plane through them (eq. 3.2). A person picks points far apart, away from the
edge of the visible area, roughly at three corners. :func:`pick_plate_points` reproduces that with
a stated rule and a seed:

1. the visible plate region is the axis-aligned box of the plate points (board-frame x, y);
2. its four corners are inset by ``inset`` (default 10 %) of the box size;
3. three of the four corners are chosen with the seeded generator (a person does not always
   pick the same three);
4. each aim point is jittered by a normal of ``jitter`` (default 4 %) of the box size per axis
   (the click is not exactly where the person aims);
5. the measured plate point nearest each aim is taken, with its full measured noise: a single
   point, not a mean.

The same seed gives the same aim points in the board frame for every acquisition — as the same
person picking the same spots would — so results are reproducible.

Once per run, as the thesis did it: the thesis read its three points off the *first* acquisition
only and applied the one plane (and so the one rotation) to every acquisition of the run (§3.4:
"we consider only the first acquisition as reference for the identification of the three
points ... the rotations transformations are performed on all the acquired data"). A
:class:`PlatePick` is that stored pick: the three picked points in the camera frame, the seed and
the acquisition they came from. :func:`metrology.assess` given ``plate_pick=`` uses its plane for
the tilt instead of picking again, and :func:`metrology.assess_files` makes one pick per run (on the
run's first acquisition) for method ``three_point``; ``three_point_each`` picks anew in every
acquisition (same aim points, fresh points), the per-acquisition variant. The pick's noise is then
one fixed tilt error per run — part of the run's systematic error — instead of a tilt that changes
from shot to shot and widens the range of the face means.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

__all__ = [
    "PICK_INSET",
    "PICK_JITTER",
    "PlatePick",
    "PlatePickError",
    "pick_plate_points",
    "picks_from_json",
    "picks_to_json",
]

#: Corner inset of the aim points, as a share of the visible plate box (a person stays off the edge).
PICK_INSET = 0.10
#: Standard deviation of the click around the aim point, as a share of the visible plate box.
PICK_JITTER = 0.04


class PlatePickError(ValueError):
    """Too few plate points, or a degenerate plate region, to pick three separated points."""


@dataclass(frozen=True)
class PlatePick:
    """Three picked plate points, stored to be reused for every acquisition of a run.

    Attributes
    ----------
    points_camera_mm : ndarray, shape (3, 3)
        The three single measured points, camera frame, mm (rows A, B, C of seed 001 eq. 3.2).
    seed : int
        The pick's seed (:func:`pick_plate_points`).
    source : str
        The acquisition the points were read from (the run's first).
    """

    points_camera_mm: np.ndarray
    seed: int = 0
    source: str = ""

    def __post_init__(self) -> None:
        p = np.asarray(self.points_camera_mm, dtype=np.float64)
        if p.shape != (3, 3) or not np.isfinite(p).all():
            raise PlatePickError(f"points_camera_mm: expected 3 finite points of shape (3, 3), got {p.shape}")
        c = p - p.mean(axis=0)
        n = np.cross(c[1] - c[0], c[2] - c[0])
        if float(np.linalg.norm(n)) <= 1e-9 * max(float(np.abs(c).max()), 1e-300) ** 2:
            raise PlatePickError("points_camera_mm: the three picked points are collinear; no plane")
        object.__setattr__(self, "points_camera_mm", p)

    @property
    def normal_camera(self) -> np.ndarray:
        """Unit normal of the plane through the three points (eq. 3.2), camera frame, pointing at the camera."""
        p = self.points_camera_mm
        n = np.cross(p[1] - p[0], p[2] - p[0])
        n = n / np.linalg.norm(n)
        # the board faces the camera (origin): orient the normal towards it, as "+z" of the board frame is
        return -n if float(n @ p.mean(axis=0)) > 0 else n

    def to_dict(self) -> dict:
        """JSON-ready form (``points_camera_mm`` as nested lists)."""
        return {"points_camera_mm": self.points_camera_mm.tolist(), "seed": int(self.seed), "source": str(self.source)}

    @classmethod
    def from_dict(cls, data: dict) -> PlatePick:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                np.asarray(data["points_camera_mm"], dtype=np.float64),
                int(data.get("seed", 0)),
                str(data.get("source", "")),
            )
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, PlatePickError):
                raise
            raise PlatePickError(f"plate pick: expected points_camera_mm (3 x 3), seed, source; {exc}") from None


def pick_plate_points(xy_mm, *, seed: int = 0, inset: float = PICK_INSET, jitter: float = PICK_JITTER) -> np.ndarray:
    """Indices of three well-separated single points of the visible base plate.

    Parameters
    ----------
    xy_mm : array_like, shape (N, 2)
        Board-frame x, y of the plate points, mm.
    seed : int, default 0
        Seed of the pick (which three corners, the click jitter).
    inset : float, default :data:`PICK_INSET`
        Corner inset as a share of the box size, in [0, 0.5).
    jitter : float, default :data:`PICK_JITTER`
        Click standard deviation as a share of the box size, >= 0.

    Returns
    -------
    ndarray, shape (3,), int
        Distinct indices into ``xy_mm``.

    Raises
    ------
    PlatePickError
        Fewer than 3 points, a box narrower than 1 mm, or the picks collapse onto fewer than 3 points.
    """
    xy = np.asarray(xy_mm, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise PlatePickError(f"xy_mm: expected an array of shape (N, 2), got shape {xy.shape}")
    if xy.shape[0] < 3:
        raise PlatePickError(f"xy_mm: need at least 3 plate points to pick from, got {xy.shape[0]}")
    if not (0.0 <= float(inset) < 0.5):
        raise PlatePickError(f"inset: expected a share in [0, 0.5), got {inset!r}")
    if not (float(jitter) >= 0.0):
        raise PlatePickError(f"jitter: expected a share >= 0, got {jitter!r}")
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    size = hi - lo
    if float(size.min()) < 1.0:
        raise PlatePickError(f"xy_mm: the visible plate is narrower than 1 mm ({size.tolist()} mm); no plane")
    gen = np.random.default_rng(int(seed))
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=np.float64)
    chosen = np.sort(gen.choice(4, size=3, replace=False))
    aims = lo + (inset + (1.0 - 2.0 * inset) * corners[chosen]) * size
    aims = aims + gen.normal(0.0, float(jitter), size=(3, 2)) * size
    picked: list[int] = []
    for aim in aims:
        d2 = np.einsum("ij,ij->i", xy - aim, xy - aim)
        if picked:
            d2[picked] = np.inf
        picked.append(int(np.argmin(d2)))
    return np.asarray(picked, dtype=np.int64)


def picks_to_json(picks: dict[str, PlatePick]) -> str:
    """The picks of a batch (run key -> :class:`PlatePick`) as the text of ``plate_picks.json``.

    Parameters
    ----------
    picks : dict of str -> PlatePick
        :attr:`metrology.BatchResult.plate_picks`.
    """
    return json.dumps({"picks": [{"run": k, **p.to_dict()} for k, p in picks.items()]}, indent=2) + "\n"


def picks_from_json(text: str, *, where: str = "plate pick file") -> PlatePick:
    """The one pick of a ``plate_picks.json`` text (or of a bare :meth:`PlatePick.to_dict` object).

    Parameters
    ----------
    text : str
        The file's text.
    where : str
        The file's name, for messages.

    Raises
    ------
    PlatePickError
        Not JSON, no pick, or picks of several runs (which one to reuse is then ambiguous).
    """
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlatePickError(f"{where}: not JSON ({exc})") from None
    entries = data.get("picks") if isinstance(data, dict) and "picks" in data else [data]
    if not isinstance(entries, list) or len(entries) != 1 or not isinstance(entries[0], dict):
        n = len(entries) if isinstance(entries, list) else 0
        raise PlatePickError(f"{where}: expected exactly one pick, got {n}; keep the run's entry only")
    return PlatePick.from_dict(entries[0])
