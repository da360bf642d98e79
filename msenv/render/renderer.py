"""Fast off-screen frames of a mass-spring body: one persistent matplotlib Agg figure, no display.

The scene is projected by a small perspective camera written with numpy and drawn as a handful of
2-D collections placed in pixel coordinates (no Axes, no mplot3d), whose data is replaced every
frame: the floor, its grid, the body's shadow, the shaded faces (a cloth's surface among them),
a rope's thick line, the springs and the masses, and (when a task has one) a dashed outline of
the target height or a target point's marker.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import (CircleCollection, LineCollection, PathCollection,
                                    PolyCollection)
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.path import Path
from matplotlib.textpath import TextPath
from matplotlib.transforms import IdentityTransform

from msenv.physics import Body
from msenv.physics.params import check_integer, check_range

__all__ = ["Renderer", "STYLES", "SPRING_COLORINGS", "strain_colors", "tile_frames"]

STYLES = ("springs", "shaded")
"""view styles: the seed's mass-spring view, and lit outer faces (optionally with springs on top)"""
SPRING_COLORINGS = ("type", "strain")
"""what the spring colours show: their SpringType, or their strain (blue compressed, red stretched)"""

SKY = to_rgb("#e6edf3")
FLOOR = to_rgb("#cdc8bc")
GRID = to_rgb("#b3ad9f")
SHADOW = to_rgb("#9d978a")
FACE = to_rgb("#e5813a")
CLOTH = to_rgb("#4a9fd8")
"""a cloth's surface, lit from either side: a blue no spring colour or background is near"""
WIREFRAME_SHADE = 0.6
"""a cloth's wireframe (its triangles' edges) is its surface's colour darkened by this factor"""
ROPE = to_rgb("#8a5a2b")
"""a rope's (or hair's) line"""
MASS = to_rgb("#1d2330")
TARGET = to_rgb("#b0259f")
"""the target-height outline and its label: a magenta found nowhere else in the scene"""
# Indexed by SpringType: REGULAR, FACE, DIAGONAL.
SPRING_TYPE_COLORS = np.array([to_rgb("#1f4e9c"), to_rgb("#2a9d5c"), to_rgb("#c0392b")])

_NEAR = 0.05  # m: the camera's near plane; floor geometry closer than this is clipped away
_FLOOR_EXTENT = 40.0  # m: half-width of the floor square around the camera's look-at point
_GRID_EXTENT = 6.0  # m: half-width of the drawn grid around the look-at point
_GRID_SPACING = 0.5  # m
_STRAIN_LEVELS = 8  # strain colours per sign: strains are binned so that each bin is one path
_FIT_MARGIN = 1.15  # the body's bounding sphere fills at most 1 / margin of the field of view
_TARGET_MARGIN = 0.25  # the target outline reaches this fraction of the footprint's size past it
_TARGET_LABEL_GAP = 4.0  # pixels between the target outline and its label
_TARGET_LABEL_SIZE = 11.0  # pixels: the label's font size (8 points at the figure's 100 dpi)
_TARGET_MARKER = 7.0  # pixels: half the span of the target point's cross
# The four edges and two diagonals of a quad face, as corner pairs.
_QUAD_PAIRS = np.array([(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)])


def canvas_rgb(canvas) -> np.ndarray:
    """The (H, W, 3) uint8 image of a drawn Agg canvas (a copy)."""
    rgba = np.asarray(canvas.buffer_rgba())
    # Copied plane by plane and stacked: a copy of the strided rgba[..., :3] view goes pixel by
    # pixel, and reading the frame back is a large part of drawing it.
    return np.stack([rgba[..., 0], rgba[..., 1], rgba[..., 2]], axis=-1)


def _check_choice(name: str, value, choices) -> str:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _check_positive(name: str, value) -> float:
    return check_range(name, value, 0.0, math.inf, low_inclusive=False)


class Renderer:
    """Draws one body (or an empty scene) to (H, W, 3) uint8 frames, reusing one Agg figure.

    Arguments:
        body: the `Body` whose topology is drawn (springs, faces); None for an empty scene.
        width, height: frame size in pixels.
        style: "springs" (masses as dots, springs as lines) or "shaded" (lit outer faces).
        spring_colors: "type" (by SpringType) or "strain" (blue compressed, red stretched).
        mass_size: diameter of a mass in points at the camera's nominal distance.
        spring_width: line width of a spring in points.
        strand_width: line width of a rope's (`Body.strands`) line in points, in both views.
        show_springs_on_shaded: in the shaded view, draw the springs and masses of the visible
            faces on top of them.
        strain_range: strain drawn at full colour in the "strain" colouring.
        azimuth, elevation: camera direction from its look-at point in degrees (elevation above
            the floor).
        distance: nominal camera distance from its look-at point in m; it backs off when the
            body (or the target outline) would leave the view.
        fov: vertical field of view in degrees.
        look_height: height in m the camera looks at; it follows the body's centroid in x and z
            only, so a falling body moves down the image.
        look_at: None (follow the centroid), or the fixed (x, z) in m the camera looks at (at
            look_height): a still view of a scene whose bodies come and go.
        light: (3,) direction towards the light (normalized here).
        ambient, diffuse: Lambertian shading, intensity = ambient + diffuse * max(0, n . light);
            a cloth's triangles (`Body.surface_triangles`) are lit from both sides,
            ambient + diffuse * |n . light|, edged darker (its wireframe), and drawn in both
            views (under the springs and masses in the springs view).

    Identical positions (and target heights and points) give identical frames: the camera is a
    function of them alone.
    """

    def __init__(self, body: Body | None, width: int = 480, height: int = 480,
                 style: str = "springs", spring_colors: str = "type", mass_size: float = 6.0,
                 spring_width: float = 1.5, strand_width: float = 4.0,
                 show_springs_on_shaded: bool = True,
                 strain_range: float = 0.2, azimuth: float = 35.0, elevation: float = 22.0,
                 distance: float = 4.5, fov: float = 45.0, look_height: float = 0.6,
                 look_at=None,
                 light=(0.6, 1.0, 0.8), ambient: float = 0.45, diffuse: float = 0.6):
        self.width = check_integer("width", width, 16)
        self.height = check_integer("height", height, 16)
        self.style = style
        self.spring_colors = spring_colors
        self.mass_size = mass_size
        self.spring_width = spring_width
        self.strand_width = strand_width
        self.show_springs_on_shaded = bool(show_springs_on_shaded)
        self.strain_range = _check_positive("strain_range", strain_range)
        self.distance = _check_positive("distance", distance)
        if not 1.0 <= fov <= 170.0:
            raise ValueError(f"fov must be in [1, 170] degrees, got {fov!r}")
        self._tan_half_fov = math.tan(math.radians(fov) / 2.0)
        # Horizontal and vertical half-angles differ on a non-square frame; fit to the narrower.
        self._fit_sin = math.sin(math.atan(self._tan_half_fov * min(1.0, width / height)))
        azimuth, elevation = math.radians(azimuth), math.radians(elevation)
        self._view_direction = np.array([math.cos(elevation) * math.sin(azimuth),
                                         math.sin(elevation),
                                         math.cos(elevation) * math.cos(azimuth)])
        self.look_height = float(look_height)
        if look_at is not None:
            try:
                point = np.array(look_at, dtype=np.float64)
            except (TypeError, ValueError):
                point = np.zeros(0)
            if point.shape != (2,) or not np.isfinite(point).all():
                raise ValueError(f"look_at must be None or a finite (x, z) pair in m, "
                                 f"got {look_at!r}")
            look_at = point
        self.look_at = look_at
        light = np.asarray(light, dtype=np.float64)
        if light.shape != (3,) or light[1] <= 0:
            raise ValueError(f"light must be a (3,) direction pointing up (y > 0), got {light!r}")
        self._light = light / np.linalg.norm(light)
        self.ambient, self.diffuse = float(ambient), float(diffuse)

        self.figure = Figure(figsize=(self.width / 100.0, self.height / 100.0), dpi=100,
                             facecolor=SKY)
        self.canvas = FigureCanvasAgg(self.figure)
        pixels = dict(transform=IdentityTransform())
        self._floor = PolyCollection([], facecolors=[FLOOR], edgecolors="none",
                                     antialiased=False, zorder=0, **pixels)
        self._grid = LineCollection([], colors=[GRID], linewidths=0.8, antialiased=False,
                                    zorder=1, **pixels)
        # Not antialiased, so that neighbouring shadow quads leave no seams.
        self._shadow = PolyCollection([], facecolors=[SHADOW], edgecolors="none",
                                      antialiased=False, zorder=2, **pixels)
        self._faces = PolyCollection([], linewidths=0.5, zorder=3, **pixels)
        # A rope's shadow and line: each one NaN-broken path, with round joins so that its
        # bends show no notches.
        line = dict(capstyle="round", joinstyle="round", **pixels)
        self._strand_shadow = LineCollection([], colors=[SHADOW], antialiased=False, zorder=2,
                                             **line)
        self._strands = LineCollection([], colors=[ROPE], zorder=3.5, **line)
        self._springs = LineCollection([], zorder=4, **pixels)
        self._masses = CircleCollection([], facecolors=[MASS], edgecolors="none", zorder=5,
                                        offsets=np.zeros((0, 2)), offset_transform=IdentityTransform())
        # The target outline's edges behind the body are drawn under it, the others over it.
        target_line = dict(colors=[TARGET], linewidths=1.5, linestyles="--", visible=False)
        self._target_behind = LineCollection([], zorder=2.5, **target_line, **pixels)
        self._target_before = LineCollection([], zorder=6, **target_line, **pixels)
        # The label is a filled text outline, not a Text: laying out and rasterizing glyphs
        # would cost more than the rest of the frame.
        self._target_label = PathCollection([], facecolors=[TARGET], edgecolors="none", zorder=6,
                                            visible=False, offsets=np.zeros((1, 2)),
                                            offset_transform=IdentityTransform(), **pixels)
        self._target_point = LineCollection([], colors=[TARGET], linewidths=2.0, zorder=6,
                                            visible=False, **pixels)
        for artist in (self._floor, self._grid, self._shadow, self._strand_shadow, self._faces,
                       self._strands, self._springs, self._masses, self._target_behind,
                       self._target_before, self._target_label, self._target_point):
            self.figure.add_artist(artist)
        self.canvas.draw()
        if self.canvas.get_width_height() != (self.width, self.height):
            raise ValueError(f"the canvas came out {self.canvas.get_width_height()}, "
                             f"not {(self.width, self.height)}")
        self.set_body(body)

    # -------------------------------------------------------------------------------- settings
    @property
    def style(self) -> str:
        """The view style, one of STYLES."""
        return self._style

    @style.setter
    def style(self, value: str) -> None:
        self._style = _check_choice("style", value, STYLES)

    @property
    def spring_colors(self) -> str:
        """What the spring colours show, one of SPRING_COLORINGS."""
        return self._spring_colors

    @spring_colors.setter
    def spring_colors(self, value: str) -> None:
        self._spring_colors = _check_choice("spring_colors", value, SPRING_COLORINGS)

    @property
    def mass_size(self) -> float:
        """Diameter of a mass in points at the nominal camera distance."""
        return self._mass_size

    @mass_size.setter
    def mass_size(self, value: float) -> None:
        self._mass_size = _check_positive("mass_size", value)

    @property
    def spring_width(self) -> float:
        """Line width of a spring in points."""
        return self._spring_width

    @spring_width.setter
    def spring_width(self, value: float) -> None:
        self._spring_width = _check_positive("spring_width", value)

    @property
    def strand_width(self) -> float:
        """Line width of a rope's line in points."""
        return self._strand_width

    @strand_width.setter
    def strand_width(self, value: float) -> None:
        self._strand_width = _check_positive("strand_width", value)

    def set_body(self, body: Body | None) -> None:
        """Draw `body`'s topology from now on (None: an empty scene); the figure is kept."""
        if body is not None and not isinstance(body, Body):
            raise ValueError(f"body must be a msenv.physics.Body or None, got {type(body).__name__}")
        self.body = body
        if body is None:
            self._face_springs = np.zeros((0, 6), dtype=np.int64)
            return
        index = {(int(a), int(b)): s for s, (a, b) in enumerate(np.sort(body.springs, axis=1))}
        corners = np.sort(body.faces[:, _QUAD_PAIRS], axis=2)  # (F, 6, 2)
        # (F, 6) springs lying in each face (its edges and diagonals), -1 where there is none.
        self._face_springs = np.array(
            [[index.get((int(a), int(b)), -1) for a, b in face] for face in corners],
            dtype=np.int64).reshape(-1, 6)

    # -------------------------------------------------------------------------------- camera
    def camera(self, positions: np.ndarray, target_height: float | None = None,
               target_point: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eye (3,) and look-at point (3,) in m, and the (3, 3) camera basis (rows: right, up,
        forward).

        positions: (N, 3) in m; the camera looks at their centroid in x and z (or at the fixed
        look_at) from the configured direction, backing off from the nominal distance until
        their bounding sphere fits in the view, and the outline of `target_height` (m) and the
        (3,) `target_point` (m) too when given.
        """
        if self.look_at is not None:
            look_at = np.array([self.look_at[0], self.look_height, self.look_at[1]])
        elif len(positions):
            centroid = positions.mean(axis=0)
            look_at = np.array([centroid[0], self.look_height, centroid[2]])
        else:
            look_at = np.array([0.0, self.look_height, 0.0])
        points = positions
        if target_height is not None:
            points = np.concatenate([positions, self.target_outline(positions, target_height)])
        if target_point is not None:
            points = np.concatenate([points, np.reshape(target_point, (1, 3))])
        radius = np.sqrt(((points - look_at) ** 2).sum(axis=1)).max() if len(points) else 0.0
        distance = max(self.distance, _FIT_MARGIN * radius / self._fit_sin)
        eye = look_at + distance * self._view_direction
        forward = -self._view_direction
        right = np.cross(forward, (0.0, 1.0, 0.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return eye, look_at, np.stack([right, up, forward])

    @staticmethod
    def target_outline(positions: np.ndarray, target_height: float) -> np.ndarray:
        """(4, 3) corners in m of the square drawn at y = `target_height` around the footprint.

        positions: (N, 3) in m. The square is centred on the bounding box of the positions seen
        from above and reaches past its longer side by _TARGET_MARGIN of it on every side (a
        1 m square around the origin when there are no positions).
        """
        if len(positions):
            low, high = positions[:, [0, 2]].min(axis=0), positions[:, [0, 2]].max(axis=0)
            centre, size = 0.5 * (low + high), (high - low).max()
        else:
            centre, size = np.zeros(2), 1.0
        half = (0.5 + _TARGET_MARGIN) * size
        signs = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)])
        corners = np.empty((4, 3))
        corners[:, [0, 2]] = centre + half * signs
        corners[:, 1] = target_height
        return corners

    def _to_camera(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) world points in m -> (..., 3) camera coordinates (right, up, depth) in m."""
        return (points - self._eye) @ self._basis.T

    def _to_pixels(self, camera_points: np.ndarray) -> np.ndarray:
        """(..., 3) camera coordinates in front of the near plane -> (..., 2) pixel coordinates."""
        focal = 0.5 * self.height / self._tan_half_fov  # pixels per unit of x / depth
        depth = np.maximum(camera_points[..., 2:3], _NEAR)
        return camera_points[..., :2] * (focal / depth) + (0.5 * self.width, 0.5 * self.height)

    # --------------------------------------------------------------------------------- floor
    def _draw_floor(self, look_at: np.ndarray) -> None:
        """Floor square and grid around `look_at` (3,), clipped to the near plane."""
        cx, cz = look_at[0], look_at[2]
        e = _FLOOR_EXTENT
        square = np.array([[cx - e, 0, cz - e], [cx + e, 0, cz - e],
                           [cx + e, 0, cz + e], [cx - e, 0, cz + e]])
        polygon = _clip_polygon(self._to_camera(square))
        self._floor.set_verts([self._to_pixels(polygon)] if len(polygon) >= 3 else [])

        # Grid lines at fixed world coordinates, so the floor slides under a moving camera.
        count = int(round(2 * _GRID_EXTENT / _GRID_SPACING)) + 1
        steps = _GRID_SPACING * np.arange(count)
        xs = math.floor((cx - _GRID_EXTENT) / _GRID_SPACING) * _GRID_SPACING + steps
        zs = math.floor((cz - _GRID_EXTENT) / _GRID_SPACING) * _GRID_SPACING + steps
        x0, x1, z0, z1 = xs[0], xs[-1], zs[0], zs[-1]
        ends = np.concatenate([
            np.stack([np.stack([xs, 0 * xs, np.full(count, z0)], 1),
                      np.stack([xs, 0 * xs, np.full(count, z1)], 1)], 1),
            np.stack([np.stack([np.full(count, x0), 0 * zs, zs], 1),
                      np.stack([np.full(count, x1), 0 * zs, zs], 1)], 1),
        ])  # (L, 2, 3)
        segments = self._to_pixels(_clip_segments(self._to_camera(ends)))  # (K, 2, 2)
        self._grid.set_segments([_broken_polyline(segments)])

    # -------------------------------------------------------------------------------- render
    def render(self, positions=None, strain=None, *, target_height=None,
               target_point=None) -> np.ndarray:
        """An (H, W, 3) uint8 frame of the body at `positions` (N, 3) in m; reads, never writes.

        strain: (S,) spring strains for the "strain" colouring; computed from `positions` when
        None. With no body set, `positions` must be None or empty and the empty floor is drawn.
        target_height: a task's target height in m (HoldHeight's, for the centroid), drawn as a
        dashed square at that height around the body's footprint (`target_outline`), labelled
        "target"; None draws none.
        target_point: a task's (3,) target point in m (RopeReach's, for the rope's free end),
        drawn as a cross over everything; None draws none.
        """
        self._draw(positions, strain, target_height, target_point)
        return canvas_rgb(self.canvas)

    def render_rgba(self, positions=None, strain=None, *, target_height=None,
                    target_point=None) -> np.ndarray:
        """The frame of `render` as (H, W, 4) uint8 RGBA (opaque), a copy of the canvas: what
        matplotlib's imshow draws fastest, as the viewer does every frame."""
        self._draw(positions, strain, target_height, target_point)
        return np.array(self.canvas.buffer_rgba())

    def _draw(self, positions, strain, target_height, target_point=None) -> None:
        """Check the arguments of `render` and draw the frame on the canvas."""
        body = self.body
        count = 0 if body is None else body.num_particles
        positions = (np.zeros((0, 3)) if positions is None
                     else np.asarray(positions, dtype=np.float64))  # only read below
        if positions.shape != (count, 3):
            raise ValueError(f"positions must have shape ({count}, 3), got {positions.shape}")
        if not np.isfinite(positions).all():
            raise ValueError("positions must be finite")
        if target_height is not None:
            target_height = float(target_height)
            if not math.isfinite(target_height):
                raise ValueError(f"target_height must be finite or None, got {target_height!r}")
        if target_point is not None:
            point = np.array(target_point, dtype=np.float64)  # a copy: the task's is not touched
            if point.shape != (3,) or not np.isfinite(point).all():
                raise ValueError(f"target_point must be None or a finite (3,) point in m, "
                                 f"got {target_point!r}")
            target_point = point
        self._eye, look_at, self._basis = self.camera(positions, target_height, target_point)
        self._draw_floor(look_at)
        self._draw_target(positions, target_height)
        self._draw_target_point(target_point)
        if count:
            self._draw_body(body, positions, strain)
        else:
            for collection in (self._shadow, self._faces):
                collection.set_verts([])
            for collection in (self._springs, self._strands, self._strand_shadow):
                collection.set_segments([])
            self._masses.set_offsets(np.zeros((0, 2)))
        self.canvas.draw()

    def _draw_target(self, positions: np.ndarray, target_height: float | None) -> None:
        """The dashed target outline for `positions` (N, 3) in m and its label, or none."""
        shown = target_height is not None
        for artist in (self._target_behind, self._target_before, self._target_label):
            artist.set_visible(shown)
        if not shown:
            return
        corners = self._to_camera(self.target_outline(positions, target_height))  # (4, 3)
        edges = _clip_segments(np.stack([corners, np.roll(corners, -1, axis=0)], axis=1))
        # An edge whose middle is farther than the footprint's centre passes behind the body.
        behind = edges[:, :, 2].mean(axis=1) > corners[:, 2].mean()
        pixels = self._to_pixels(edges)  # (K, 2, 2)
        self._target_behind.set_segments(pixels[behind])
        self._target_before.set_segments(pixels[~behind])
        if not len(pixels):
            self._target_label.set_visible(False)
            return
        # Beside the outline's rightmost corner, else beside its leftmost one, else (a small
        # frame) above its highest corner, kept inside the frame.
        path = _label_path(f"target {target_height:.2f} m")
        label_width = path.vertices[:, 0].max()
        ends = pixels.reshape(-1, 2)
        right, left = ends[np.argmax(ends[:, 0])], ends[np.argmin(ends[:, 0])]
        if right[0] + _TARGET_LABEL_GAP + label_width < self.width:
            anchor = right + (_TARGET_LABEL_GAP, 0.0)
        elif left[0] - _TARGET_LABEL_GAP - label_width > 0:
            anchor = left - (_TARGET_LABEL_GAP + label_width, 0.0)
        else:
            top = ends[np.argmax(ends[:, 1])]
            anchor = np.array([min(max(top[0] - 0.5 * label_width, 0.0), self.width - label_width),
                               min(top[1] + _TARGET_LABEL_GAP + 0.5 * _TARGET_LABEL_SIZE,
                                   self.height - 0.5 * _TARGET_LABEL_SIZE)])
        self._target_label.set_paths([path])
        self._target_label.set_offsets(anchor[None])

    def _draw_target_point(self, point: np.ndarray | None) -> None:
        """A cross of _TARGET_MARKER pixels at `point` (3,) in m, or none (also when it is
        behind the camera)."""
        camera_point = None if point is None else self._to_camera(point)
        shown = camera_point is not None and camera_point[2] > _NEAR
        self._target_point.set_visible(shown)
        if shown:
            centre = self._to_pixels(camera_point)
            arms = _TARGET_MARKER * np.array([[[-1, -1], [1, 1]], [[-1, 1], [1, -1]]])
            self._target_point.set_segments(centre + arms)

    def _draw_body(self, body: Body, positions: np.ndarray, strain) -> None:
        """Update the shadow, face, rope, spring and mass collections for `positions` (N, 3)
        in m."""
        # The shadow: the faces lit from the light's side cast along it onto y = 0. They all land
        # with one orientation, so as sub-paths of a single polygon (broken by NaN rows) their
        # nonzero-winding fill is their union, drawn as one path. A cloth's triangles all cast,
        # each wound so that its normal points to the light's side, to land as the faces do.
        cast = positions - (positions[:, 1:2] / self._light[1]) * self._light
        cast[:, 1] = 0.0
        cast = self._to_pixels(self._to_camera(cast))  # (N, 2)
        quads = positions[body.faces]  # (F, 4, 3)
        normals = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])  # (F, 3)
        lit = body.faces[normals @ self._light > 0]
        triangles = positions[body.surface_triangles]  # (T, 3, 3)
        sheet_normals = np.cross(triangles[:, 1] - triangles[:, 0],
                                 triangles[:, 2] - triangles[:, 0])  # (T, 3)
        sheet = np.where((sheet_normals @ self._light >= 0)[:, None], body.surface_triangles,
                         body.surface_triangles[:, ::-1])
        shadow = [_broken_polyline(cast[polygons]) for polygons in (lit, sheet) if len(polygons)]
        self._shadow.set_verts([np.concatenate(shadow)] if shadow else [])
        self._strand_shadow.set_segments([_broken_polyline(cast[body.strands])]
                                         if len(body.strands) else [])
        self._strand_shadow.set_linewidth(self._strand_width)

        camera_points = self._to_camera(positions)  # (N, 3)
        pixels = self._to_pixels(camera_points)  # (N, 2)
        depth = camera_points[:, 2]
        springs = np.arange(body.num_springs)
        masses = np.arange(body.num_particles)
        shaded = self._style == "shaded" and (len(body.faces) or len(body.surface_triangles)
                                              or len(body.strands))
        polygons, colors, edges, depths = [], [], [], []
        if shaded and len(body.faces):
            normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
            centres = quads.mean(axis=1)
            front = np.flatnonzero(((centres - self._eye) * normals).sum(axis=1) < 0)
            intensity = self.ambient + self.diffuse * np.maximum(normals[front] @ self._light, 0)
            polygons.append(pixels[body.faces[front]])
            colors.append(np.outer(intensity, FACE))
            edges.append(colors[-1])  # edged in their own colour: no seams between them
            # With a cloth in the scene, a face sorts by its farthest corner: it is large
            # next to the cloth's triangles, and drawn before those lying on it (by their
            # mean depth, some are farther than its middle). Cubes alone sort by the mean.
            corners = depth[body.faces[front]]
            depths.append(corners.max(axis=1) if len(body.surface_triangles)
                          else corners.mean(axis=1))
        else:
            front = np.zeros(0, dtype=np.int64)
        if len(body.surface_triangles):
            sheet_normals /= np.maximum(np.linalg.norm(sheet_normals, axis=1, keepdims=True),
                                        1e-12)
            intensity = self.ambient + self.diffuse * np.abs(sheet_normals @ self._light)
            # Each triangle a quad whose last corner repeats, to share one collection (and one
            # depth order) with the faces; its edges, darker, are the wireframe, hidden where
            # nearer triangles cover them.
            polygons.append(pixels[body.surface_triangles[:, [0, 1, 2, 2]]])
            colors.append(np.outer(intensity, CLOTH))
            edges.append(WIREFRAME_SHADE * colors[-1])
            depths.append(depth[body.surface_triangles].mean(axis=1))
        if polygons:
            # Painter's algorithm: the farthest visible face first.
            order = np.argsort(-np.concatenate(depths), kind="stable")
            self._faces.set_verts(np.concatenate(polygons)[order])
            self._faces.set_facecolor(np.clip(np.concatenate(colors)[order], 0.0, 1.0))
            self._faces.set_edgecolor(np.clip(np.concatenate(edges)[order], 0.0, 1.0))
        else:
            self._faces.set_verts([])
        self._strands.set_segments([_broken_polyline(pixels[body.strands])]
                                   if len(body.strands) else [])
        self._strands.set_linewidth(self._strand_width)
        if shaded:
            if self.show_springs_on_shaded:
                springs = np.unique(self._face_springs[front])
                springs = springs[springs >= 0]
                masses = np.unique(body.faces[front])
            else:
                springs = masses = np.zeros(0, dtype=np.int64)

        self._springs.set_linewidth(self._spring_width)
        if self._spring_colors == "type":
            groups = body.spring_types[springs]
            colors = SPRING_TYPE_COLORS
        else:
            if strain is None:
                ends = positions[body.springs]
                strain = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1) / body.rest_lengths - 1
            strain = np.asarray(strain, dtype=np.float64)
            if strain.shape != (body.num_springs,):
                raise ValueError(f"strain must have shape ({body.num_springs},), got {strain.shape}")
            relative = np.clip(strain[springs] / self.strain_range, -1.0, 1.0)
            groups = np.rint((relative + 1.0) * _STRAIN_LEVELS).astype(np.int64)
            colors = strain_colors(np.arange(2 * _STRAIN_LEVELS + 1) / _STRAIN_LEVELS - 1.0)
        # One NaN-broken polyline per colour: a few paths instead of one per spring.
        segments = pixels[body.springs[springs]]  # (K, 2, 2)
        used = np.unique(groups)
        self._springs.set_segments([_broken_polyline(segments[groups == g]) for g in used])
        self._springs.set_color(colors[used])

        # Nearer masses are drawn bigger, as perspective would.
        scale = self.distance / np.maximum(depth[masses], _NEAR)
        self._masses.set_offsets(pixels[masses])
        self._masses.set_sizes((self._mass_size * np.minimum(scale, 4.0)) ** 2)


@functools.lru_cache(maxsize=64)
def _label_path(text: str) -> Path:
    """The outline of `text` in pixels, starting at x = 0 and centred on y = 0."""
    path = TextPath((0.0, 0.0), text, size=_TARGET_LABEL_SIZE, prop=FontProperties())
    extents = path.get_extents()
    return Path(path.vertices - (extents.x0, 0.5 * (extents.y0 + extents.y1)), path.codes)


def strain_colors(relative: np.ndarray) -> np.ndarray:
    """(K,) strain over its full-colour range -> (K, 3) RGB: blue < 0 < red, grey at rest."""
    t = np.clip(relative, -1.0, 1.0)[:, None]
    rest, stretched, compressed = np.array([0.45, 0.45, 0.45]), np.array([0.85, 0.1, 0.1]), \
        np.array([0.1, 0.3, 0.9])
    return rest + np.where(t > 0, t * (stretched - rest), -t * (compressed - rest))


def _broken_polyline(pieces: np.ndarray) -> np.ndarray:
    """(K, M, 2) separate polylines or polygons -> one (K * (M + 1), 2) path broken by NaN rows."""
    breaks = np.full((len(pieces), 1, 2), np.nan)
    return np.concatenate([pieces, breaks], axis=1).reshape(-1, 2)


def _clip_segments(segments: np.ndarray) -> np.ndarray:
    """(L, 2, 3) camera-space segments cut to the part in front of the near plane; (K, 2, 3)."""
    depth = segments[:, :, 2]
    keep = (depth > _NEAR).any(axis=1)
    segments, depth = segments[keep].copy(), depth[keep]
    t = ((_NEAR - depth[:, 0]) / (depth[:, 1] - depth[:, 0] + 1e-300))[:, None]
    crossing = segments[:, 0] + t * (segments[:, 1] - segments[:, 0])
    behind = depth <= _NEAR
    segments[behind[:, 0], 0] = crossing[behind[:, 0]]
    segments[behind[:, 1], 1] = crossing[behind[:, 1]]
    return segments


def _clip_polygon(polygon: np.ndarray) -> np.ndarray:
    """(M, 3) camera-space convex polygon cut to the near plane (Sutherland-Hodgman); (K, 3)."""
    kept = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        if a[2] > _NEAR:
            kept.append(a)
        if (a[2] > _NEAR) != (b[2] > _NEAR):
            kept.append(a + (_NEAR - a[2]) / (b[2] - a[2]) * (b - a))
    return np.array(kept).reshape(-1, 3)


def tile_frames(frames, columns: int | None = None) -> np.ndarray:
    """K (H, W, 3) uint8 frames tiled row by row into one image; blank (black) tiles pad the grid."""
    frames = [np.asarray(frame) for frame in frames]
    if not frames:
        raise ValueError("tile_frames needs at least one frame")
    shape = frames[0].shape
    if any(frame.shape != shape for frame in frames):
        raise ValueError("all frames must have the same shape")
    columns = math.ceil(math.sqrt(len(frames))) if columns is None else int(columns)
    if columns < 1:
        raise ValueError(f"columns must be in [1, inf), got {columns!r}")
    rows = math.ceil(len(frames) / columns)
    height, width = shape[:2]
    image = np.zeros((rows * height, columns * width) + shape[2:], dtype=frames[0].dtype)
    for k, frame in enumerate(frames):
        r, c = divmod(k, columns)
        image[r * height:(r + 1) * height, c * width:(c + 1) * width] = frame
    return image
