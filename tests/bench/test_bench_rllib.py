"""msenv-bench rllib --quick: both vectorizations at 1 and 2 env runners, every figure sane.

No timing assertions: the figures depend on the machine and its load.
"""

import json
import math

import pytest

pytest.importorskip("ray.rllib")
pytest.importorskip("torch")

from msenv.bench import cli  # noqa: E402


def test_rllib_section_measures_native_and_default_vectorization(tmp_path):
    cli.main(["rllib", "--quick", "--no-figure", "--out", str(tmp_path)])
    result = json.loads((tmp_path / "bench-rllib-quick.json").read_text())
    rows = result["rows"]
    assert [(row["env_runners"], "native" in row["name"]) for row in rows] == [
        (1, True), (1, False), (2, True), (2, False)]
    assert len({row["envs_per_runner"] for row in rows}) == 1
    for row in rows:
        assert math.isfinite(row["env_steps_per_s"]) and row["env_steps_per_s"] > 0
    for native, default in zip(rows[::2], rows[1::2]):
        assert native["native_over_default"] == pytest.approx(
            native["env_steps_per_s"] / default["env_steps_per_s"])
    assert result["machine"]["ray"]
    assert set(result["seconds"]) == {"rllib"}
