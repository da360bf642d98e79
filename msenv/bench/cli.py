"""Command line of msenv-bench: run sections, print a Markdown table, write JSON."""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

SECTIONS = ("physics", "render")


def machine() -> dict:
    """What the figures were measured on."""
    import numba
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info if "model name" in line)
    except (OSError, StopIteration):
        pass
    return dict(cpu=cpu, cores=os.cpu_count(), python=platform.python_version(),
                numpy=numpy.__version__, numba=numba.__version__)


def _format(value) -> str:
    if isinstance(value, float):
        return f"{value:,.3g}" if abs(value) < 1000 else f"{value:,.0f}"
    return str(value)


def markdown(rows: list[dict]) -> str:
    """Rows as a Markdown table over the union of their keys."""
    keys = []
    for row in rows:
        keys += [key for key in row if key not in keys]
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        lines.append("| " + " | ".join(_format(row.get(key, "")) for key in keys) + " |")
    return "\n".join(lines)


def main(argv=None) -> None:
    """msenv-bench [section] [--quick] [--out DIR]."""
    parser = argparse.ArgumentParser(prog="msenv-bench", description=__doc__)
    parser.add_argument("section", nargs="?", default="all", choices=SECTIONS + ("all",))
    parser.add_argument("--quick", action="store_true", help="fewer, shorter repeats (< 1 min)")
    parser.add_argument("--out", type=Path, default=Path("bench-results"),
                        help="folder for the JSON file")
    args = parser.parse_args(argv)
    sections = SECTIONS if args.section == "all" else (args.section,)
    rows = []
    for section in sections:
        module = __import__(f"msenv.bench.{section}", fromlist=["run"])
        rows += module.run(quick=args.quick)
    info = machine()
    print(f"machine: {info}\n")
    print(markdown(rows))
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"bench-{args.section}{'-quick' if args.quick else ''}.json"
    path.write_text(json.dumps(dict(machine=info, rows=rows), indent=2))
    print(f"\nwrote {path}")
