"""CLI command groups; each module defines ``register(app)`` (see :mod:`reports.cli`)."""
