"""Atomic file writes shared by the plenoptic modules (internal).

A write goes to a temporary file in the destination's directory, which then replaces the
destination with ``os.replace``, so a reader never sees a half-written file and a failed write
leaves nothing behind. Whether an existing output may be replaced is the caller's decision.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically, creating its parent directories.

    The file gets the usual permissions of a new file (``0o666`` less the umask), not the
    ``0o600`` of the temporary file.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
