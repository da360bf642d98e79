"""The extras install what their tools import."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _extras() -> dict:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def test_the_dev_extra_has_hypothesis_for_property_based_tests():
    assert any(requirement.startswith("hypothesis") for requirement in _extras()["dev"])


def test_the_zoo_extra_has_what_rl_zoo3_enjoy_imports_undeclared():
    assert "requests" in _extras()["zoo"]
