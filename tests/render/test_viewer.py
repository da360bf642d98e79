"""The viewer, driven headless through its own buttons, sliders, keys and methods."""

import matplotlib

matplotlib.use("Agg")

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backend_bases import KeyEvent, MouseEvent  # noqa: E402

from msenv.render.viewer import (CONTROLS, SIZE_FACTOR, TIME_STEP_FACTOR, Viewer,  # noqa: E402
                                 instructions)


@pytest.fixture
def viewer():
    viewer = Viewer(frame_size=(160, 120))
    yield viewer
    viewer.quit()


def click(viewer, name):
    """Press and release the mouse over the middle of a button, as a user would."""
    axes = viewer.buttons[name].ax
    x, y = axes.transAxes.transform((0.5, 0.5))
    canvas = viewer.figure.canvas
    MouseEvent("button_press_event", canvas, x, y, button=1)._process()
    MouseEvent("button_release_event", canvas, x, y, button=1)._process()


def press(viewer, key):
    KeyEvent("key_press_event", viewer.figure.canvas, key)._process()


def test_cube_button_adds_a_body(viewer):
    click(viewer, "cube")
    assert len(viewer.bodies) == 1
    assert viewer.num_particles == viewer.sim.body.num_particles == 8


def test_four_cubes_button_adds_four_attached_cubes(viewer):
    viewer.add_cube()
    click(viewer, "four_cubes")
    assert len(viewer.bodies) == 2
    assert viewer.sim.body.num_particles == 8 + 18
    assert viewer.sim.body.num_cells == 1 + 4


def test_new_bodies_appear_in_mid_air_apart(viewer):
    for _ in range(3):
        viewer.add_cube()
    x = viewer.sim.x[0]
    assert (x[:, 1] > 0.9).all()
    boxes = [(x[k:k + 8].min(axis=0), x[k:k + 8].max(axis=0)) for k in (0, 8, 16)]
    for i in range(3):
        for j in range(i):
            apart = np.any(boxes[i][1] < boxes[j][0]) or np.any(boxes[j][1] < boxes[i][0])
            assert apart


def test_clear_button_empties_the_scene(viewer):
    viewer.add_cube()
    viewer.add_four_cubes()
    click(viewer, "clear")
    assert viewer.bodies == [] and viewer.sim is None and viewer.num_particles == 0
    viewer.step()  # an empty scene still animates


def test_time_step_buttons_change_dt_by_the_documented_factor(viewer):
    viewer.add_cube()
    dt = viewer.params.dt
    click(viewer, "faster")
    assert viewer.sim.params.dt == pytest.approx(dt * TIME_STEP_FACTOR)
    click(viewer, "slower")
    click(viewer, "slower")
    assert viewer.sim.params.dt == pytest.approx(dt / TIME_STEP_FACTOR)
    viewer.add_cube()  # bodies created later use the current time step
    assert viewer.sim.params.dt == pytest.approx(dt / TIME_STEP_FACTOR)


def test_size_buttons_scale_masses_and_springs(viewer):
    mass_size, spring_width = viewer.renderer.mass_size, viewer.renderer.spring_width
    click(viewer, "bigger_masses")
    click(viewer, "thinner_springs")
    assert viewer.renderer.mass_size == pytest.approx(mass_size * SIZE_FACTOR)
    assert viewer.renderer.spring_width == pytest.approx(spring_width / SIZE_FACTOR)


def test_style_button_switches_the_view(viewer):
    click(viewer, "style")
    assert viewer.renderer.style == "shaded"
    click(viewer, "style")
    assert viewer.renderer.style == "springs"


def test_sliders_change_mass_and_spring_constants_of_the_simulation(viewer):
    viewer.add_cube()
    viewer.sliders["mass"].set_val(2.5)
    viewer.sliders["k_regular"].set_val(3.0)
    viewer.sliders["k_face"].set_val(2.0)
    viewer.sliders["k_diagonal"].set_val(4.0)
    viewer.sliders["damping"].set_val(7.0)
    viewer.sliders["drag"].set_val(0.5)
    np.testing.assert_allclose(viewer.sim.mass, [2.5])
    np.testing.assert_allclose(viewer.sim.stiffness, [[1e3, 1e2, 1e4]])
    assert viewer.sim.params.damping == 7.0 and viewer.sim.params.drag == 0.5


def test_methods_change_mass_and_spring_constants(viewer):
    viewer.add_cube()
    viewer.set_mass(3.0)
    viewer.set_stiffness(k_face=500.0)
    np.testing.assert_allclose(viewer.sim.mass, [3.0])
    np.testing.assert_allclose(viewer.sim.stiffness[0, 1], 500.0)


def test_stepping_advances_the_physics(viewer):
    viewer.add_cube()
    height = viewer.sim.centroid()[0, 1]
    for _ in range(5):
        viewer.step()
    assert viewer.time == pytest.approx(5 * viewer.substeps_per_frame * viewer.params.dt)
    assert viewer.sim.time[0] > 0
    assert viewer.sim.centroid()[0, 1] < height


def test_viewer_without_a_display_says_what_is_missing_and_fails():
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}
    result = subprocess.run([sys.executable, "-m", "msenv.render.viewer"], env=env,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    message = result.stderr
    assert "cannot open the viewer window" in message
    assert "DISPLAY and WAYLAND_DISPLAY are unset" in message
    assert "xvfb-run" in message and "MPLBACKEND" in message
    assert result.stdout == ""


def test_every_button_has_a_key_listed_in_the_instructions(viewer):
    text = instructions()
    for name, label, keys, _, _ in CONTROLS:
        assert f"{label}: {' or '.join(keys)}" in text
    press(viewer, "c")
    press(viewer, "f")
    assert len(viewer.bodies) == 2
    press(viewer, "i")
    assert viewer.instructions_shown
    click(viewer, "instructions")
    assert not viewer.instructions_shown


def test_quit_closes_the_viewer(viewer):
    import matplotlib.pyplot as plt

    number = viewer.figure.number
    click(viewer, "quit")
    assert viewer.closed
    assert not plt.fignum_exists(number)


def test_screenshot_is_saved(viewer, tmp_path):
    viewer.add_cube()
    viewer.add_four_cubes()
    for _ in range(3):
        viewer.step()
    path = viewer.screenshot(tmp_path / "viewer.png")
    from PIL import Image

    with Image.open(path) as image:
        assert image.format == "PNG"
        assert image.size == (1000, 660)


def test_human_window_shows_frames_and_closes():
    import matplotlib.pyplot as plt

    from msenv.render.viewer import HumanWindow

    window = HumanWindow()
    frame = np.zeros((48, 64, 3), dtype=np.uint8)
    window.show(frame)
    window.show(frame + 100)
    np.testing.assert_array_equal(window._image.get_array(), frame + 100)
    number = window.figure.number
    window.close()
    assert not plt.fignum_exists(number)
