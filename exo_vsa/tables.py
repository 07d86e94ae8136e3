"""A simulation log as a table: one row per tick, one column per signal, the unit in its name.

Column names are ``<signal>[_<component>]_<unit>``, SI units, e.g. ``t_s``,
``q_shoulder_flexion_rad``, ``stiffness_elbow_flexion_Nm_per_rad``, ``hand_position_x_m``,
``current_m2_elbow_flexion_A``, ``cartesian_stiffness_xy_N_per_m``; event flags end in
``_flag`` (0/1) and the allocator's status in ``_code`` (1 solved, 0 safe command, -1 no solve).
Unit spellings: ``rad``, ``rad_per_s``, ``rad_per_s2``, ``m``, ``s``, ``Nm``, ``Nm_per_rad``,
``N_per_m``, ``A``.

:func:`log_columns` needs numpy only; :func:`to_dataframe`, :func:`write_csv` and
:func:`write_parquet` need the ``tables`` extra (pandas, pyarrow) and say so when it is missing
(:class:`~exo_vsa.exceptions.MissingExtraError`). The Parquet file carries the log's metadata
(task, joints, hand frame, dt, metrics) and every column's unit in its schema metadata under
the key ``exo_vsa``.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.exceptions import MissingExtraError
from exo_vsa.sim.recorder import COLUMNS
from exo_vsa.units import jsonable

#: Unit spellings in column names, from the recorder's SI units (:data:`COLUMNS`).
_SUFFIX = {
    "N·m": "Nm",
    "N·m/rad": "Nm_per_rad",
    "N·m·s/rad": "Nms_per_rad",
    "rad/s": "rad_per_s",
    "rad/s^2": "rad_per_s2",
    "N/m": "N_per_m",
    "-": "flag",
}
#: Arrays a log holds beyond the recorder's columns (derived after the run, or merged).
_DERIVED = {
    "hand_position": ("hand", "m"),
    "interaction_torque": ("joint", "Nm"),
    "current": ("motor", "A"),
    "motor_speed": ("motor", "rad_per_s"),
    "allocator_status": ("tick", "code"),
    "arm_q": ("joint", "rad"),
    "arm_v": ("joint", "rad_per_s"),
    "arm_a": ("joint", "rad_per_s2"),
}
#: The cuffs of a ``"cuff"`` column, in its row order.
CUFF_NAMES = ("upper_arm", "forearm")
_AXES = "xyz"


def declared_units() -> dict[str, tuple[str, str]]:
    """Log array name -> (shape kind, unit in column names): the recorder's declared columns
    (:data:`exo_vsa.sim.recorder.COLUMNS`, one source of truth) and the derived arrays."""
    units = {c.name: (c.shape, _SUFFIX.get(c.unit, c.unit)) for c in COLUMNS}
    units.update(_DERIVED)
    return units


def column_units(log: Any) -> dict[str, tuple[np.ndarray, str]]:
    """Column name -> (1-D column, unit) for every log array (numpy only; module docstring).

    Arrays the table does not know keep their name (``_<index>`` per column), unit ``""``.
    """
    joints = list(log.joint_names)
    out: dict[str, tuple[np.ndarray, str]] = {}

    def split(name: str, unit: str, array: np.ndarray, labels: list[str]) -> None:
        for i, label in enumerate(labels):
            out[f"{name}_{label}_{unit}"] = (array[:, i], unit)

    units = declared_units()
    ordered = sorted(log.arrays.items(), key=lambda item: item[0] != "t")  # time first
    for name, value in ordered:
        array = np.asarray(value)
        shape, unit = units.get(name, ("", ""))
        if shape == "tick":
            out[f"{name}_{unit}"] = (array, unit)
        elif shape in ("joint", "dof"):
            width = array.shape[1]
            labels = joints if width == len(joints) else [f"dof{i}" for i in range(width)]
            split(name, unit, array, labels)
        elif shape == "motor":
            split(name, unit, array, [f"m{m}_{j}" for m in (1, 2) for j in joints])
        elif shape == "hand":
            split(name, unit, array, list(_AXES))
        elif shape == "cuff" and array.ndim == 3 and array.shape[1] == len(CUFF_NAMES):
            for c, cuff in enumerate(CUFF_NAMES):
                for k, axis in enumerate(_AXES):
                    out[f"{name}_{cuff}_{axis}_{unit}"] = (array[:, c, k], unit)
        elif shape == "matrix":
            for r, row in enumerate(_AXES):
                for c, col in enumerate(_AXES):
                    out[f"{name}_{row}{col}_{unit}"] = (array[:, r, c], unit)
        elif array.ndim == 1:
            out[name] = (array, "")
        else:
            flat = array.reshape(array.shape[0], -1)
            for i in range(flat.shape[1]):
                out[f"{name}_{i}"] = (flat[:, i], "")
    return out


def log_columns(log: Any) -> dict[str, np.ndarray]:
    """The log's arrays as named 1-D columns, the unit in each name (numpy only)."""
    return {name: column for name, (column, _) in column_units(log).items()}


def metadata(log: Any) -> dict[str, Any]:
    """The log's metadata as JSON-ready values: task, joints, hand frame, dt [s], metrics."""
    return {
        "task": log.task,
        "joint_names": list(log.joint_names),
        "hand_frame": log.hand_frame,
        "dt_s": log.dt,
        "error": log.error,
        "metrics": jsonable(log.metrics),
    }


def require(package: str, purpose: str) -> Any:
    """Import ``package`` from the ``tables`` extra, or raise :class:`MissingExtraError`."""
    try:
        return importlib.import_module(package)
    except ImportError as error:
        raise MissingExtraError(package, "tables", purpose) from error


def to_dataframe(log: Any) -> Any:
    """The log as a ``pandas.DataFrame`` (one row per tick); ``df.attrs`` holds
    :func:`metadata`.

    Raises:
        MissingExtraError: pandas is not installed.
    """
    pd = require("pandas", "SimLog.to_dataframe()")
    frame = pd.DataFrame(log_columns(log))
    frame.attrs.update(metadata(log))
    return frame


def write_csv(log: Any, path: str | Path) -> Path:
    """Write the log as CSV (a header row of unit-bearing names); returns the path.

    Raises:
        MissingExtraError: pandas is not installed.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    to_dataframe(log).to_csv(path, index=False, float_format="%.9g")
    return path


def write_parquet(log: Any, path: str | Path) -> Path:
    """Write the log as Parquet with :func:`metadata` and the column units in the schema
    metadata (key ``exo_vsa``); returns the path.

    Raises:
        MissingExtraError: pandas or pyarrow is not installed.
    """
    pa = require("pyarrow", "exo-vsa export --parquet")
    parquet = require("pyarrow.parquet", "exo-vsa export --parquet")
    columns = column_units(log)
    table = pa.table({name: np.ascontiguousarray(value) for name, (value, _) in columns.items()})
    info = metadata(log)
    info["units"] = {name: unit for name, (_, unit) in columns.items()}
    schema_metadata = dict(table.schema.metadata or {})
    schema_metadata[b"exo_vsa"] = json.dumps(info, allow_nan=False).encode()
    table = table.replace_schema_metadata(schema_metadata)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    parquet.write_table(table, path)
    return path
