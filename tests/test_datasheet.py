"""Tests of the datasheet and its command line."""

import json
import math

import pytest

from exo_vsa.actuator import DSOVSAParams, datasheet
from exo_vsa.cli import main


def test_datasheet_values():
    """Table II row: 0-inf stiffness, 30 deg, 55.7 N·m, 1.47 J; crossover near 26 mm."""
    sheet = datasheet(DSOVSAParams())
    assert sheet["stiffness_min_Nm_per_rad"] == 0.0
    assert sheet["stiffness_max_Nm_per_rad"] == math.inf
    assert sheet["deflection_range_deg"] == pytest.approx(30.0)
    assert sheet["nominal_torque_Nm"] == 55.7
    assert sheet["max_elastic_energy_J"] == pytest.approx(1.47, abs=0.005)
    assert sheet["crossover_pivot_mm"] == pytest.approx(26.0, abs=0.5)


def test_cli_json_is_valid_json(capsys):
    """--json prints strict JSON; the unbounded stiffness is null."""
    assert main(["datasheet", "--json"]) == 0
    text = capsys.readouterr().out
    data = json.loads(text, parse_constant=lambda name: pytest.fail(f"bare {name}"))
    assert data["stiffness_max_Nm_per_rad"] is None
    # the dynamic column of Table II, simulated: the 0 -> 60 mm step's 90 % rise, 0.82 s
    assert data["stiffness_variation_time_s"] == pytest.approx(0.82, rel=0.03)
    assert data["stiffness_at_30mm_Nm_per_deg"] == pytest.approx(0.321, rel=5e-3)


def test_cli_plot_writes_pngs(tmp_path, capsys):
    """--plot DIR writes the two Fig. 3 curves as PNG files."""
    assert main(["datasheet", "--plot", str(tmp_path)]) == 0
    for name in ("stiffness_vs_pivot.png", "max_deflection_vs_pivot.png"):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    assert "N·m/deg" in capsys.readouterr().out


def test_datasheet_json_with_plots_is_valid_json(tmp_path, capsys):
    """--plot DIR --json: stdout is the JSON alone; the "wrote" lines go to stderr."""
    assert main(["datasheet", "--json", "--plot", str(tmp_path)]) == 0
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert data["nominal_torque_Nm"] == 55.7
    assert "wrote" in captured.err
