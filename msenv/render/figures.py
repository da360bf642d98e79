"""Generates the README's pictures: docs/cube_landing.gif and docs/viewer.png.

Run `python -m msenv.render.figures [--out docs]`; the pictures are made, not drawn by hand.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.render.gif import write_gif
from msenv.render.renderer import Renderer

GIF_FPS = 25
GIF_SECONDS = 2.0


def cube_landing(path: Path, size: int = 320) -> Path:
    """A resolution-2 cube dropped from 1 m, shaded view, GIF_SECONDS at GIF_FPS, to `path`."""
    body = Body.cube(resolution=2).translated((-0.5, 1.0, -0.5))
    params = PhysicsParams(k_regular=800.0, k_face=800.0, k_diagonal=800.0)  # soft: it squashes
    sim = Simulator(body, params)
    renderer = Renderer(body, width=size, height=size, style="shaded", distance=4.0)
    substeps = int(round(1.0 / (GIF_FPS * params.dt)))
    frames = []
    for _ in range(int(GIF_SECONDS * GIF_FPS)):
        frames.append(renderer.render(sim.x[0]))
        sim.step(substeps)
    return write_gif(frames, path, fps=GIF_FPS)


def viewer_screenshot(path: Path) -> Path:
    """The viewer, headless, with a few bodies landing in the shaded view, saved to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    from msenv.render.viewer import Viewer

    viewer = Viewer(style="shaded", seed=3)
    viewer.add_cube()
    viewer.add_four_cubes()
    for _ in range(15):
        viewer.step()
    viewer.add_cube()
    for _ in range(12):
        viewer.step()
    viewer.screenshot(path)
    viewer.quit()
    return path


def main(argv=None) -> None:
    """Write cube_landing.gif and viewer.png into --out (default docs/)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder for the pictures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for path in (cube_landing(args.out / "cube_landing.gif"),
                 viewer_screenshot(args.out / "viewer.png")):
        print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
