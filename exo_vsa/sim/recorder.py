"""The simulator's log buffer: one record per tick, its growth, and the arrays of a
:class:`~exo_vsa.sim.log.SimLog`.

:data:`COLUMNS` declares every logged quantity once (name, shape, unit, meaning); the row dtype
is built from it, the compiled kernels write the fields by name (:mod:`exo_vsa.sim.kernel`) and
:meth:`Recorder.arrays` turns the buffer into the log's named arrays. Shapes: ``"tick"`` one
value, ``"dof"`` one per velocity index (nv), ``"joint"`` one per actuated joint (n),
``"hand"`` (3,), ``"matrix"`` (3, 3), ``"cuff"`` (2, 3) (one row per cuff). Columns whose
default is NaN start as NaN (a reference or a solve may be absent on a tick).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exo_vsa._numba import record_dtype, records


@dataclass(frozen=True)
class Column:
    """One logged quantity.

    Attributes:
        name: Field name (and the log's array name unless merged, see :meth:`Recorder.arrays`).
        shape: ``"tick"``, ``"dof"``, ``"joint"``, ``"hand"``, ``"matrix"`` or ``"cuff"``.
        unit: SI unit (``"-"`` for flags and counts).
        doc: What it is.
        fill: Initial value (NaN where a tick may not write it).
    """

    name: str
    shape: str
    unit: str
    doc: str
    fill: float = 0.0


COLUMNS: tuple[Column, ...] = (
    Column("t", "tick", "s", "time at the start of the tick"),
    Column("q", "dof", "rad", "configuration at t"),
    Column("v", "dof", "rad/s", "velocity at t"),
    Column("a", "dof", "rad/s^2", "midpoint acceleration of the tick"),
    Column("q_eq", "joint", "rad", "equilibrium the task commanded"),
    Column("torque_ff", "joint", "N·m", "feed-forward torque after the allocated bound"),
    Column("stiffness", "joint", "N·m/rad", "allocated stiffness"),
    Column("pivot", "joint", "m", "pivot position (actuator state)"),
    Column("deflection", "joint", "rad", "q - theta_pos"),
    Column("spring_torque", "joint", "N·m", "actuator torque on the link (implicit)"),
    Column("patient_torque", "joint", "N·m", "the patient's own joint torque"),
    Column("limit_torque", "joint", "N·m", "range-of-motion stop torque"),
    Column("current_1", "joint", "A", "M1 current command"),
    Column("current_2", "joint", "A", "M2 current command"),
    Column("motor_speed_1", "joint", "rad/s", "M1 rotor rate"),
    Column("motor_speed_2", "joint", "rad/s", "M2 rotor rate"),
    Column("hard_stop", "joint", "-", "deflection hard stop engaged (0/1)"),
    Column("limit_contact", "joint", "-", "range-of-motion stop touched (0/1)"),
    Column("envelope_cut", "joint", "-", "the cascade PI brought a set point inside (0/1)"),
    Column("rejected", "joint", "-", "the cascade PI held its last command (0/1)"),
    Column("sensor_fault", "joint", "-", "the cascade PI refused a measurement (0/1)"),
    Column("external_torque", "joint", "N·m", "J^T F of the task's external wrench"),
    Column("torque_cut", "joint", "-", "feed-forward limited to the allocated envelope (0/1)"),
    Column("q_ref", "joint", "rad", "the task's joint reference", math.nan),
    Column("hand_ref", "hand", "m", "the task's hand reference", math.nan),
    Column("allocator_status", "tick", "-", "1 solved, 0 safe command, -1 no solve", -1.0),
    Column("allocator_time", "tick", "s", "wall time of the solve", math.nan),
    Column("tick_time", "tick", "s", "wall time of the tick", math.nan),
    Column("cartesian_stiffness", "matrix", "N/m", "achieved at this solve", math.nan),
    Column("target_stiffness", "matrix", "N/m", "asked for at this solve (K_d)", math.nan),
    Column("active_stiffness", "matrix", "N/m", "rendered by the motors (hybrid)", math.nan),
    Column("rendered_torque", "joint", "N·m", "damping + active torque added to the feed-forward"),
    Column("cuff_force", "cuff", "N", "force on the arm at each cuff, world frame", math.nan),
    Column("cuff_moment", "cuff", "N·m", "moment on the arm at each cuff, world", math.nan),
    Column("cuff_joint_torque", "joint", "N·m", "the cuffs' torque on the arm's joints", math.nan),
)
#: Cuffs a log row holds (``"cuff"`` shape: (N_CUFFS, 3); the upper arm's, then the forearm's).
N_CUFFS = 2

#: Columns the log stores merged: ``current`` (N, 2n) is the M1 columns, then the M2 columns.
MERGED = {"current": ("current_1", "current_2"), "motor_speed": ("motor_speed_1", "motor_speed_2")}


def row_dtype(n: int, nv: int) -> np.dtype:
    """The per-tick record of :data:`COLUMNS` for ``n`` actuated joints and ``nv`` dofs."""
    shapes = {
        "tick": (),
        "dof": (nv,),
        "joint": (n,),
        "hand": (3,),
        "matrix": (3, 3),
        "cuff": (N_CUFFS, 3),
    }
    return record_dtype([(c.name, "f8", shapes[c.shape]) for c in COLUMNS])


#: Default bound on the rows a log keeps in memory (about 0.25 GB for the exo: 4 joints, 4
#: dofs, ~1 kB a row; 262 s at 1 kHz before the first decimation).
MAX_ROWS = 2**18


class Recorder:
    """Owns the log buffer of a run: grows it by doubling up to ``max_rows``, then decimates,
    and hands out each tick's row.

    Memory stays bounded however long the run: once ``max_rows`` rows are full, every second
    row is dropped and from then on every ``stride``-th tick is kept (``stride`` doubles each
    time). The kept rows stay evenly spaced (``stride * dt``); ticks that are not kept are
    written into a scratch row. Peaks between kept samples are not in the log: metrics of
    decimated runs are computed from the samples (``metrics.json`` reports ``log_stride``).

    Args:
        n: Actuated joints.
        nv: Velocity dimension.
        ticks: Planned ticks (the buffer is reserved for at most ``max_rows`` of them).
        max_rows: Most rows kept in memory (>= 2).

    Attributes:
        rows: The buffer (one record per kept tick, plus the scratch row at the end; the
            compiled kernels write the row :meth:`slot` returns).
        stride: Ticks per kept row (1 until the first decimation).
        columns: Name -> the buffer's column (a view, renewed when the buffer grows), for the
            few values written from Python (references, allocator results, tick times).
    """

    def __init__(self, n: int, nv: int, ticks: int, max_rows: int = MAX_ROWS) -> None:
        self.dtype = row_dtype(n, nv)
        self.max_rows = max(2, int(max_rows))
        self.stride = 1
        self.kept = 0
        self._adopt(self._blank(min(max(1, ticks), self.max_rows) + 1))

    def _adopt(self, rows: np.ndarray) -> None:
        self.rows = rows
        self.columns = {column.name: rows[column.name] for column in COLUMNS}

    def _blank(self, count: int) -> np.ndarray:
        rows = records(self.dtype, count)
        for column in COLUMNS:
            if column.fill != 0.0:
                rows[column.name] = column.fill
        return rows

    def slot(self, tick: int) -> int:
        """The row index tick ``tick`` writes into (ticks come in order, from 0): the next kept
        row, or the scratch row (the last) for a tick decimation drops."""
        if tick % self.stride:
            return len(self.rows) - 1
        index = tick // self.stride
        capacity = len(self.rows) - 1
        if index >= capacity:
            if capacity < self.max_rows:
                grown = self._blank(min(2 * capacity, self.max_rows) + 1)
                grown[:capacity] = self.rows[:capacity]
                self._adopt(grown)
            else:
                self._decimate()
                return self.slot(tick)
        self.kept = index + 1
        return index

    def _decimate(self) -> None:
        """Keep every second row, double the stride, clear the freed rows."""
        half = (self.kept + 1) // 2
        self.rows[:half] = self.rows[: self.kept : 2]
        self.rows[half:] = self._blank(len(self.rows) - half)
        self.stride *= 2
        self.kept = half

    def arrays(self, ticks: int) -> dict[str, np.ndarray]:
        """Copies of the rows of the first ``ticks`` completed ticks (the kept ones) as named
        arrays (first axis: time), with the merged columns of :data:`MERGED` and the Cartesian
        stiffness held between solves."""
        rows = self.rows[: (ticks + self.stride - 1) // self.stride]
        out = {column.name: np.array(rows[column.name]) for column in COLUMNS}
        for merged, parts in MERGED.items():
            out[merged] = np.concatenate([out.pop(part) for part in parts], axis=1)
        for name in ("cartesian_stiffness", "target_stiffness", "active_stiffness"):
            out[name] = _forward_fill(out[name])
        return out


def _forward_fill(samples: np.ndarray) -> np.ndarray:
    """Hold each allocator solve's value until the next one (NaN before the first)."""
    solved = np.isfinite(samples).all(axis=(1, 2))
    index = np.where(solved, np.arange(len(samples)), 0)
    np.maximum.accumulate(index, out=index)
    filled = samples[index].copy()
    filled[: np.argmax(solved) if solved.any() else len(samples)] = np.nan
    return filled


__all__ = ["COLUMNS", "MAX_ROWS", "MERGED", "Column", "Recorder", "row_dtype"]
