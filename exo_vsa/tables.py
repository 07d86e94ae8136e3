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
from exo_vsa.units import jsonable

#: Unit of each per-joint (or per-dof) log array, as written in column names.
JOINT_UNITS = {
    "q": "rad",
    "v": "rad_per_s",
    "a": "rad_per_s2",
    "q_ref": "rad",
    "q_eq": "rad",
    "torque_ff": "Nm",
    "stiffness": "Nm_per_rad",
    "pivot": "m",
    "deflection": "rad",
    "spring_torque": "Nm",
    "patient_torque": "Nm",
    "limit_torque": "Nm",
    "external_torque": "Nm",
    "interaction_torque": "Nm",
    "hard_stop": "flag",
    "limit_contact": "flag",
    "envelope_cut": "flag",
    "rejected": "flag",
    "torque_cut": "flag",
    "rendered_torque": "Nm",
}
#: Hand stiffness matrices (3x3 per tick) [N/m].
MATRIX_NAMES = ("cartesian_stiffness", "target_stiffness", "active_stiffness")
#: Per-motor arrays (M1 columns of every joint, then M2) and their unit.
MOTOR_UNITS = {"current": "A", "motor_speed": "rad_per_s"}
#: Hand-frame vectors (x, y, z in the world) and their unit.
VECTOR_UNITS = {"hand_position": "m", "hand_ref": "m"}
#: Scalars per tick and their unit.
SCALAR_UNITS = {
    "t": "s",
    "allocator_status": "code",
    "allocator_time": "s",
    "tick_time": "s",
}
_AXES = "xyz"


def column_units(log: Any) -> dict[str, tuple[np.ndarray, str]]:
    """Column name -> (1-D column, unit) for every log array (numpy only; module docstring).

    Arrays the table does not know keep their name (``_<index>`` per column), unit ``""``.
    """
    joints = list(log.joint_names)
    out: dict[str, tuple[np.ndarray, str]] = {}

    def split(name: str, unit: str, array: np.ndarray, labels: list[str]) -> None:
        for i, label in enumerate(labels):
            out[f"{name}_{label}_{unit}"] = (array[:, i], unit)

    ordered = sorted(log.arrays.items(), key=lambda item: item[0] != "t")  # time first
    for name, value in ordered:
        array = np.asarray(value)
        if name in SCALAR_UNITS:
            out[f"{name}_{SCALAR_UNITS[name]}"] = (array, SCALAR_UNITS[name])
        elif name in JOINT_UNITS:
            width = array.shape[1]
            labels = joints if width == len(joints) else [f"dof{i}" for i in range(width)]
            split(name, JOINT_UNITS[name], array, labels)
        elif name in MOTOR_UNITS:
            split(name, MOTOR_UNITS[name], array, [f"m{m}_{j}" for m in (1, 2) for j in joints])
        elif name in VECTOR_UNITS:
            split(name, VECTOR_UNITS[name], array, list(_AXES))
        elif name in MATRIX_NAMES:
            for r, row in enumerate(_AXES):
                for c, col in enumerate(_AXES):
                    out[f"{name}_{row}{col}_N_per_m"] = (array[:, r, c], "N_per_m")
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
