"""Generates the README's pictures: docs/cube_landing.gif, docs/stacking.gif, docs/viewer.png,
docs/cloth_and_hair.png and docs/hammock.gif.

Run `python -m msenv.render.figures [--out docs]`; the pictures are made, not drawn by hand.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator
from msenv.render.gif import write_gif
from msenv.render.renderer import Renderer
from msenv.render.scene import Scene

GIF_FPS = 25
GIF_SECONDS = 2.0
STACKING_BODIES = ((9, "slab"), (5, "row"), (2, "tower"), (1, "row"))
"""(attached cubes, layout) of the bodies dropped in turn in stacking.gif"""
STACKING_INTERVAL = 1.0
"""simulated seconds between two bodies of stacking.gif"""
STACKING_REST = 1.5
"""simulated seconds stacking.gif goes on after the last body"""


def cube_landing(path: Path, size: int = 320) -> Path:
    """A resolution-2 cube dropped from 1 m, shaded view, GIF_SECONDS at GIF_FPS, to `path`."""
    body = Body.cube(resolution=2).translated((-0.5, 1.0, -0.5))
    params = PhysicsParams(k_regular=800.0, k_face=800.0, k_diagonal=800.0)  # soft: it squashes
    sim = Simulator(body, params)
    renderer = Renderer(body, width=size, height=size, style="shaded", distance=4.0)
    return _simulated_gif(sim, renderer, path, GIF_FPS, GIF_SECONDS)


def _simulated_gif(sim: Simulator, renderer: Renderer, path: Path, fps: int,
                   seconds: float) -> Path:
    """`seconds` of `sim`'s first body as `renderer` draws it, at `fps`, to `path` (GIF)."""
    substeps = int(round(1.0 / (fps * sim.params.dt)))
    frames = []
    for _ in range(int(seconds * fps)):
        frames.append(renderer.render(sim.x[0]))
        sim.step(substeps)
    return write_gif(frames, path, fps=fps)


def stacking(path: Path, size: int = 320, fps: int = 20) -> Path:
    """Attached cubes of STACKING_BODIES dropped in turn onto each other, as the viewer drops
    them (`Scene`), shaded view, to `path`.

    The scene is simulated first, so that a still camera can look at the middle of the final
    stack from the distance that fits its tallest moment: the view stays as bodies appear,
    instead of following the centroid and backing off each time.
    """
    scene = Scene(seed=1)
    substeps = int(round(1.0 / (fps * scene.params.dt)))
    frames_per_body = int(round(STACKING_INTERVAL * fps))
    states = []  # (scene Body, positions) per frame
    for count, layout in STACKING_BODIES:
        scene.add(Body.attached_cubes(count, layout=layout))
        for _ in range(frames_per_body):
            states.append((scene.body, scene.positions.copy()))
            scene.step(substeps)
    for _ in range(int(round(STACKING_REST * fps))):
        states.append((scene.body, scene.positions.copy()))
        scene.step(substeps)
    final = states[-1][1]
    view = dict(width=size, height=size, elevation=25.0, look_at=final[:, [0, 2]].mean(axis=0),
                look_height=0.5 * final[:, 1].max())
    fit = Renderer(None, distance=1e-3, **view)
    distance = max(np.linalg.norm(np.subtract(*fit.camera(x)[:2])) for _, x in states)
    renderer = Renderer(None, style="shaded", distance=distance, mass_size=3.5,
                        spring_width=1.0, **view)
    frames = []
    for body, x in states:
        if body is not renderer.body:
            renderer.set_body(body)
        frames.append(renderer.render(x))
    return write_gif(frames, path, fps=fps)


def cloth_and_hair(path: Path, width: int = 480, height: int = 320) -> Path:
    """A cloth draped over a cube and a hair clamped above them, bending down, shaded view,
    as the viewer drops them (`Scene`), to `path` (PNG)."""
    from PIL import Image

    from msenv.render.viewer import THIN_MASS

    scene = Scene(seed=2)
    scene.add(Body.cube())
    scene.step(1000)
    cloth = Body.cloth(2.0, 2.0, 20, 20, bending_stiffness=0.01)
    scene.add(cloth.with_particle_masses(THIN_MASS * cloth.particle_masses))
    scene.step(1500)
    hair = Body.rope(1.0, 20, origin=(-0.5, 0.0, 0.0), bending_stiffness=0.3)
    hair = hair.with_particle_masses(np.full(hair.num_particles, THIN_MASS))
    scene.add(hair.with_pinned([0, 1]), clearance=0.5)
    scene.step(400)
    # Without the faces' springs, which would be drawn over the cloth that covers them.
    renderer = Renderer(scene.body, width=width, height=height, style="shaded", elevation=28.0,
                        look_height=0.9, show_springs_on_shaded=False)
    Image.fromarray(renderer.render(scene.positions)).save(path)
    return path


def hammock(path: Path, size: int = 320, fps: int = 20, seconds: float = 3.0) -> Path:
    """A 0.3 m cube dropped into a 1 m cloth (10 x 10 cells) held at its four corners, as in
    tests/physics/test_cloth.py, shaded view, to `path`: the cube rests on the cloth's cells."""
    cloth = Body.cloth(1.0, 1.0, 10, 10, origin=(-0.5, 1.0, -0.5)).with_pinned([0, 10, 110, 120])
    body = Body.combine(cloth, Body.cube(0.3).translated((-0.15, 1.1, -0.15)))
    params = PhysicsParams(k_regular=2e4, k_face=2e3, damping=2.0, drag=2.0)
    sim = Simulator(body, params)
    renderer = Renderer(body, width=size, height=size, style="shaded", elevation=20.0,
                        distance=2.6, look_at=(0.0, 0.0), look_height=0.8)
    return _simulated_gif(sim, renderer, path, fps, seconds)


def viewer_screenshot(path: Path) -> Path:
    """The viewer, headless, in the shaded view: four cubes, a cube landed on them, three
    attached cubes falling onto it, and a cloth and a hair, saved to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    from msenv.render.viewer import Viewer

    viewer = Viewer(style="shaded", seed=3)
    viewer.add_four_cubes()
    for _ in range(30):
        viewer.step()
    viewer.add_cube()
    for _ in range(30):
        viewer.step()
    viewer.set_attached(3, "row")
    viewer.add_attached()
    for _ in range(6):
        viewer.step()
    viewer.add_cloth()
    for _ in range(12):
        viewer.step()
    viewer.add_hair()
    for _ in range(6):
        viewer.step()
    viewer.screenshot(path)
    viewer.quit()
    return path


def main(argv=None) -> None:
    """Write cube_landing.gif, stacking.gif, viewer.png, cloth_and_hair.png and hammock.gif
    into --out (default docs/)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs"), help="folder for the pictures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for path in (cube_landing(args.out / "cube_landing.gif"),
                 stacking(args.out / "stacking.gif"),
                 viewer_screenshot(args.out / "viewer.png"),
                 cloth_and_hair(args.out / "cloth_and_hair.png"),
                 hammock(args.out / "hammock.gif")):
        print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
