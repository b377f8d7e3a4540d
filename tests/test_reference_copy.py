"""The vendored reference data is a verbatim copy of ../shared/reference (when that exists)."""

from __future__ import annotations

import hashlib

import pytest

from tests.conftest import SHARED_REFERENCE_DIR, VENDORED_REFERENCE_DIR


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_vendored_nist_sets_are_complete():
    names = sorted(p.name for p in (VENDORED_REFERENCE_DIR / "nist-l2-planes").iterdir())
    # four sets, each a data file and a fit file (shared/reference/README.md)
    assert names == sorted(f"{s}.{e}" for s in ("pla7", "pla8", "pla22", "pla26") for e in ("ds", "fit"))


@pytest.mark.skipif(not SHARED_REFERENCE_DIR.is_dir(), reason="../shared/reference not beside this clone")
def test_vendored_copy_equals_shared_reference():
    shared = sorted(p.relative_to(SHARED_REFERENCE_DIR) for p in SHARED_REFERENCE_DIR.rglob("*") if p.is_file())
    for rel in shared:
        assert _digest(VENDORED_REFERENCE_DIR / rel) == _digest(SHARED_REFERENCE_DIR / rel), rel
