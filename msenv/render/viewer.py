"""The interactive viewer (`msenv-view`), reproducing the seed program, and the env's human window.

The seed was a C++/FLTK demo: buttons to create a cube or four attached cubes, clear the scene,
show instructions, change the time step, the mass size and the spring thickness, and quit; sliders
for the particle mass and the three spring constants. Here it is a matplotlib window: the scene is
drawn by `Renderer` and shown with imshow, next to `matplotlib.widgets` buttons and sliders.
Besides the seed's bodies it creates any number (1 to MAX_ATTACHED) of attached cubes in a row,
a tower or a slab, a cloth hung from two corners and a hair (a rope with a bending stiffness)
clamped at one end, with sliders for their bending stiffnesses. The bodies collide: each new one
is dropped from above the scene and lands on the bodies already there
(`msenv.render.scene.Scene`).

All the behaviour is in `Viewer`'s methods; the buttons, sliders, keys and the animation timer only
call them, so tests drive the viewer headless with the Agg backend (and a fake clock).
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import time
from pathlib import Path

import numpy as np

from msenv.physics import Body, PhysicsParams, Simulator, SpringType
from msenv.physics.params import check_range
from msenv.render.renderer import (SPRING_COLORINGS, SPRING_TYPE_COLORS, STYLES, Renderer,
                                   strain_colors)
from msenv.render.scene import LAYOUTS, MAX_ATTACHED, Scene

__all__ = ["Viewer", "HumanWindow", "main", "window_problem", "TIME_STEP_FACTOR", "SIZE_FACTOR",
           "RATE_WINDOW", "LAYOUTS", "MAX_ATTACHED"]

TIME_STEP_FACTOR = 2.0
"""the time-step buttons multiply or divide dt by this"""
SIZE_FACTOR = 1.25
"""the mass-size and spring-thickness buttons multiply or divide them by this"""
FRAME_SECONDS = 1.0 / 30.0
"""simulated seconds per frame at the initial time step: the animation runs in real time at 30 fps"""
RATE_WINDOW = 1.0
"""wall-clock seconds over which the real-time factor is measured"""
CLOTH_CELLS = 10
"""cells along each side of a created cloth (a square of one cube edge): 121 particles"""
HAIR_SEGMENTS = 10
"""segments of a created hair (one cube edge long): 11 particles"""
THIN_MASS = 0.1
"""a cloth's and a hair's particle masses relative to the particle mass (a cloth's edges and
corners lighter still, as Body.cloth lumps them): a 1 m cloth weighs what 10 cube particles
do, and a 1 m hair's top segment stretches 5 % at the default 2,000 N/m. Much lighter, the
scene's spring damping (5 N s/m per spring, made for 1 kg particles) passes semi-implicit
Euler's limit dt < 2 m / c (c summed over a particle's springs): a cloth's corner, 0.025 of
the particle mass on three springs, passes it at 1 ms below a particle mass of about 0.3 kg
(the mass slider goes down to 0.1: the status line then says to lower the time step)."""

# (name, button label, keys, Viewer method, description): the buttons, in the order of the
# instructions; those in ATTACHED_CONTROLS sit beside the scene, the others down the left side.
CONTROLS = (
    ("cube", "Cube", ("c",), "add_cube", "drop a cube onto the scene"),
    ("four_cubes", "Four cubes", ("f",), "add_four_cubes",
     "drop four attached cubes (2 x 1 x 2) onto the scene"),
    ("cloth", "Cloth", ("o",), "add_cloth",
     "drop a square cloth, held at the two corners of one edge, onto the scene"),
    ("hair", "Hair", ("h",), "add_hair",
     "drop a level hair (a rope with a bending stiffness), clamped at one end, onto the scene"),
    ("attached", "Attached", ("a",), "add_attached",
     "drop the attached body described beside the scene"),
    ("fewer_cubes", "Cubes -", ("[",), "fewer_cubes", "one cube fewer in the next attached body"),
    ("more_cubes", "Cubes +", ("]",), "more_cubes",
     f"one cube more in the next attached body (up to {MAX_ATTACHED})"),
    ("layout", "Layout", ("l",), "cycle_layout",
     f"next layout of the attached body: {', '.join(LAYOUTS)}"),
    ("clear", "Clear", ("x",), "clear", "remove every body"),
    ("instructions", "Instructions", ("i",), "toggle_instructions", "show / hide this list"),
    ("faster", "Time step x2", ("+", "="), "faster",
     f"multiply the time step by {TIME_STEP_FACTOR:g} (faster, less stable)"),
    ("slower", "Time step /2", ("-",), "slower",
     f"divide the time step by {TIME_STEP_FACTOR:g} (slower, more stable)"),
    ("bigger_masses", "Masses +", ("m",), "bigger_masses",
     f"draw the masses {SIZE_FACTOR:g} times bigger"),
    ("smaller_masses", "Masses -", ("M",), "smaller_masses",
     f"draw the masses {SIZE_FACTOR:g} times smaller"),
    ("thicker_springs", "Springs +", ("t",), "thicker_springs",
     f"draw the springs {SIZE_FACTOR:g} times thicker"),
    ("thinner_springs", "Springs -", ("T",), "thinner_springs",
     f"draw the springs {SIZE_FACTOR:g} times thinner"),
    ("style", "View style", ("v",), "toggle_style", "switch between the springs and shaded views"),
    ("colors", "Colours", ("s",), "toggle_spring_colors",
     "colour the springs by type or by strain"),
    ("quit", "Quit", ("q", "escape"), "quit", "close the viewer"),
)
ATTACHED_CONTROLS = ("fewer_cubes", "more_cubes", "layout", "attached")
"""the buttons of the next attached body, two by two beside the scene, under its description"""
ATTACHED_DEFAULT = (4, "row")
"""the first attached body's cube count and layout"""

# (PhysicsParams field, label, low, high, unit, log scale): the sliders, top to bottom. A log-scale
# slider moves along log10 of the value (stiffness spans decades); every slider shows the value
# itself, in its unit.
SLIDERS = (
    ("mass", "particle mass", 0.1, 10.0, "kg", False),
    ("k_regular", "k regular (log scale)", 10.0, 1e5, "N/m", True),
    ("k_face", "k face (log scale)", 10.0, 1e5, "N/m", True),
    ("k_diagonal", "k diagonal (log scale)", 10.0, 1e5, "N/m", True),
    ("damping", "spring damping", 0.0, 50.0, "N s/m", False),
    ("drag", "drag", 0.0, 5.0, "N s/m", False),
)

# (Viewer attribute, label, low, high, unit): the log-scale sliders of the next cloth's and
# hair's bending stiffness, under the others. They change the bodies created later only: a
# body's bending constants are part of its topology (Body.dihedral_stiffness,
# rod_hinge_stiffness), fixed when the simulator is built.
BODY_SLIDERS = (
    ("cloth_bending_stiffness", "cloth bending D (log)", 1e-3, 10.0, "N m"),
    ("hair_bending_stiffness", "hair bending E I (log)", 1e-3, 10.0, "N m^2"),
)
BODY_DEFAULTS = {"cloth_bending_stiffness": 0.1, "hair_bending_stiffness": 1.0}
"""the first cloth's and hair's bending stiffness: at 1 N m^2 the hair (1.1 kg over 1 m)
droops about halfway; at 10 it stays nearly level, at 0.1 and below it hangs like a chain.
Up to 10 they are stable at the 1 ms step (and the hair up to 1 at 4 ms)."""

# What each spring type joins, for the legend.
SPRING_TYPE_ROLES = {SpringType.REGULAR: "cell edges", SpringType.FACE: "face diagonals",
                     SpringType.DIAGONAL: "body diagonals"}


def button_label(label: str, keys) -> str:
    """A button's text: its label and its first key, as in "Cube (c)"."""
    return f"{label} ({keys[0]})"


def format_value(value: float, unit: str) -> str:
    """A slider's shown value in its unit: "2,000 N/m", "0.5 kg"."""
    return f"{value:,.0f} {unit}" if abs(value) >= 100 else f"{value:.3g} {unit}"


def instructions() -> str:
    """The list of controls and their keyboard shortcuts, as shown by the Instructions button."""
    lines = ["Controls (button: keys - what it does)", ""]
    for _, label, keys, _, description in CONTROLS:
        lines.append(f"{label}: {' or '.join(keys)} - {description}")
    lines += ["", "New bodies appear above the scene and fall onto the bodies there.",
              "Sliders: particle mass, the three spring constants in N/m (log-scale",
              "sliders), spring damping and drag; they apply at once to every body.",
              "The cloth's (D) and hair's (E I) bending stiffness sliders apply to the",
              "next cloth or hair created."]
    return "\n".join(lines)


def window_problem() -> str | None:
    """None when pyplot can open an interactive window here; else what is missing and what to do.

    Creates (and closes) one pyplot figure, which picks pyplot's backend as a later window would.
    """
    import matplotlib

    requested = os.environ.get("MPLBACKEND")
    try:
        import matplotlib.pyplot as plt

        figure = plt.figure()
    except Exception as error:  # noqa: BLE001 - each GUI toolkit fails in its own way
        problem = f"matplotlib could not open a window ({type(error).__name__}: {error})."
    else:
        interactive = figure.canvas.required_interactive_framework is not None
        plt.close(figure)
        if interactive:
            return None
        backend = matplotlib.get_backend()
        problem = f"matplotlib's backend is {backend!r}, which draws off-screen only"
        if requested and requested.lower() != backend.lower():
            problem += f" (MPLBACKEND={requested} could not be used here)"
        elif requested:
            problem += f" (set by MPLBACKEND={requested})"
        problem += "."
    lines = [f"msenv-view: cannot open the viewer window: {problem}"]
    displays = [name for name in ("DISPLAY", "WAYLAND_DISPLAY") if os.environ.get(name)]
    if sys.platform not in ("darwin", "win32"):
        if displays:
            found = ", ".join(f"{name}={os.environ[name]}" for name in displays)
            lines.append(f"Missing: a display matplotlib can reach ({found} is set), or a GUI "
                         "toolkit for an interactive backend (tkinter, PyQt6 / PySide6, GTK, wx).")
        else:
            lines.append("Missing: a display (DISPLAY and WAYLAND_DISPLAY are unset), so "
                         "matplotlib has no interactive backend to use.")
    else:
        lines.append("Missing: an interactive matplotlib backend (a GUI toolkit such as tkinter "
                     "or PyQt6 / PySide6).")
    lines += [
        "To get a window: run msenv-view in a desktop session, over ssh -X, or under a virtual "
        "display (xvfb-run msenv-view),",
        "with an interactive backend whose toolkit is installed, e.g. MPLBACKEND=TkAgg "
        "(tkinter) or MPLBACKEND=QtAgg (PyQt6 or PySide6).",
        "Without a window, msenv-view --headless-screenshot viewer.png saves a picture of the "
        "viewer.",
    ]
    return "\n".join(lines)


class Viewer:
    """The seed program's scene and controls in one matplotlib figure.

    Arguments:
        params: `PhysicsParams` of every body; the defaults when None.
        style: the initial view style, one of STYLES.
        seed: seed of the generator that jitters where new bodies appear.
        frame_size: (width, height) of the rendered scene in pixels.
        cube_size: edge of a created cube in m (the four attached cubes use the same edge).
        spring_colors: the initial spring colouring, one of SPRING_COLORINGS.
        clock: returns wall-clock seconds (time.perf_counter when None); read once per frame to
            measure the real-time factor.

    The bodies are one colliding `Scene` (see msenv.render.scene): a new body appears above
    the scene, at rest, and falls onto the bodies there.

    Each frame takes a fixed number of substeps (FRAME_SECONDS at the initial time step), so
    the time-step buttons speed the animation up or slow it down, as in the seed. The
    real-time factor on screen is measured: simulated seconds advanced per wall-clock second
    over the last RATE_WINDOW. A frame redraws only the scene, the status line, the rate (and
    the instructions when shown) over a saved picture of the rest of the window (blitting); a
    control draws the whole window.
    """

    def __init__(self, params: PhysicsParams | None = None, style: str = "springs",
                 seed: int = 0, frame_size=(640, 480), cube_size: float = 1.0,
                 spring_colors: str = "type", clock=None):
        import matplotlib.pyplot as plt
        from matplotlib.widgets import Button, Slider

        self._plt = plt
        self.scene = Scene(params, seed=seed, cube_size=cube_size)
        self.substeps_per_frame = max(1, int(round(FRAME_SECONDS / self.params.dt)))
        # Wall-clock seconds per frame: the simulated time of a frame at the initial time step.
        self.frame_interval = self.substeps_per_frame * self.params.dt
        self.cube_size = self.scene.cube_size
        self.attached_count, self.attached_layout = ATTACHED_DEFAULT
        self.cloth_bending_stiffness = BODY_DEFAULTS["cloth_bending_stiffness"]
        """D in N m of the next cloth (Body.cloth's bending_stiffness)"""
        self.hair_bending_stiffness = BODY_DEFAULTS["hair_bending_stiffness"]
        """E I in N m^2 of the next hair (Body.rope's bending_stiffness)"""
        self.time = 0.0
        self.closed = False
        self._timer = None
        self._clock = time.perf_counter if clock is None else clock
        self._frames = collections.deque()  # (wall-clock s, simulated s) of the recent frames
        self.renderer = Renderer(None, width=frame_size[0], height=frame_size[1], style=style,
                                 spring_colors=spring_colors)

        self.figure = plt.figure("msenv viewer", figsize=(10.0, 6.6), dpi=100)
        manager = self.figure.canvas.manager
        if manager is not None and manager.key_press_handler_id is not None:
            # matplotlib's default keys (f fullscreen, q quit, ...) would clash with ours.
            self.figure.canvas.mpl_disconnect(manager.key_press_handler_id)
        # The scene on the left of the space beside the buttons; legend and rate to its right.
        self._image_axes = self.figure.add_axes((0.16, 0.30, 0.6, 0.62), anchor="W")
        self._image_axes.set_axis_off()
        self._image = self._image_axes.imshow(self.renderer.render_rgba(),
                                              interpolation="nearest")
        self.status_line = self.figure.text(0.16, 0.95, "", family="monospace", fontsize=9)
        self.rate_text = self.figure.text(0.735, 0.55, "", va="top", family="monospace",
                                          fontsize=8)
        self.attached_text = self.figure.text(0.735, 0.735, "", va="bottom", fontsize=8)
        self.figure.text(0.735, 0.34, "keys: in ( ) on the buttons\ni: all controls",
                         va="bottom", fontsize=8, color="0.35")
        self._help = self.figure.text(0.43, 0.61, instructions(), ha="center", va="center",
                                      multialignment="left", family="monospace", fontsize=8,
                                      visible=False, zorder=10,
                                      bbox=dict(boxstyle="round", facecolor="white", alpha=0.92))
        self.legend = None
        self._update_legend()
        # What changes every frame is drawn over a saved picture of the rest of the window
        # (blitting): redrawing every widget would cost several times the scene itself.
        self._animated = sorted([self._image, self.status_line, self.rate_text, self._help],
                                key=lambda artist: artist.get_zorder())
        for artist in self._animated:
            artist.set_animated(True)
        self._background = None  # the window without the animated artists, from the last draw
        self._saving = False
        self.full_draws = 0
        """how many times the whole window was drawn (a frame only blits the animated parts)"""
        self.figure.canvas.mpl_connect("draw_event", self._on_draw)

        self.buttons = {}
        height, gap = 0.044, 0.0125
        left = [control for control in CONTROLS if control[0] not in ATTACHED_CONTROLS]
        places = {name: (0.01, 0.93 - row * (height + gap) - height, 0.13, height)
                  for row, (name, *_) in enumerate(left)}
        for k, name in enumerate(ATTACHED_CONTROLS):
            row, column = divmod(k, 2)
            places[name] = (0.735 + column * 0.125, 0.685 - row * 0.06, 0.12, 0.045)
        for name, label, keys, method, _ in CONTROLS:
            axes = self.figure.add_axes(places[name])
            button = Button(axes, button_label(label, keys))
            button.on_clicked(lambda event, method=method: getattr(self, method)())
            self.buttons[name] = button
        self._keys = {key: method for _, _, keys, method, _ in CONTROLS for key in keys}
        self.figure.canvas.mpl_connect("key_press_event", self._on_key)

        self.sliders = {}
        self._slider_units = {}
        rows = [(field, label, low, high, unit, log, getattr(self.params, field), self._on_slider)
                for field, label, low, high, unit, log in SLIDERS]
        rows += [(name, label, low, high, unit, True, getattr(self, name), self._on_body_slider)
                 for name, label, low, high, unit in BODY_SLIDERS]
        for row, (field, label, low, high, unit, log, value, handler) in enumerate(rows):
            axes = self.figure.add_axes((0.36, 0.255 - row * 0.031, 0.5, 0.022))
            scale = np.log10 if log else float
            slider = Slider(axes, label, scale(low), scale(high), valinit=scale(value))
            slider.label.set_fontsize(8)
            slider.valtext.set_fontsize(8)
            slider.on_changed(lambda position, field=field, handler=handler:
                              handler(field, position))
            self.sliders[field] = slider
            self._slider_units[field] = (unit, log)
            self._show_on_slider(field, value)
        self.figure.canvas.mpl_connect("close_event", lambda event: self._stop())
        self.redraw()

    # --------------------------------------------------------------------------- the scene
    @property
    def params(self) -> PhysicsParams:
        """The `PhysicsParams` of the scene and of the bodies created later."""
        return self.scene.params

    @property
    def bodies(self) -> list[Body]:
        """The bodies created, in order, each at the place it appeared."""
        return self.scene.bodies

    @property
    def sim(self) -> Simulator | None:
        """The simulator of the whole scene (one `Body.combine` scene); None when empty."""
        return self.scene.sim

    @property
    def num_particles(self) -> int:
        """Particles in the scene, over all bodies."""
        return self.scene.num_particles

    def add_cube(self) -> Body:
        """Drop a cube onto the scene; returns it (at its starting place)."""
        return self._add(Body.cube(self.cube_size))

    def add_four_cubes(self) -> Body:
        """Drop the seed's four attached cubes (2 x 1 x 2) onto the scene."""
        return self._add(Body.four_cubes(self.cube_size))

    def add_cloth(self) -> Body:
        """Drop a level square cloth of one cube edge (CLOTH_CELLS x CLOTH_CELLS cells, bending
        stiffness `cloth_bending_stiffness`) onto the scene, held (pinned) at the two corners
        of its low-x edge, one edge higher than a dropped body: it swings down from them and
        hangs (or drapes over what is under it)."""
        size = self.cube_size
        cloth = Body.cloth(size, size, CLOTH_CELLS, CLOTH_CELLS,
                           bending_stiffness=self.cloth_bending_stiffness)
        cloth = cloth.with_particle_masses(THIN_MASS * cloth.particle_masses)
        # Held a side's length higher than a dropped body, so that it hangs clear of what is
        # under it.
        return self._add(cloth.with_pinned([0, CLOTH_CELLS]), clearance=size)

    def add_hair(self) -> Body:
        """Drop a level hair of one cube edge (HAIR_SEGMENTS segments, bending stiffness
        `hair_bending_stiffness`) onto the scene, clamped at its first end (its first two
        particles pinned: one alone would be a pivot, about which even a stiff hair swings
        down), its length higher than a dropped body: it bends down under its weight, less
        the stiffer it is, and swings."""
        hair = Body.rope(self.cube_size, HAIR_SEGMENTS, origin=(0.0, 0.0, 0.0),
                         bending_stiffness=self.hair_bending_stiffness)
        hair = hair.with_particle_masses(np.full(hair.num_particles, THIN_MASS))
        return self._add(hair.with_pinned([0, 1]), clearance=self.cube_size)

    def set_bending_stiffness(self, cloth: float | None = None, hair: float | None = None
                              ) -> None:
        """Set the next cloth's bending stiffness D (N m) and the next hair's E I (N m^2),
        each in its slider's range (BODY_SLIDERS); None keeps one."""
        for (name, _, low, high, _), value in zip(BODY_SLIDERS, (cloth, hair)):
            if value is None:
                continue
            value = check_range(name, value, low, high, True, True)
            setattr(self, name, value)
            self._show_on_slider(name, value)
        self.redraw()

    def add_attached(self) -> Body:
        """Drop attached_count attached cubes in attached_layout onto the scene."""
        return self._add(Body.attached_cubes(self.attached_count, self.cube_size,
                                             layout=self.attached_layout))

    def set_attached(self, count: int | None = None, layout: str | None = None) -> None:
        """Choose the next attached body: `count` cubes (1 to MAX_ATTACHED) in `layout` (one of
        LAYOUTS); None keeps one."""
        if count is not None:
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)) \
                    or not 1 <= count <= MAX_ATTACHED:
                raise ValueError(f"count must be an integer in [1, {MAX_ATTACHED}], got {count!r}")
            self.attached_count = int(count)
        if layout is not None:
            if layout not in LAYOUTS:
                raise ValueError(f"layout must be one of {', '.join(map(repr, LAYOUTS))}, "
                                 f"got {layout!r}")
            self.attached_layout = layout
        self.redraw()

    def fewer_cubes(self) -> int:
        """One cube fewer in the next attached body (at least 1); returns the count."""
        self.set_attached(max(1, self.attached_count - 1))
        return self.attached_count

    def more_cubes(self) -> int:
        """One cube more in the next attached body (at most MAX_ATTACHED); returns the count."""
        self.set_attached(min(MAX_ATTACHED, self.attached_count + 1))
        return self.attached_count

    def cycle_layout(self) -> str:
        """Switch the next attached body to the next of LAYOUTS; returns it."""
        self.set_attached(layout=LAYOUTS[(LAYOUTS.index(self.attached_layout) + 1) % len(LAYOUTS)])
        return self.attached_layout

    def clear(self) -> None:
        """Remove every body."""
        self.scene.clear()
        self.renderer.set_body(None)
        self.redraw()

    def _add(self, body: Body, clearance: float = 0.0) -> Body:
        """Drop `body` onto the scene, at rest, `clearance` m higher than a body is dropped
        (Scene.add); the others carry on as they were."""
        body = self.scene.add(body, clearance)
        self.renderer.set_body(self.scene.body)
        self.redraw()
        return body

    # ------------------------------------------------------------------------------ physics
    def step(self) -> None:
        """Advance the physics by one frame (substeps_per_frame time steps) and redraw."""
        if self.sim is not None:
            self.scene.step(self.substeps_per_frame)
            self.time += self.substeps_per_frame * self.params.dt
        self._record_frame()
        self.redraw(full=False)

    def _record_frame(self) -> None:
        """Note the wall-clock and simulated time of a frame, forgetting those past the window."""
        now = self._clock()
        frames = self._frames
        frames.append((now, self.time))
        # The oldest frame kept is the last one at or before the window's start.
        while len(frames) > 2 and frames[1][0] <= now - RATE_WINDOW:
            frames.popleft()

    @property
    def real_time_factor(self) -> tuple[float, float] | None:
        """(simulated s per wall-clock s, over how many wall-clock s): measured between the
        frames of the last RATE_WINDOW (the span is shorter at the start); None before two frames.
        """
        if len(self._frames) < 2:
            return None
        (wall_start, sim_start), (wall_end, sim_end) = self._frames[0], self._frames[-1]
        span = wall_end - wall_start
        return None if span <= 0 else ((sim_end - sim_start) / span, span)

    def faster(self) -> None:
        """Multiply the time step by TIME_STEP_FACTOR (the animation runs that much faster)."""
        self._set_time_step(self.params.dt * TIME_STEP_FACTOR)

    def slower(self) -> None:
        """Divide the time step by TIME_STEP_FACTOR (the animation runs that much slower)."""
        self._set_time_step(self.params.dt / TIME_STEP_FACTOR)

    def _set_time_step(self, dt: float) -> None:
        try:
            self._set_param("dt", dt)
        except ValueError:  # past PhysicsParams' range for dt: the button does nothing
            pass

    def set_mass(self, mass: float) -> None:
        """Set the mass of every particle in kg."""
        self._set_param("mass", mass)

    def set_stiffness(self, k_regular=None, k_face=None, k_diagonal=None) -> None:
        """Set the spring constants in N/m by type; None keeps one."""
        for field, value in [("k_regular", k_regular), ("k_face", k_face),
                             ("k_diagonal", k_diagonal)]:
            if value is not None:
                self._set_param(field, value)

    def set_damping(self, damping: float) -> None:
        """Set the spring damping in N s/m."""
        self._set_param("damping", damping)

    def set_drag(self, drag: float) -> None:
        """Set the viscous drag per particle in N s/m."""
        self._set_param("drag", drag)

    def set_slider(self, field: str, value: float) -> None:
        """Move the slider of PhysicsParams `field` (or of a BODY_SLIDERS attribute) to
        `value`, in the unit the slider shows."""
        _, log = self._slider_units[field]
        self.sliders[field].set_val(np.log10(value) if log else value)

    def slider_value(self, field: str) -> float:
        """The value the slider of `field` shows and applies, in its unit (N/m for stiffness)."""
        position = self.sliders[field].val
        return 10.0 ** position if self._slider_units[field][1] else float(position)

    def _on_slider(self, field: str, position: float) -> None:
        self._set_param(field, self.slider_value(field))

    def _on_body_slider(self, name: str, position: float) -> None:
        _, _, low, high, _ = next(row for row in BODY_SLIDERS if row[0] == name)
        # 10 ** position may round past the range's ends, which the slider itself keeps.
        value = min(max(self.slider_value(name), low), high)
        self.set_bending_stiffness(**{name.split("_")[0]: value})

    def _set_param(self, field: str, value: float) -> None:
        """Change one PhysicsParams field for the scene and the bodies created later."""
        self.scene.set_param(field, float(value))
        self._show_on_slider(field, float(value))
        self.redraw()

    def _show_on_slider(self, field: str, value: float) -> None:
        """Put the slider of `field`, if it has one, at `value` and show the value in its unit."""
        slider = self.sliders.get(field)
        if slider is None:
            return
        unit, log = self._slider_units[field]
        position = np.log10(value) if log else value
        if slider.val != position:  # set by a method, not by the slider: move it, quietly
            slider.eventson = False
            try:
                slider.set_val(position)
            finally:
                slider.eventson = True
        slider.valtext.set_text(format_value(value, unit))

    # ------------------------------------------------------------------------------ drawing
    def bigger_masses(self) -> None:
        """Draw the masses SIZE_FACTOR times bigger."""
        self.renderer.mass_size *= SIZE_FACTOR
        self.redraw()

    def smaller_masses(self) -> None:
        """Draw the masses SIZE_FACTOR times smaller."""
        self.renderer.mass_size /= SIZE_FACTOR
        self.redraw()

    def thicker_springs(self) -> None:
        """Draw the springs SIZE_FACTOR times thicker."""
        self.renderer.spring_width *= SIZE_FACTOR
        self.redraw()

    def thinner_springs(self) -> None:
        """Draw the springs SIZE_FACTOR times thinner."""
        self.renderer.spring_width /= SIZE_FACTOR
        self.redraw()

    def toggle_style(self) -> None:
        """Switch to the next view style (springs, shaded)."""
        self.renderer.style = STYLES[(STYLES.index(self.renderer.style) + 1) % len(STYLES)]
        self.redraw()

    def toggle_spring_colors(self) -> str:
        """Switch to the next spring colouring (by type, by strain); returns it."""
        colorings = SPRING_COLORINGS
        coloring = colorings[(colorings.index(self.renderer.spring_colors) + 1) % len(colorings)]
        self.renderer.spring_colors = coloring
        self._update_legend()
        self.redraw()
        return coloring

    def _update_legend(self) -> None:
        """The legend of what the spring colours show, for the renderer's current colouring."""
        from matplotlib.lines import Line2D

        if self.renderer.spring_colors == "type":
            colors = SPRING_TYPE_COLORS[list(SpringType)]
            labels = [f"{kind.name} ({SPRING_TYPE_ROLES[kind]})" for kind in SpringType]
            title = "spring colours: type"
        else:
            limit = f"{100 * self.renderer.strain_range:.3g} %"
            colors = strain_colors(np.array([-1.0, 0.0, 1.0]))
            labels = [f"compressed {limit} or more", "at rest", f"stretched {limit} or more"]
            title = "spring colours: strain"
        if self.legend is not None:
            self.legend.remove()
        handles = [Line2D([], [], color=color, linewidth=2.5) for color in colors]
        self.legend = self.figure.legend(handles, labels, title=title, loc="upper left",
                                         bbox_to_anchor=(0.73, 0.92), fontsize=8,
                                         title_fontsize=8, alignment="left", frameon=False)

    def toggle_instructions(self) -> bool:
        """Show or hide the list of controls; returns whether it is shown."""
        self._help.set_visible(not self._help.get_visible())
        self.redraw()
        return self._help.get_visible()

    @property
    def instructions_shown(self) -> bool:
        """Whether the list of controls is on screen."""
        return self._help.get_visible()

    def redraw(self, full: bool = True) -> None:
        """Render the scene into the window and update the status line.

        full: draw the whole window (after a control changed); False redraws only the scene,
        the status line and the real-time factor over the saved rest of the window.
        """
        if self.closed:
            return
        positions = None if self.sim is None else self.sim.x[0]
        self._image.set_data(self.renderer.render_rgba(positions))
        unstable = self.sim is not None and bool(self.sim.unstable[0])
        self.status_line.set_text(
            f"t = {self.time:6.2f} s   dt = {1e3 * self.params.dt:.3g} ms"
            f"   bodies: {len(self.bodies)}   particles: {self.num_particles}"
            + ("   UNSTABLE: clear (x) or lower the time step (-)" if unstable else ""))
        self.attached_text.set_text(
            f"next attached body: {self.attached_count} "
            f"cube{'s' if self.attached_count > 1 else ''}, {self.attached_layout}")
        rate = self.real_time_factor
        self.rate_text.set_text(
            "real-time factor: measuring" if rate is None else
            f"real-time factor: {rate[0]:.2f}\n(simulated s per wall-clock s,\n"
            f" measured over the last {rate[1]:.1f} s)")
        canvas = self.figure.canvas
        if full or self._background is None:
            canvas.draw_idle()
        else:
            canvas.restore_region(self._background)
            self._draw_animated()
            canvas.blit(self.figure.bbox)

    def _on_draw(self, event) -> None:
        """After a full draw (which leaves the animated artists out): save the picture of the
        window without them, then draw them on it."""
        if self._saving or event.canvas is not self.figure.canvas:
            return
        self.full_draws += 1
        self._background = self.figure.canvas.copy_from_bbox(self.figure.bbox)
        self._draw_animated()

    def _draw_animated(self) -> None:
        for artist in self._animated:
            self.figure.draw_artist(artist)

    def screenshot(self, path) -> Path:
        """Save the whole viewer window (scene, buttons, sliders) as an image file; returns path."""
        path = Path(path)
        # A saved figure leaves out animated artists: drawn with the rest this once, and not
        # again on top by _on_draw.
        self._saving = True
        for artist in self._animated:
            artist.set_animated(False)
        try:
            self.figure.savefig(path, dpi=self.figure.dpi)
        finally:
            for artist in self._animated:
                artist.set_animated(True)
            self._saving = False
            self._background = None  # savefig may have drawn the canvas at another size
        return path

    # ------------------------------------------------------------------------------ running
    def _on_key(self, event) -> None:
        method = self._keys.get(event.key)
        if method is not None:
            getattr(self, method)()

    def run(self) -> None:
        """Animate in real time (one step every frame_interval) until the window is closed."""
        self._timer = self.figure.canvas.new_timer(interval=int(round(1000 * self.frame_interval)))
        self._timer.add_callback(self.step)
        self._timer.start()
        self._plt.show()

    def _stop(self) -> None:
        if self._timer is not None:
            self._timer.stop()
            self._timer = None
        self.closed = True

    def quit(self) -> None:
        """Stop the animation and close the window."""
        self._stop()
        self._plt.close(self.figure)


class HumanWindow:
    """A window showing an env's frames, for render_mode="human"."""

    def __init__(self, title: str = "msenv"):
        import matplotlib.pyplot as plt

        self._plt = plt
        self.figure = plt.figure(title)
        self._axes = self.figure.add_axes((0.0, 0.0, 1.0, 1.0))
        self._axes.set_axis_off()
        self._image = None

    def show(self, frame: np.ndarray) -> None:
        """Display one (H, W, 3) uint8 frame and let the window process its events."""
        if self._image is None:
            self._image = self._axes.imshow(frame, interpolation="nearest")
            height, width = frame.shape[:2]
            self.figure.set_size_inches(width / self.figure.dpi, height / self.figure.dpi)
            self._plt.show(block=False)
        else:
            self._image.set_data(frame)
        self.figure.canvas.draw_idle()
        self.figure.canvas.flush_events()

    def close(self) -> None:
        """Close the window."""
        self._plt.close(self.figure)


def main(argv=None) -> None:
    """msenv-view: the interactive mass-spring viewer (or, headless, one screenshot of it).

    Without a display or an interactive matplotlib backend it says what is missing on stderr and
    exits with status 1 (unless --headless-screenshot is given).
    """
    parser = argparse.ArgumentParser(prog="msenv-view", description=main.__doc__,
                                     epilog=instructions(),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--style", choices=STYLES, default="springs", help="initial view style")
    parser.add_argument("--spring-colors", choices=SPRING_COLORINGS, default="type",
                        help="initial spring colouring: by type or by strain")
    parser.add_argument("--seed", type=int, default=0, help="seed for where new bodies appear")
    parser.add_argument("--headless-screenshot", type=Path, metavar="PATH",
                        help="without a display: drop a cube and then four cubes onto it, "
                             "simulate 1.5 s, save the window to PATH and exit")
    args = parser.parse_args(argv)
    if args.headless_screenshot is not None:
        import matplotlib

        matplotlib.use("Agg")
        viewer = Viewer(style=args.style, seed=args.seed, spring_colors=args.spring_colors)
        viewer.add_cube()
        for _ in range(int(round(0.75 / FRAME_SECONDS))):
            viewer.step()
        viewer.add_four_cubes()
        for _ in range(int(round(0.75 / FRAME_SECONDS))):
            viewer.step()
        print(f"wrote {viewer.screenshot(args.headless_screenshot)}")
        viewer.quit()
        return
    problem = window_problem()
    if problem is not None:
        print(problem, file=sys.stderr)
        raise SystemExit(1)
    viewer = Viewer(style=args.style, seed=args.seed, spring_colors=args.spring_colors)
    viewer.add_cube()
    viewer.run()


if __name__ == "__main__":
    main()
