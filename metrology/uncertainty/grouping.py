"""The points of a cloud grouped by label, once: counts, members and per-group subsamples.

Every term of the budget works per face (and on the plate): the counts, a random subsample of
each face for the noise, of the plate for the datum, of faces and plate for the calibration's
callback. Scanning the whole cloud's labels once per term cost more than the terms themselves
(three to four passes over a million labels); :class:`LabelIndex` makes one counting sort of the
labels (a compiled two-pass kernel, parallel over chunks of the labels, when numba is there; a
stable radix argsort otherwise) and answers every later question from the sorted members in time
proportional to the answer.
A subsample of every group is one compiled pass too (Floyd's algorithm per group, on uniforms
drawn from the caller's generator): numpy has no batched "m of n without replacement" over many
groups, and one ``Generator`` call per group cost more than the noise term's arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from _plenometry import as_generator

from .types import UncertaintyError

__all__ = ["LabelIndex", "grouped_subsample", "label_index"]

_KERNEL: list = []
_DRAW_KERNEL: list = []


def _compiled(store: list, build):
    """``build(numba)`` once, kept in ``store``; None where numba is not installed (numpy paths run)."""
    if not store:
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is optional
            store.append(None)
        else:
            store.append(build(numba))
    return store[0]


def _counting_sort_kernel():
    """numba counting sort ``(labels (N,) int, low, n_groups, n_chunks) -> (order (N,) i8, offsets (G+1,) i8)``, or None."""
    return _compiled(_KERNEL, _build_counting_sort)


def _build_counting_sort(numba):
    @numba.njit(cache=True, nogil=True, parallel=True)
    def kernel(labels, low, n_groups, n_chunks):
        # chunks counted and scattered in parallel; chunk c's members of a group precede chunk c+1's,
        # so every group stays in ascending point order
        n = labels.size
        counts = np.zeros((n_chunks, n_groups), dtype=np.int64)
        for c in numba.prange(n_chunks):
            for i in range(c * n // n_chunks, (c + 1) * n // n_chunks):
                counts[c, labels[i] - low] += 1
        offsets = np.zeros(n_groups + 1, dtype=np.int64)
        start = np.empty((n_chunks, n_groups), dtype=np.int64)
        running = 0
        for g in range(n_groups):
            offsets[g] = running
            for c in range(n_chunks):
                start[c, g] = running
                running += counts[c, g]
        offsets[n_groups] = running
        order = np.empty(n, dtype=np.int64)
        for c in numba.prange(n_chunks):
            fill = start[c].copy()
            for i in range(c * n // n_chunks, (c + 1) * n // n_chunks):
                g = labels[i] - low
                order[fill[g]] = i
                fill[g] += 1
        return order, offsets

    return kernel


def _floyd_kernel():
    """numba ``(order, offsets, groups, m, uniforms) -> (indices, group of each)`` or None.

    For every group ``g`` of ``groups`` (ascending): all of its members when it has at most
    ``m``, else a uniform m-subset by Floyd's algorithm (``uniforms`` holds m values in [0, 1)
    per such group, in order), returned in ascending member order.
    """
    return _compiled(_DRAW_KERNEL, _build_floyd)


def _build_floyd(numba):
    @numba.njit(cache=True, nogil=True)
    def kernel(order, offsets, groups, m, uniforms):
        total = 0
        for g in groups:
            total += min(offsets[g + 1] - offsets[g], m)
        out = np.empty(total, dtype=np.int64)
        lab = np.empty(total, dtype=np.int64)
        o = 0
        u = 0
        for g in groups:
            a, b = offsets[g], offsets[g + 1]
            n = b - a
            if n <= m:
                for t in range(n):
                    out[o + t] = order[a + t]
                    lab[o + t] = g
                o += n
                continue
            chosen = np.zeros(n, dtype=np.bool_)
            for j in range(n - m, n):  # Floyd: each step adds one new element, uniformly
                t = min(int(uniforms[u] * (j + 1)), j)
                u += 1
                chosen[j if chosen[t] else t] = True
            for t in range(n):
                if chosen[t]:
                    out[o] = order[a + t]
                    lab[o] = g
                    o += 1
        return out, lab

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
        groups = np.array(sorted(wanted), dtype=np.int64)
        kernel = _floyd_kernel()
        if kernel is not None and groups.size:
            sizes = self.offsets[groups + 1] - self.offsets[groups]
            uniforms = gen.random(int(m * np.count_nonzero(sizes > m)))
            idx, g_of = kernel(self.order, self.offsets, groups, m, uniforms)
            if idx.size == 0:
                raise UncertaintyError("labels: no point carries a face label")
            # one sort of (index, group) keys: the indices ascending, their groups carried along
            key = np.sort(idx * (n_groups + 1) + g_of)
            return key // (n_groups + 1), (key % (n_groups + 1) + self.low).astype(np.int32)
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
        import numba

        chunks = max(min(numba.get_num_threads(), lab.size // 100_000), 1)  # a chunk per thread, >= 1e5 labels each
        order, offsets = kernel(np.ascontiguousarray(lab), low, n_groups, chunks)
    else:
        shifted = (lab - low).astype(np.int16 if n_groups < 2**15 else np.int64)  # 16 bits: numpy's radix sort
        order = np.argsort(shifted, kind="stable").astype(np.int64)
        offsets = np.concatenate([[0], np.cumsum(np.bincount(shifted, minlength=n_groups))]).astype(np.int64)
    return LabelIndex(int(lab.size), low, order, offsets)


def grouped_subsample(index: LabelIndex, groups, max_per_group: int, rng=0) -> tuple[np.ndarray, np.ndarray]:
    """(indices, group of each) of ``min(n_g, max_per_group)`` random members of every group in ``groups``.

    Grouped: group by group in the order of ``groups`` (ascending group numbers, not labels),
    ascending within a group — the layout the variogram's pair kernel wants, without the global
    sort of :meth:`LabelIndex.draw`.

    Parameters
    ----------
    index : LabelIndex
    groups : array_like of int
        Group numbers (label − ``index.low``), ascending.
    max_per_group : int
    rng : Generator or int
    """
    gen = as_generator(rng, error=UncertaintyError)
    groups = np.asarray(groups, dtype=np.int64)
    m = int(max_per_group)
    kernel = _floyd_kernel()
    sizes = index.offsets[groups + 1] - index.offsets[groups]
    if kernel is not None:
        return kernel(index.order, index.offsets, groups, m, gen.random(int(m * np.count_nonzero(sizes > m))))
    parts = [
        index.order[a : a + n] if n <= m else index.order[a + _distinct(gen, n, m)]
        for a, n in zip(index.offsets[groups], sizes)
    ]
    return np.concatenate(parts), np.repeat(groups, [p.size for p in parts])
