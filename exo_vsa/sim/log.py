"""``SimLog``: named arrays over time from one simulation, saved as ``.npz`` + ``metrics.json``.

Arrays (N samples, n actuated joints; SI units):

- ``t`` (N,) [s]; ``q``, ``v``, ``a`` (N, nv) [rad, rad/s, rad/s^2] (nq = nv for revolute arms)
- ``q_ref`` (N, n) [rad] and ``hand_ref`` (N, 3) [m]: the task's references (NaN where none)
- ``hand_position`` (N, 3) [m]: the hand frame in the world (computed from ``q`` with Pinocchio)
- ``q_eq`` (N, n) [rad], ``torque_ff`` (N, n) [N·m]: what the task commanded each tick
- ``stiffness`` (N, n) [N·m/rad] (allocated), ``pivot`` (N, n) [m] (actuator state),
  ``deflection`` (N, n) [rad] (``q - theta_pos``), ``spring_torque`` (N, n) [N·m] (actuator
  torque on the link, spring + damping + hard stop)
- ``patient_torque`` (N, n) [N·m], ``limit_torque`` (N, n) [N·m] (range-of-motion stops),
  ``external_torque`` (N, n) [N·m] (the task's external wrench at the hand, ``J^T F``)
- ``interaction_torque`` (N, n) [N·m]: torque the exoskeleton applies to the arm, from the
  arm-alone inverse dynamics minus the patient's own and the external torques (NaN without an
  arm)
- ``current`` (N, 2n) [A] and ``motor_speed`` (N, 2n) [rad/s]: the M1 columns of every joint,
  then the M2 columns
- ``hard_stop`` (N, n), ``limit_contact`` (N, n), ``envelope_cut`` (N, n), ``rejected`` (N, n),
  ``torque_cut`` (N, n): event flags (0/1); ``torque_cut``: the task's feed-forward was limited
  to the torque the allocated stiffness can hold, ``envelope_cut``: the cascade PI brought a
  set point inside the envelope
- ``allocator_status`` (N,) 1 = solved, 0 = safe command (solver failure, or a task target
  refused and the last stiffness held), -1 = no solve this tick;
  ``allocator_time`` (N,) [s] (NaN where not solved); ``cartesian_stiffness`` (N, 3, 3) [N/m]
  achieved at the last solve; ``tick_time`` (N,) [s] wall time per tick

Metadata: ``task``, ``joint_names``, ``hand_frame``, ``urdf_xml``, ``dt``, and ``metrics``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.units import jsonable

#: File names inside an output directory.
LOG_FILE, METRICS_FILE = "log.npz", "metrics.json"


@dataclass
class SimLog:
    """Named arrays over time plus metadata and metrics (see the module docstring).

    Attributes:
        arrays: Name -> array (first axis: time).
        task: Task id.
        joint_names: Actuated joints, in order.
        hand_frame: Hand frame name.
        urdf_xml: Exact URDF of the simulated model (a viewer rebuilds it).
        dt: Control period [s].
        metrics: Metrics (``metrics.json``).
        error: The error that stopped the run early, or None.
    """

    arrays: dict[str, np.ndarray]
    task: str
    joint_names: tuple[str, ...]
    hand_frame: str
    urdf_xml: str
    dt: float
    metrics: dict[str, Any] = field(default_factory=dict)
    error: str | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays")
        if arrays is not None and name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self.arrays["t"])

    @property
    def hand(self) -> np.ndarray:
        """Alias of ``hand_position`` (N, 3) [m]."""
        return self.arrays["hand_position"]

    def viz_mapping(self) -> dict[str, Any]:
        """The log as the mapping :mod:`exo_vsa.viz` replays (its key names)."""
        mapping: dict[str, Any] = dict(self.arrays)
        mapping["hand_reference"] = self.arrays["hand_ref"]
        mapping["joint_names"] = np.array(self.joint_names)
        mapping["urdf_xml"] = np.array(self.urdf_xml)
        mapping["hand_frame"] = np.array(self.hand_frame)
        return mapping

    def save(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``log.npz`` and ``metrics.json`` into ``directory``; returns both paths."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        log_path, metrics_path = out / LOG_FILE, out / METRICS_FILE
        contents: dict[str, Any] = dict(self.arrays)
        contents.pop("hand_reference", None)
        contents.update(
            hand_reference=self.arrays["hand_ref"],  # the name exo_vsa.viz reads
            task=np.array(self.task),
            joint_names=np.array(self.joint_names),
            hand_frame=np.array(self.hand_frame),
            urdf_xml=np.array(self.urdf_xml),
            dt=np.array(self.dt),
            error=np.array(self.error or ""),
        )
        np.savez_compressed(log_path, **contents)
        metrics_path.write_text(json.dumps(jsonable(self.metrics), indent=2, allow_nan=False))
        return log_path, metrics_path

    @classmethod
    def load(cls, path: str | Path) -> SimLog:
        """Read a log back: ``path`` is a ``log.npz`` file or the directory holding it."""
        path = Path(path)
        if path.is_dir():
            path = path / LOG_FILE
        if not path.is_file():
            raise ParameterError("path", str(path), "an existing log.npz file or its directory")
        meta = ("task", "joint_names", "hand_frame", "urdf_xml", "dt", "error", "hand_reference")
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files if key not in meta}
            task, names = str(data["task"]), tuple(str(n) for n in data["joint_names"])
            hand, urdf = str(data["hand_frame"]), str(data["urdf_xml"])
            dt, error = float(data["dt"]), str(data["error"]) or None
        metrics_path = path.parent / METRICS_FILE
        metrics = json.loads(metrics_path.read_text()) if metrics_path.is_file() else {}
        return cls(arrays, task, names, hand, urdf, dt, metrics, error)

    def to_dataframe(self) -> Any:
        """The log as a ``pandas.DataFrame``, one row per tick, the unit in every column name
        (``q_shoulder_flexion_rad``, ``spring_torque_elbow_flexion_Nm``; :mod:`exo_vsa.tables`),
        the metadata and metrics in ``df.attrs``. Needs the ``tables`` extra
        (``pip install 'exo_vsa[tables]'``; :class:`~exo_vsa.exceptions.MissingExtraError`
        otherwise)."""
        from exo_vsa.tables import to_dataframe

        return to_dataframe(self)
