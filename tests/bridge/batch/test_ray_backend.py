"""bridge.batch.ray_backend without Ray installed: ``sitl batch --ray`` says how, exit 2."""

import sys
from pathlib import Path

import pytest

from bridge.batch.ray_backend import INSTALL_HINT, RayMissingError, RayRunner
from bridge.cli.main import main

MISSION = Path(__file__).parents[3] / "missions" / "book-scenario.plan"


def test_without_ray_the_runner_and_the_command_say_how_to_install_it(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.setitem(sys.modules, "ray", None)  # (import ray: ImportError)
    with pytest.raises(RayMissingError, match=r"pip install 'sitl-bridge\[ray\]'"):
        RayRunner("local", 1)
    suite = tmp_path / "s.toml"
    suite.write_text(f'[defaults]\nmission = "{MISSION}"\nduration_s = 1.0\n')
    status = main(["batch", str(suite), "--ray", "--out", str(tmp_path / "out")])
    assert status == 2
    assert INSTALL_HINT in capsys.readouterr().err
