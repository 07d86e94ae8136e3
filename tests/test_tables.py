"""Tables out: SimLog.to_dataframe, CSV and Parquet export, units in names and metadata."""

import json

import numpy as np
import pytest

from exo_vsa.cli import main
from exo_vsa.exceptions import MissingExtraError
from exo_vsa.robot import load_exoskeleton
from exo_vsa.sim import SimLog, simulate
from exo_vsa.tables import column_units, require
from exo_vsa.tasks import PassiveROMTask

pd = pytest.importorskip("pandas")


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    directory = tmp_path_factory.mktemp("log")
    log = simulate(load_exoskeleton(), PassiveROMTask(), duration=0.2, out_dir=directory)
    return log, directory


def test_dataframe_has_one_row_per_tick_and_units_in_the_names(saved):
    """to_dataframe: N rows, time first, per-joint columns named <signal>_<joint>_<unit>."""
    log, _ = saved
    frame = log.to_dataframe()
    assert len(frame) == len(log) and frame.columns[0] == "t_s"
    np.testing.assert_array_equal(frame["q_shoulder_flexion_rad"], log.q[:, 1])
    np.testing.assert_array_equal(frame["stiffness_elbow_flexion_Nm_per_rad"], log.stiffness[:, 3])
    np.testing.assert_array_equal(frame["current_m2_elbow_flexion_A"], log.current[:, 7])
    np.testing.assert_array_equal(frame["hand_position_z_m"], log.hand[:, 2])
    assert "cartesian_stiffness_xy_N_per_m" in frame and "hard_stop_elbow_flexion_flag" in frame
    assert frame.attrs["task"] == "passive-rom" and frame.attrs["dt_s"] == log.dt


def test_every_column_has_a_unit(saved):
    """No column of a simulator log is left without a unit."""
    log, _ = saved
    units = {name: unit for name, (_, unit) in column_units(log).items()}
    assert all(units.values()), [name for name, unit in units.items() if not unit]


def test_export_csv_and_parquet_read_back(saved, tmp_path, capsys):
    """exo-vsa export writes CSV and Parquet that read back to the same table; the Parquet
    metadata holds the units and metrics; nothing on stdout."""
    log, directory = saved
    csv, parquet = tmp_path / "log.csv", tmp_path / "log.parquet"
    assert main(["export", str(directory), "--csv", str(csv), "--parquet", str(parquet)]) == 0
    assert capsys.readouterr().out == ""
    frame = SimLog.load(directory).to_dataframe()
    from_csv = pd.read_csv(csv)
    assert list(from_csv.columns) == list(frame.columns)
    np.testing.assert_allclose(from_csv["q_elbow_flexion_rad"], frame["q_elbow_flexion_rad"], 1e-8)
    import pyarrow.parquet as pq

    table = pq.read_table(parquet)
    np.testing.assert_array_equal(table.column("t_s").to_numpy(), log.t)
    info = json.loads(table.schema.metadata[b"exo_vsa"])
    assert info["units"]["stiffness_elbow_flexion_Nm_per_rad"] == "Nm_per_rad"
    assert info["metrics"]["task"] == "passive-rom" and info["joint_names"][3] == "elbow_flexion"


def test_export_without_a_target_is_refused(saved):
    """export with neither --csv nor --parquet exits 2."""
    assert main(["export", str(saved[1])]) == 2


def test_a_missing_extra_names_the_extra_to_install():
    """require() of an absent package raises MissingExtraError with the pip command."""
    with pytest.raises(MissingExtraError, match=r"exo_vsa\[tables\]") as caught:
        require("no_such_package_for_exo_vsa", "a table")
    assert caught.value.extra == "tables" and isinstance(caught.value, ImportError)
