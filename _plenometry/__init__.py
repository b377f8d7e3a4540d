"""Private leaf of plenometry: the helpers every package needs, written once.

Atomic file writes (:mod:`_plenometry.files`), TOML reading and commented-table writing
(:mod:`_plenometry.toml`), JSON-able conversion (:mod:`_plenometry.jsonable`), seeded random
generators (:mod:`_plenometry.rng`), argument validators (:mod:`_plenometry.validate`) and
the PCD encoder (:mod:`_plenometry.pcd`).

It may import only the standard library and numpy (tomli-w where TOML is written); no package
of the suite imports into it. The leading underscore marks it as internal: its names may change
between versions without notice.
"""

import os

# numba picks its threading layer at the first parallel kernel: TBB first, and the TBB that
# open3d bundles is too old, so every process that loaded open3d printed a NumbaWarning before
# falling back to OpenMP. Ask for OpenMP first (read when numba is imported; a user's own
# setting wins).
os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", "omp tbb workqueue")

from _plenometry.files import EmptyOutputError, atomic_output, atomic_write_bytes, sha256_file
from _plenometry.jsonable import jsonable
from _plenometry.pcd import pcd_bytes, pcd_header
from _plenometry.rng import as_generator
from _plenometry.toml import read_toml_table, toml_table_string, toml_value
from _plenometry.validate import check_number

__all__ = [
    "EmptyOutputError",
    "as_generator",
    "atomic_output",
    "atomic_write_bytes",
    "check_number",
    "jsonable",
    "pcd_bytes",
    "pcd_header",
    "read_toml_table",
    "sha256_file",
    "toml_table_string",
    "toml_value",
]
