"""The viewer, driven headless through its own buttons, sliders, keys and methods."""

import matplotlib

matplotlib.use("Agg")

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backend_bases import KeyEvent, MouseEvent  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402

from msenv.physics import SpringType  # noqa: E402
from msenv.render.renderer import SPRING_TYPE_COLORS, strain_colors  # noqa: E402
from msenv.render.viewer import (CONTROLS, RATE_WINDOW, SIZE_FACTOR, TIME_STEP_FACTOR,  # noqa: E402
                                 Viewer, instructions)


@pytest.fixture
def viewer():
    viewer = Viewer(frame_size=(160, 120))
    yield viewer
    viewer.quit()


class FakeClock:
    """A wall clock that moves only when told to."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def click_at(viewer, axes, fraction):
    """Press and release the mouse at (fraction, 0.5) of `axes`, as a user would."""
    x, y = axes.transAxes.transform((fraction, 0.5))
    canvas = viewer.figure.canvas
    MouseEvent("button_press_event", canvas, x, y, button=1)._process()
    MouseEvent("button_release_event", canvas, x, y, button=1)._process()


def click(viewer, name):
    """Press and release the mouse over the middle of a button."""
    click_at(viewer, viewer.buttons[name].ax, 0.5)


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
    viewer.set_slider("mass", 2.5)
    viewer.set_slider("k_regular", 1e3)
    viewer.set_slider("k_face", 1e2)
    viewer.set_slider("k_diagonal", 1e4)
    viewer.set_slider("damping", 7.0)
    viewer.set_slider("drag", 0.5)
    np.testing.assert_allclose(viewer.sim.mass, [2.5])
    np.testing.assert_allclose(viewer.sim.stiffness, [[1e3, 1e2, 1e4]])
    assert viewer.sim.params.damping == pytest.approx(7.0)
    assert viewer.sim.params.drag == pytest.approx(0.5)


def test_stiffness_sliders_show_the_applied_value_in_newtons_per_metre(viewer):
    viewer.add_cube()
    assert viewer.sliders["k_regular"].valtext.get_text() == "2,000 N/m"  # the default
    # The track spans 10 to 100,000 N/m on a log scale: three quarters along is 10,000 N/m.
    click_at(viewer, viewer.sliders["k_regular"].ax, 0.75)
    applied = viewer.sim.stiffness[0, SpringType.REGULAR]
    assert applied == pytest.approx(1e4, rel=0.02)
    assert viewer.sliders["k_regular"].valtext.get_text() == f"{applied:,.0f} N/m"
    assert viewer.slider_value("k_regular") == pytest.approx(applied)


def test_sliders_follow_values_set_by_methods(viewer):
    viewer.set_stiffness(k_face=500.0)
    viewer.set_mass(3.0)
    assert viewer.sliders["k_face"].valtext.get_text() == "500 N/m"
    assert viewer.slider_value("k_face") == pytest.approx(500.0)
    assert viewer.sliders["mass"].valtext.get_text() == "3 kg"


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


def test_every_button_shows_its_key(viewer):
    for name, label, keys, _, _ in CONTROLS:
        assert viewer.buttons[name].label.get_text() == f"{label} ({keys[0]})"


def legend_entries(viewer):
    """(labels, RGB colours) of the spring-colour legend."""
    labels = [text.get_text() for text in viewer.legend.get_texts()]
    colors = [to_rgb(handle.get_color()) for handle in viewer.legend.legend_handles]
    return labels, np.array(colors)


def test_legend_names_the_spring_type_colours(viewer):
    labels, colors = legend_entries(viewer)
    assert [label.split()[0] for label in labels] == ["REGULAR", "FACE", "DIAGONAL"]
    np.testing.assert_allclose(colors, SPRING_TYPE_COLORS[list(SpringType)])
    assert "type" in viewer.legend.get_title().get_text()


def test_strain_colouring_has_its_own_legend(viewer):
    press(viewer, "s")
    assert viewer.renderer.spring_colors == "strain"
    labels, colors = legend_entries(viewer)
    assert labels == ["compressed 20 % or more", "at rest", "stretched 20 % or more"]
    np.testing.assert_allclose(colors, strain_colors(np.array([-1.0, 0.0, 1.0])))
    click(viewer, "colors")
    assert viewer.renderer.spring_colors == "type"
    assert legend_entries(viewer)[0][0].startswith("REGULAR")


def test_real_time_factor_is_measured_over_the_recent_window():
    clock = FakeClock()
    viewer = Viewer(frame_size=(160, 120), clock=clock)
    try:
        viewer.add_cube()
        assert viewer.real_time_factor is None
        assert "measuring" in viewer.rate_text.get_text()
        frame_time = viewer.substeps_per_frame * viewer.params.dt  # simulated s per frame
        for _ in range(20):  # half real time: each frame takes twice its simulated time
            clock.now += 2 * frame_time
            viewer.step()
        factor, span = viewer.real_time_factor
        assert factor == pytest.approx(0.5)
        assert RATE_WINDOW <= span < RATE_WINDOW + 2 * frame_time + 1e-9
        text = viewer.rate_text.get_text()
        assert "real-time factor: 0.50" in text and "simulated s per wall-clock s" in text
        assert f"last {span:.1f} s" in text
        for _ in range(10):  # now a quarter of real time: the older frames leave the window
            clock.now += 4 * frame_time
            viewer.step()
        assert viewer.real_time_factor[0] == pytest.approx(0.25)
        assert "real-time factor: 0.25" in viewer.rate_text.get_text()
    finally:
        viewer.quit()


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
