"""Where Ray is not installed, its entry points say how to install it, in one line."""

import importlib.util

import pytest

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is not None,
                                reason="Ray is installed")


def test_msenv_rllib_asks_for_the_rllib_extra(capsys):
    from agents.rllib import main

    with pytest.raises(SystemExit) as exit_info:
        main(["ppo_hold_height"])
    assert exit_info.value.code == 2
    assert 'pip install "msenv[rllib]"' in capsys.readouterr().err


def test_results_on_ray_ask_for_the_rllib_extra(tmp_path, capsys):
    from agents.results import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--ray", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert 'pip install "msenv[rllib]"' in capsys.readouterr().err


def test_msenv_rllib_module_names_the_extra():
    with pytest.raises(ImportError, match=r'pip install "msenv\[rllib\]"'):
        import msenv.rllib  # noqa: F401
