"""A wheel (a non-editable install) has everything the entry points need; the extras install
what their tools import."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _extras() -> dict:
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]


def test_the_wheel_has_every_module_and_the_bundled_configs(tmp_path):
    pytest.importorskip("hatchling")  # the build backend (the dev extra has it)
    source = tmp_path / "source"  # a clean copy: no stale build/ of the work tree gets in
    for name in ("msenv", "agents", "configs"):
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
               "--quiet", "--wheel-dir", str(tmp_path / "dist"), str(source)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    (wheel,) = (tmp_path / "dist").glob("msenv-*.whl")
    shipped = set(zipfile.ZipFile(wheel).namelist())
    expected = {path.relative_to(ROOT).as_posix() for package in ("msenv", "agents")
                for path in (ROOT / package).rglob("*.py") if "__pycache__" not in path.parts}
    expected |= {"agents/configs/" + path.relative_to(ROOT / "configs").as_posix()
                 for path in (ROOT / "configs").rglob("*")
                 if path.suffix in (".py", ".yaml", ".yml")}
    missing = sorted(expected - shipped)
    assert not missing, f"not in the wheel: {missing}"


def test_the_dev_extra_has_hypothesis_for_property_based_tests():
    assert any(requirement.startswith("hypothesis") for requirement in _extras()["dev"])


def test_the_zoo_extra_has_what_rl_zoo3_enjoy_imports_undeclared():
    assert "requests" in _extras()["zoo"]
