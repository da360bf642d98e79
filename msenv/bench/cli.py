"""Command line of msenv-bench: run sections, print Markdown tables, write JSON (and a figure)."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import time
from pathlib import Path

SECTIONS = ("physics", "envs", "render", "train")
"""the sections of `msenv-bench all`"""
EXTRA_SECTIONS = ("rllib",)
"""sections run only by name: rllib starts a local Ray instance (and needs msenv[rllib])"""
FIGURE = Path("docs/scaling.png")
"""where the physics section's scaling picture goes by default (relative to the working folder)"""

# Packages whose versions go into the machine info when they can be imported.
_OPTIONAL = ("mujoco", "torch", "gymnasium", "stable_baselines3", "matplotlib", "ray")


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
    info = dict(cpu=cpu, cores=os.cpu_count(), python=platform.python_version(),
                numpy=numpy.__version__, numba=numba.__version__,
                numba_threads=numba.get_num_threads())
    load = load_average()  # other work on the machine distorts every figure: record it
    if load is not None:
        info["load_average_1min"] = load
    for name in _OPTIONAL:
        try:
            module = importlib.import_module(name)
        except Exception:  # noqa: BLE001 - not installed, or broken: leave it out
            continue
        info[name] = module.__version__
        if name == "torch":
            info["torch_threads"] = module.get_num_threads()
    return info


def load_average() -> float | None:
    """The 1-minute load average, or None where the platform has none."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _format(value) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return f"{value:,.3g}" if abs(value) < 1000 else f"{value:,.0f}"
    if isinstance(value, int):
        return f"{value:,}" if abs(value) >= 10000 else str(value)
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
    """msenv-bench [section] [--quick] [--out DIR] [--figure [PATH] | --no-figure]."""
    parser = argparse.ArgumentParser(prog="msenv-bench", description=__doc__)
    parser.add_argument("section", nargs="?", default="all",
                        choices=SECTIONS + EXTRA_SECTIONS + ("all",))
    parser.add_argument("--quick", action="store_true",
                        help="fewer, shorter repeats and smaller batches (all in < 1 min)")
    parser.add_argument("--out", type=Path, default=Path("bench-results"),
                        help="folder for the JSON file")
    parser.add_argument("--figure", nargs="?", type=Path, const=FIGURE, default=None,
                        help=f"write the physics scaling picture (default path {FIGURE}); "
                             "on by default without --quick")
    parser.add_argument("--no-figure", action="store_true", help="never write the picture")
    args = parser.parse_args(argv)
    sections = SECTIONS if args.section == "all" else (args.section,)
    figure = args.figure if args.figure is not None else (None if args.quick else FIGURE)
    if args.no_figure:
        figure = None

    load_at_start = load_average()
    rows, tables, seconds = [], [], {}
    for section in sections:
        module = importlib.import_module(f"msenv.bench.{section}")
        start = time.perf_counter()
        section_rows = module.run(quick=args.quick)
        seconds[section] = round(time.perf_counter() - start, 1)
        rows += section_rows
        tables.append(f"## {section}\n\n{markdown(section_rows)}")
        if section == "physics" and figure is not None:
            figure.parent.mkdir(parents=True, exist_ok=True)
            module.scaling_figure(section_rows, figure)
    info = machine()
    info["load_average_1min_at_start"] = load_at_start
    print(f"machine: {info}\n")
    print("\n\n".join(tables))
    print(f"\nseconds per section: {seconds}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"bench-{args.section}{'-quick' if args.quick else ''}.json"
    drawn = figure is not None and "physics" in sections  # only the physics section draws it
    path.write_text(json.dumps(dict(machine=info, quick=args.quick, seconds=seconds, rows=rows,
                                    figure=str(figure) if drawn else None), indent=2))
    print(f"\nwrote {path}" + (f" and {figure}" if drawn else ""))
