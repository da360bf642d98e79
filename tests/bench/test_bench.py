"""msenv-bench --quick: every section runs, every expected row is there, every figure is sane.

No timing assertions: the figures depend on the machine and its load. One quick run of all
sections (through the CLI, as a user runs it) is shared by the tests.
"""

import json
import math

import pytest

from msenv.bench import cli, mujoco_peer, physics

PHYSICS_MSENV = {(1, 1), (1, 64), (1, 1024), (2, 1), (2, 64), (3, 1), (3, 64)}
PHYSICS_MUJOCO = {(1, 1), (2, 1), (3, 1), (1, 64), (2, 64), (3, 64)}
ENVS = {
    ("gymnasium.make single env (default wrappers)", 1),
    ("gymnasium.make single env, msenv/SoftLanding-v0", 1),
    *(("native vector env (make_vec, vector_entry_point)", b) for b in (2, 16, 64, 1024)),
    ("Gymnasium SyncVectorEnv over gymnasium.make", 64),
    ("Gymnasium AsyncVectorEnv over gymnasium.make", 2),
    *((f"{env_id}: {kind}", 1 if kind.startswith("gymnasium.make") else 16)
      for env_id in ("msenv/Walker-v0", "msenv/Jumper-v0", "msenv/Carrier-v0", "msenv/Pusher-v0",
                     "msenv/RopeReach-v0", "msenv/ClothFold-v0")
      for kind in ("gymnasium.make single env", "native vector env", "Gymnasium SyncVectorEnv")),
}
TRAIN_KINDS = ("DummyVecEnv", "SubprocVecEnv", "msenv.sb3.make_vec_env")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    cli.main(["all", "--quick", "--no-figure", "--out", str(out)])
    return json.loads((out / "bench-all-quick.json").read_text())


def _rows(result, section):
    return [row for row in result["rows"] if row["section"] == section]


def test_machine_info(result):
    info = result["machine"]
    for key in ("cpu", "cores", "python", "numpy", "numba", "gymnasium"):
        assert info[key], key
    assert result["quick"] is True
    assert set(result["seconds"]) == set(cli.SECTIONS)


def test_every_figure_is_finite_and_positive(result):
    for row in result["rows"]:
        for key, value in row.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                assert math.isfinite(value) and value > 0, (row["name"], key, value)


def test_physics_rows(result):
    rows = _rows(result, "physics")
    names = [row["name"] for row in rows]
    assert "seed loop, plain Python (explicit Euler)" in names
    assert "import + first step, cold (compiles the kernel)" in names
    assert "import + first step, warm (cached kernel)" in names
    msenv = {(r["resolution"], r["num_envs"]) for r in rows
             if r["name"] == "msenv Simulator (semi-implicit)"}
    assert msenv == PHYSICS_MSENV
    for row in rows:
        if "particle_substeps_per_s" in row and row["engine"] != "msenv-contact":
            assert row["body_substeps_per_s"] > 0
    muscles = [r for r in rows if r["engine"] == "msenv-muscles"]
    assert [r["num_envs"] for r in muscles] == [1, 64]  # the quick run's batches
    for row in muscles:  # measured against the same bodies without muscles
        assert row["cost_over_passive"] == pytest.approx(
            row["passive_particle_substeps_per_s"] / row["particle_substeps_per_s"])
    contact = [(r["scene"], r["num_envs"]) for r in rows if r["engine"] == "msenv-contact"]
    assert contact == [("two cubes", 1), ("two cubes", 64), ("4 bodies", 1),
                       ("2 rows of 4 cubes", 16), ("2 rows of 16 cubes", 16)]
    for row in rows:
        if row["engine"] == "msenv-contact":  # measured against the same bodies far apart
            assert row["contact_over_apart"] == pytest.approx(
                row["particle_substeps_per_s"] / row["apart_particle_substeps_per_s"])
    thin = [(r["body"], r["num_envs"]) for r in rows if r["engine"] == "msenv-thin"]
    assert thin == [(name, b) for b in (1, 16) for name in physics.THIN_BODIES]
    cubes = {r["num_envs"]: r for r in rows if r["engine"] == "msenv-thin" and r["body"] == "cube"}
    for row in rows:
        if row["engine"] == "msenv-thin" and row["body"] != "cube":  # against the cube's cost
            assert row["cost_over_cube"] == pytest.approx(
                cubes[row["num_envs"]]["particle_substeps_per_s"] / row["particle_substeps_per_s"])
            assert row["met"] in ("yes", "no")
    mujoco = [r for r in rows if r["engine"] == "mujoco"]
    if not mujoco_peer.available():
        assert [r["note"] for r in mujoco] == [mujoco[0]["note"]]
        assert "not installed" in mujoco[0]["note"]
        return
    check = next(r for r in mujoco if r["name"] == "MuJoCo tendon spring check")
    assert check["zero_crossings_1s"] >= 4, "a stretched MuJoCo tendon must oscillate"
    measured = {(r["resolution"], r["num_envs"]) for r in mujoco if "particle_substeps_per_s" in r}
    assert measured == PHYSICS_MUJOCO
    for row in mujoco:
        if "particle_substeps_per_s" in row:
            assert row["msenv_over_mujoco"] > 0  # msenv measured at the same (resolution, B)
    target = next(r for r in mujoco if (r.get("resolution"), r.get("num_envs")) == (1, 1)
                  and "particle_substeps_per_s" in r)
    assert target["target"] == ">= 10x" and target["met"] in ("yes", "no")


def test_envs_rows(result):
    rows = _rows(result, "envs")
    assert {(r["name"], r["num_envs"]) for r in rows} == ENVS
    for row in rows:
        assert row["env_steps_per_s"] > 0
    for row in rows:
        if "Sync" in row["name"] or "Async" in row["name"]:
            assert row["native_over_this"] > 0
    native = {r["num_envs"]: r for r in rows if r["name"].startswith("native")}
    for row in rows:
        if row["name"].endswith(": Gymnasium SyncVectorEnv"):  # each task's, at the same B
            assert row["met"] in ("yes", "no") and row["native_over_this"] > 0
    assert native[1024]["met"] in ("yes", "no")
    assert native[1024]["physics_only_steps_per_s"] > 0


def test_render_rows(result):
    rows = _rows(result, "render")
    assert {(r["resolution"], r["style"]) for r in rows} == {
        (1, "springs"), (1, "shaded"), (4, "springs"), (4, "shaded")}
    for row in rows:
        assert row["fps"] > 0 and row["mplot3d_fps"] > 0


def test_train_rows(result):
    rows = _rows(result, "train")
    assert [r["name"].rsplit(", ", 1)[1] for r in rows] == list(TRAIN_KINDS)
    assert len({r["num_envs"] for r in rows}) == 1, "same n_envs for all three"
    for row in rows:
        assert row["train_steps_per_s"] > 0
    assert all(row["msenv_over_this"] > 0 for row in rows[:2])


def test_scaling_figure(result, tmp_path):
    path = tmp_path / "scaling.png"
    physics.scaling_figure(_rows(result, "physics"), path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_quick_writes_no_figure_by_default(monkeypatch, tmp_path):
    calls = []
    monkeypatch.setattr(physics, "run", lambda quick: [dict(section="physics", name="x")])
    monkeypatch.setattr(physics, "scaling_figure", lambda rows, path: calls.append(path))
    cli.main(["physics", "--quick", "--out", str(tmp_path)])
    assert calls == []
    cli.main(["physics", "--quick", "--out", str(tmp_path), f"--figure={tmp_path / 'f.png'}"])
    assert calls == [tmp_path / "f.png"]


def test_mujoco_rows_skip_without_mujoco(monkeypatch):
    monkeypatch.setattr(mujoco_peer, "mujoco", None)
    rows = physics.peer_rows(True, {})
    assert len(rows) == 1 and "mujoco not installed" in rows[0]["note"]


@pytest.mark.parametrize("name", list(physics.THIN_BODIES))
def test_the_cloth_and_rope_rows_bodies_stay_stable_over_a_cycle(name):
    # The rows time whatever state the bodies are in; a body flagged unstable is put back
    # to its last good state every substep and would be timed frozen.
    from msenv.bench.mujoco_peer import CYCLE_SECONDS
    from msenv.physics import Simulator

    body, params = physics.thin_body(name)
    sim = Simulator(body, params)
    sim.step(round(CYCLE_SECONDS / params.dt))
    assert not sim.unstable[0]
    assert (sim.x[0, :, 1] < body.positions[:, 1].max() - 0.2).any()  # it swung or fell
