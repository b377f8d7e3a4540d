"""numba and its CPU target, made ready in the workers' fork server (imported there only).

Every worker process paid numba twice before its first compiled kernel ran: ``import numba``
(0.36 s on the 2.0 GHz machine) and the CPU target's first set-up, which loads its lowering
registries (0.48 s, ``BaseContext.refresh``); a cached kernel then loads in 10-30 ms. The demo
forks six workers, so it was ~5 CPU-s. Done once in the server, every fork inherits it.
This compiles and runs nothing: no kernel, no threading layer (numba starts one only for a
parallel kernel), so the children start as clean as before (:mod:`_plenometry.processes`).
"""

from __future__ import annotations

__all__ = ["ready"]


def _prepare() -> bool:
    try:
        import numba  # noqa: F401
        from numba.core.registry import cpu_target

        cpu_target.target_context.refresh()
    except Exception:  # noqa: BLE001 - numba missing or its layout changed: workers set it up themselves
        return False
    return True


#: True when numba's CPU target was set up by this import
ready = _prepare()
