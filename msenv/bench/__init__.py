"""msenv-bench: throughput figures measured side by side, printed as Markdown and JSON."""

from msenv.bench.cli import main

__all__ = ["main"]
