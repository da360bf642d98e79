"""Render section: frames per second of the Renderer at 480 x 480 against a naive mplot3d redraw."""

from __future__ import annotations

import itertools

import numpy as np

from msenv.bench.timing import interleaved
from msenv.physics import Body, PhysicsParams, Simulator
from msenv.render.renderer import (FACE, FLOOR, SHADOW, SPRING_TYPE_COLORS, Renderer,
                                   canvas_rgb)

SIZE = 480
FRAMES = 24  # a short fall, cycled, so that every frame shows a new state


def falling_states(resolution: int) -> list[np.ndarray]:
    """FRAMES (N, 3) positions in m of a cube falling from 1 m, one per 1/25 s."""
    body = Body.cube(resolution=resolution).translated((-0.5, 1.0, -0.5))
    sim = Simulator(body, PhysicsParams())
    states = []
    for _ in range(FRAMES):
        states.append(sim.x[0].copy())
        sim.step(40)
    return states


def naive_frame(body: Body, positions: np.ndarray, style: str,
                lighting: Renderer | None = None) -> np.ndarray:
    """One frame the naive way: a new figure with 3-D axes, the scene plotted, drawn, read back.

    The shaded view uses the light, ambient and diffuse terms of `lighting` (a Renderer).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    figure = Figure(figsize=(SIZE / 100, SIZE / 100), dpi=100)
    canvas = FigureCanvasAgg(figure)
    axes = figure.add_subplot(projection="3d")
    # mplot3d's z is up; msenv's y is up.
    xzy = positions[:, [0, 2, 1]]
    centre = positions.mean(axis=0)
    floor = np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]]) + (centre[0], centre[2], 0)
    axes.add_collection3d(Poly3DCollection([floor], facecolors=[FLOOR]))
    shadow = xzy.copy()
    shadow[:, 2] = 0.0
    axes.add_collection3d(Poly3DCollection(shadow[body.faces], facecolors=[SHADOW]))
    if style == "shaded":
        quads = positions[body.faces]
        normals = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        lighting = Renderer(body) if lighting is None else lighting
        intensity = lighting.ambient + lighting.diffuse * np.maximum(normals @ lighting._light, 0.0)
        axes.add_collection3d(Poly3DCollection(xzy[body.faces],
                                               facecolors=np.clip(np.outer(intensity, FACE), 0, 1)))
    axes.add_collection3d(Line3DCollection(xzy[body.springs],
                                           colors=SPRING_TYPE_COLORS[body.spring_types]))
    axes.scatter(xzy[:, 0], xzy[:, 1], xzy[:, 2], color="k", s=20)
    axes.set_xlim(centre[0] - 1.5, centre[0] + 1.5)
    axes.set_ylim(centre[2] - 1.5, centre[2] + 1.5)
    axes.set_zlim(0.0, 3.0)
    canvas.draw()
    return canvas_rgb(canvas)


def _frame_runner(draw, states):
    """(run, work) drawing the states in turn, one frame per call."""
    draw(states[0])  # first-frame costs (fonts, caches) outside the timing
    frames = itertools.cycle(states)
    return (lambda: draw(next(frames))), 1.0


def run(quick: bool = False) -> list[dict]:
    """All rows of the render section."""
    repeats, min_seconds = (3, 0.3) if quick else (5, 1.0)
    rows = []
    for resolution in (1, 4):
        body = Body.cube(resolution=resolution)
        states = falling_states(resolution)
        for style in ("springs", "shaded"):
            renderer = Renderer(body, width=SIZE, height=SIZE, style=style)
            rates = interleaved({
                "msenv": _frame_runner(renderer.render, states),
                "mplot3d": _frame_runner(lambda x: naive_frame(body, x, style, renderer), states),
            }, repeats, min_seconds)
            fps, naive = rates["msenv"], rates["mplot3d"]
            rows.append(dict(section="render", name=f"msenv Renderer, {style} view",
                             resolution=resolution, style=style, size=f"{SIZE}x{SIZE}",
                             fps=fps, mplot3d_fps=naive, ratio_to_mplot3d=fps / naive))
    return rows
