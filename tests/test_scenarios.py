"""Every known-answer scenario scores exactly what its closed-form derivation says."""

import pytest

from synthsurg.cli import main
from synthsurg.scenarios import SCENARIOS, run


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_scenario_answers(name, tmp_path):
    got, wrong = run(SCENARIOS[name], tmp_path / name)
    assert wrong == []
    assert got["n_frames_rob"] == SCENARIOS[name].expected["n_frames_rob"]


def test_scenarios_cli(tmp_path, capsys):
    assert main(["scenarios", "--list"]) == 0
    assert "drift-fail" in capsys.readouterr().out
    assert main(["scenarios", "--run", "constant-shift", "--out", str(tmp_path)]) == 0
    assert main(["scenarios", "--run", "nope", "--out", str(tmp_path)]) == 2
