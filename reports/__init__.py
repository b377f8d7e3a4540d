"""Reports: HTML accuracy report, tables, figures and 3-D renders; also home of the CLI."""

__all__: list[str] = []
