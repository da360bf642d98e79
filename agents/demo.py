"""The README's main job: drop a cube on the floor and plot its centroid height."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator


def drop_cube(height: float = 1.0, duration: float = 3.0, integrator: str = "semi-implicit"):
    """Times (T,) s and centroid heights (T,) m of a unit cube released at `height`."""
    sim = Simulator(Body.cube().translated((0.0, height, 0.0)), PhysicsParams(integrator=integrator))
    substeps = 10
    times, heights = [0.0], [sim.centroid()[0, 1]]
    for _ in range(round(duration / (sim.params.dt * substeps))):
        sim.step(substeps)
        times.append(sim.time[0])
        heights.append(sim.centroid()[0, 1])
    return np.array(times), np.array(heights)


def main(argv=None) -> None:
    """Write the drop plot to --out (default runs/demo/drop.png) and print the settled height."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("runs/demo"))
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    figure, axes = plt.subplots(figsize=(6, 3.5))
    for integrator in ("semi-implicit", "rk4", "implicit"):
        times, heights = drop_cube(integrator=integrator)
        axes.plot(times, heights, label=integrator)
        print(f"{integrator:>13}: centroid settles at {heights[-1]:.4f} m")
    axes.set_xlabel("time (s)")
    axes.set_ylabel("centroid height (m)")
    axes.set_title("A unit cube dropped from 1 m")
    axes.legend()
    figure.tight_layout()
    path = args.out / "drop.png"
    figure.savefig(path, dpi=100)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
