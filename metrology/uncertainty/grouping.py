"""The points of a cloud grouped by label, once: counts, members and per-group subsamples.

Every term of the budget works per face (and on the plate): the counts, a random subsample of
each face for the noise, of the plate for the datum, of faces and plate for the calibration's
callback. Scanning the whole cloud's labels once per term cost more than the terms themselves
(three to four passes over a million labels); :class:`LabelIndex` makes one counting sort of the
labels (a compiled two-pass kernel when numba is there, a stable radix argsort otherwise) and
answers every later question from the sorted members in time proportional to the answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from _plenometry import as_generator

from .types import UncertaintyError

__all__ = ["LabelIndex", "label_index"]

_KERNEL: list = []


def _counting_sort_kernel():
    """numba counting sort ``(labels (N,) int, low, n_groups) -> (order (N,) i8, offsets (G+1,) i8)``, or None."""
    if _KERNEL:
        return _KERNEL[0]
    try:
        import numba
    except ImportError:  # pragma: no cover - numba is optional
        _KERNEL.append(None)
        return None

    @numba.njit(cache=True, nogil=True)
    def kernel(labels, low, n_groups):
        offsets = np.zeros(n_groups + 1, dtype=np.int64)
        for i in range(labels.size):
            offsets[labels[i] - low + 1] += 1
        for g in range(n_groups):
            offsets[g + 1] += offsets[g]
        fill = offsets[:-1].copy()
        order = np.empty(labels.size, dtype=np.int64)
        for i in range(labels.size):
            g = labels[i] - low
            order[fill[g]] = i
            fill[g] += 1
        return order, offsets

    _KERNEL.append(kernel)
    return kernel


def _distinct(gen: np.random.Generator, n: int, m: int) -> np.ndarray:
    """A uniformly random m-subset of range(n), in O(m) (``Generator.choice(replace=False)`` is O(n)).

    The distinct values of iid uniform draws are, given their number k, a uniform k-subset; m of
    them drawn at random are a uniform m-subset. Falls back to ``choice`` when duplicates would
    be common (m > n / 4) or the draws ran short.
    """
    if 4 * m <= n:
        a = np.sort(gen.integers(0, n, size=m + m * m // n + 16))
        distinct = a[np.concatenate(([True], a[1:] != a[:-1]))]
        if distinct.size >= m:
            return distinct if distinct.size == m else distinct[gen.choice(distinct.size, size=m, replace=False)]
    return gen.choice(n, size=m, replace=False)


@dataclass(frozen=True)
class LabelIndex:
    """Points grouped by label (build it with :func:`label_index`).

    Attributes
    ----------
    n_points : int
        Length of the labels it was built from.
    low : int
        Smallest label (or 0): group ``g`` holds label ``g + low``.
    order : ndarray of int64 (N,)
        Point indices grouped by label, ascending within a group.
    offsets : ndarray of int64 (G + 1,)
        Group ``g`` is ``order[offsets[g]:offsets[g + 1]]``.
    """

    n_points: int
    low: int
    order: np.ndarray
    offsets: np.ndarray

    def count(self, label: int) -> int:
        """Points carrying ``label`` (0 for a label not present)."""
        g = int(label) - self.low
        if g < 0 or g + 1 >= self.offsets.size:
            return 0
        return int(self.offsets[g + 1] - self.offsets[g])

    def members(self, label: int) -> np.ndarray:
        """Indices (ascending) of the points carrying ``label``."""
        g = int(label) - self.low
        if g < 0 or g + 1 >= self.offsets.size:
            return np.empty(0, dtype=np.int64)
        return self.order[self.offsets[g] : self.offsets[g + 1]]

    def labels(self) -> np.ndarray:
        """The labels (N,) int32 the index was built from (one pass; for the rare caller that needs them)."""
        out = np.empty(self.n_points, dtype=np.int32)
        for g in range(self.offsets.size - 1):
            out[self.order[self.offsets[g] : self.offsets[g + 1]]] = g + self.low
        return out

    def face_counts(self, n_faces: int) -> np.ndarray:
        """Points per label 0 … ``n_faces`` − 1 (int64)."""
        return np.array([self.count(f) for f in range(int(n_faces))], dtype=np.int64)

    def subsample(self, max_per_label: int, *, rng=0, keep=None) -> np.ndarray:
        """Sorted indices of a random subsample: ``min(n_g, max_per_label)`` points of every label ≥ 0
        and of every label in ``keep``, drawn without replacement (:meth:`draw` without the labels).

        Parameters
        ----------
        max_per_label : int
            Points kept per label (>= 3).
        rng : Generator or int
        keep : sequence of int, optional
            Negative labels kept as groups too (e.g. the plate label -2).
        """
        return self.draw(max_per_label, rng=rng, keep=keep)[0]

    def draw(self, max_per_label: int, *, rng=0, keep=None) -> tuple[np.ndarray, np.ndarray]:
        """(sorted indices, their labels) of the subsample of :meth:`subsample`.

        Parameters
        ----------
        max_per_label : int
            Points kept per label (>= 3).
        rng : Generator or int
        keep : sequence of int, optional
            Negative labels kept as groups too.
        """
        m = int(max_per_label)
        if m < 3:
            raise UncertaintyError(f"max_per_label: expected an integer >= 3, got {max_per_label!r}")
        gen = as_generator(rng, error=UncertaintyError)
        n_groups = self.offsets.size - 1
        wanted = {g for g in range(n_groups) if g + self.low >= 0}
        wanted |= {int(k) - self.low for k in keep or () if 0 <= int(k) - self.low < n_groups}
        parts, labs = [], []
        for g in sorted(wanted):
            a, b = int(self.offsets[g]), int(self.offsets[g + 1])
            if b - a <= m:
                parts.append(self.order[a:b])
            else:
                parts.append(self.order[a + _distinct(gen, b - a, m)])
            labs.append(np.full(parts[-1].size, g + self.low, dtype=np.int32))
        if not parts or sum(p.size for p in parts) == 0:
            raise UncertaintyError("labels: no point carries a face label")
        idx, lab = np.concatenate(parts), np.concatenate(labs)
        o = np.argsort(idx)  # indices are distinct: no stable sort needed
        return idx[o], lab[o]


def label_index(labels) -> LabelIndex:
    """Group the points of a cloud by label (one counting sort).

    Parameters
    ----------
    labels : array_like of int (N,) or LabelIndex
        Face index per point (negative for plate / none); a :class:`LabelIndex` is returned as is.
    """
    if isinstance(labels, LabelIndex):
        return labels
    lab = np.asarray(labels)
    if lab.ndim != 1 or not np.issubdtype(lab.dtype, np.integer):
        raise UncertaintyError(f"labels: expected a 1-D integer array, got {lab.dtype} of shape {lab.shape}")
    if lab.size == 0:
        return LabelIndex(0, 0, np.empty(0, dtype=np.int64), np.zeros(1, dtype=np.int64))
    low = int(min(int(lab.min()), 0))
    high = int(lab.max())
    n_groups = high - low + 1
    kernel = _counting_sort_kernel()
    if kernel is not None:
        order, offsets = kernel(np.ascontiguousarray(lab), low, n_groups)
    else:
        shifted = (lab - low).astype(np.int16 if n_groups < 2**15 else np.int64)  # 16 bits: numpy's radix sort
        order = np.argsort(shifted, kind="stable").astype(np.int64)
        offsets = np.concatenate([[0], np.cumsum(np.bincount(shifted, minlength=n_groups))]).astype(np.int64)
    return LabelIndex(int(lab.size), low, order, offsets)
