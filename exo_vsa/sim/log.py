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
  achieved at the last solve, ``target_stiffness`` (N, 3, 3) [N/m] the K_d asked for at it,
  ``active_stiffness`` (N, 3, 3) [N/m] the part the motors render (hybrid fields);
  ``rendered_torque`` (N, n) [N·m] damping and active torque added to the feed-forward;
  ``tick_time`` (N,) [s] wall time per tick

Metadata: ``task``, ``joint_names``, ``hand_frame``, ``urdf_xml``, ``dt``, and ``metrics``
(``metrics["complete"]`` is False for a run stopped early, with ``metrics["incomplete_reason"]``).

Saving is atomic: ``log.npz`` holds the arrays, the metadata and the metrics (as JSON) under one
``save_id``, and is replaced by renaming a fully written, fsynced temporary file of the same
folder; ``metrics.json`` is a readable copy, carrying the same ``save_id``, replaced after it the
same way. A process killed at any moment leaves the previous ``log.npz`` or the new one, never a
mix: :meth:`SimLog.load` takes the metrics stored in ``log.npz`` (a ``metrics.json`` with another
``save_id`` is stale and is not read). SIGINT/SIGTERM wait for the save to finish.

Loading trusts nothing: the archive's members are bounded (declared uncompressed sizes against
:data:`MAX_LOG_BYTES` before anything is decompressed, each ``.npy`` header against its member's
size before anything is allocated), only numeric arrays and text metadata are accepted (never a
pickle), and the layout is checked (``t`` finite and increasing, one row per sample in every
array, per-joint widths). Every refusal is a :class:`~exo_vsa.exceptions.LogError` naming the
file, the key and what was expected.
"""

from __future__ import annotations

import contextlib
import json
import math
import uuid
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from exo_vsa._signals import deferred_signals
from exo_vsa.exceptions import LogError, OutputError
from exo_vsa.files import TMP_SUFFIX, replace_atomically
from exo_vsa.units import jsonable

#: File names inside an output directory.
LOG_FILE, METRICS_FILE = "log.npz", "metrics.json"
#: Largest total uncompressed size of a log accepted by :meth:`SimLog.load` [bytes] (2 GiB:
#: about 40 minutes of the exoskeleton at 1 kHz; a zip bomb declares more and is refused
#: before anything is decompressed).
MAX_LOG_BYTES = 2 * 1024**3
#: Largest ``metrics.json`` accepted [bytes].
MAX_METRICS_BYTES = 16 * 1024**2
#: Most members (arrays) an archive may hold.
MAX_MEMBERS = 256
#: Most dimensions of one array (``cartesian_stiffness`` has 3).
MAX_NDIM = 4
#: Most actuated joints a log may name (the URDF guard's joint bound).
MAX_LOG_JOINTS = 64
#: Metadata keys stored next to the arrays.
META_KEYS = (
    "task",
    "joint_names",
    "hand_frame",
    "urdf_xml",
    "dt",
    "error",
    "hand_reference",
    "metrics_json",
    "save_id",
)
#: Arrays of one column per actuated joint.
PER_JOINT = (
    "q_ref",
    "q_eq",
    "torque_ff",
    "stiffness",
    "pivot",
    "deflection",
    "spring_torque",
    "patient_torque",
    "limit_torque",
    "external_torque",
    "interaction_torque",
    "hard_stop",
    "limit_contact",
    "envelope_cut",
    "rejected",
    "torque_cut",
    "rendered_torque",
)
#: Arrays of two columns per actuated joint (M1 columns, then M2).
PER_MOTOR = ("current", "motor_speed")
#: Arrays with a fixed shape per sample.
FIXED_WIDTH: dict[str, tuple[int, ...]] = {
    "hand_ref": (3,),
    "hand_position": (3,),
    "cartesian_stiffness": (3, 3),
    "target_stiffness": (3, 3),
    "active_stiffness": (3, 3),
    "allocator_status": (),
    "allocator_time": (),
    "tick_time": (),
}
#: dtype kinds accepted for arrays (bool, signed, unsigned, float) and for metadata (text).
NUMERIC_KINDS, TEXT_KINDS = "biuf", "U"


#: zlib level of ``log.npz``: level 1 compresses a reaching log as well as numpy's default
#: (6.97 against 6.94 MB for 13.5 MB of arrays) in 0.20 s instead of 0.32 s.
NPZ_COMPRESSION = 1


def write_npz(file: BinaryIO, arrays: dict[str, Any]) -> None:
    """Write ``arrays`` as an ``.npz`` archive (the format of ``numpy.savez_compressed``, read
    by ``numpy.load``), deflated at :data:`NPZ_COMPRESSION`; no pickled objects."""
    with zipfile.ZipFile(
        file, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=NPZ_COMPRESSION, allowZip64=True
    ) as archive:
        for name, value in arrays.items():
            with archive.open(name + ".npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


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
        mapping["task"] = np.array(self.task)
        return mapping

    @property
    def complete(self) -> bool:
        """Whether the run reached its planned end (False: interrupted, or stopped by an error)."""
        return self.error is None and self.metrics.get("complete", True) is not False

    def mark_incomplete(self, reason: str) -> None:
        """Record that the run stopped early: ``metrics["complete"] = False`` and the reason."""
        self.metrics["complete"] = False
        self.metrics["incomplete_reason"] = reason

    def save(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``log.npz`` and ``metrics.json`` into ``directory`` atomically; returns both paths.

        Both files are written under temporary names in ``directory``, flushed to disk and renamed
        over the old ones (``log.npz`` first: it carries the metrics too, so a kill between the two
        renames leaves a consistent log). SIGINT and SIGTERM received meanwhile are raised once
        both files are in place.

        Raises:
            OutputError: ``directory`` cannot be created or written.
        """
        out = ensure_writable(directory)
        log_path, metrics_path = out / LOG_FILE, out / METRICS_FILE
        save_id = uuid.uuid4().hex
        metrics = {**jsonable(self.metrics), "complete": self.complete, "save_id": save_id}
        metrics_text = json.dumps(metrics, indent=2, allow_nan=False)
        contents: dict[str, Any] = dict(self.arrays)
        contents.pop("hand_reference", None)
        contents.update(
            hand_reference=self.arrays["hand_ref"],  # the name exo_vsa.viz reads
            task=np.array(self.task),
            joint_names=np.array(self.joint_names, dtype=str),
            hand_frame=np.array(self.hand_frame),
            urdf_xml=np.array(self.urdf_xml),
            dt=np.array(float(self.dt)),
            error=np.array(self.error or ""),
            metrics_json=np.array(metrics_text),
            save_id=np.array(save_id),
        )
        with deferred_signals():
            _remove_stale_temporaries(out)
            replace_atomically(log_path, lambda f: write_npz(f, contents), save_id)
            replace_atomically(metrics_path, lambda f: f.write(metrics_text.encode()), save_id)
        return log_path, metrics_path

    @classmethod
    def load(cls, path: str | Path, max_bytes: int = MAX_LOG_BYTES) -> SimLog:
        """Read a log back: ``path`` is a ``log.npz`` file or the directory holding it.

        Args:
            path: The ``log.npz`` file or its folder.
            max_bytes: Bound on the archive's total uncompressed size [bytes].

        Raises:
            LogError: The file is missing, damaged, too large, holds a pickle or a non-numeric
                array, or breaks the layout (module docstring); the error names the key.
        """
        path = Path(path)
        if path.is_dir():
            path = path / LOG_FILE
        if not path.is_file():
            raise LogError(path, "", "an existing log.npz file, or the folder holding one")
        contents = read_npz(path, max_bytes)
        meta = {key: contents.pop(key) for key in META_KEYS if key in contents}
        task = _text(path, meta, "task")
        hand_frame = _text(path, meta, "hand_frame")
        urdf_xml = _text(path, meta, "urdf_xml")
        error = _text(path, meta, "error", required=False) or None
        joint_names = _names(path, meta)
        dt = _positive_seconds(path, meta, "dt")
        metrics = _metrics(path, meta)
        complete = error is None and metrics.get("complete", True) is not False
        check_layout(path, contents, len(joint_names), complete)
        return cls(contents, task, joint_names, hand_frame, urdf_xml, dt, metrics, error)

    def to_dataframe(self) -> Any:
        """The log as a ``pandas.DataFrame``, one row per tick, the unit in every column name
        (``q_shoulder_flexion_rad``, ``spring_torque_elbow_flexion_Nm``; :mod:`exo_vsa.tables`),
        the metadata and metrics in ``df.attrs``. Needs the ``tables`` extra
        (``pip install 'exo_vsa[tables]'``; :class:`~exo_vsa.exceptions.MissingExtraError`
        otherwise)."""
        from exo_vsa.tables import to_dataframe

        return to_dataframe(self)


def ensure_writable(directory: str | Path) -> Path:
    """Create ``directory`` if needed and prove it writable by creating and removing a file.

    Called before a run starts, so an unwritable output folder is found before the work is done.

    Raises:
        OutputError: It cannot be created, is not a folder, or refuses a new file.
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(out, "exists and is not a folder") from None
    except OSError as error:
        raise OutputError(out, f"cannot be created ({error.strerror or error})") from None
    if not out.is_dir():
        raise OutputError(out, "exists and is not a folder")
    probe = out / f".exo_vsa-write-test-{uuid.uuid4().hex}{TMP_SUFFIX}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise OutputError(out, f"is not writable ({error.strerror or error})") from None
    return out


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove temporaries a killed save left behind (one writer per folder is assumed)."""
    for name in (LOG_FILE, METRICS_FILE):
        for stale in folder.glob(f".{name}.*{TMP_SUFFIX}"):
            with contextlib.suppress(OSError):
                stale.unlink()


def read_npz(path: str | Path, max_bytes: int = MAX_LOG_BYTES) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` archive with bounds, never unpickling or over-allocating.

    Each member's declared uncompressed size is checked against what is left of ``max_bytes``
    before any member is decompressed; each ``.npy`` header's shape and dtype are checked against
    its member's size before the array is allocated; only numeric and text dtypes are accepted.

    Args:
        path: The archive.
        max_bytes: Bound on the total uncompressed size [bytes].

    Raises:
        LogError: Any damaged, oversized or refused member, naming it; ``BadZipFile``,
            ``EOFError``, ``zlib.error``, ``MemoryError`` and friends are all turned into it.
    """
    arrays: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            if len(members) > MAX_MEMBERS:
                raise LogError(path, "", f"at most {MAX_MEMBERS} arrays (it has {len(members)})")
            total, seen = 0, set()
            for info in members:
                key = info.filename.removesuffix(".npy")
                if not info.filename.endswith(".npy") or info.is_dir():
                    raise LogError(path, info.filename, "only .npy members in the archive")
                if key in seen:
                    raise LogError(path, key, "one member per name (it appears twice)")
                seen.add(key)
                total += info.file_size
                if total > max_bytes:
                    raise LogError(
                        path,
                        key,
                        f"a total uncompressed size <= {max_bytes} bytes (the members declare "
                        f"{total} bytes so far: a zip bomb or a log too long to load at once)",
                    )
            for info in members:
                key = info.filename.removesuffix(".npy")
                arrays[key] = _read_member(path, archive, info, key)
    except LogError:
        raise
    except (
        zipfile.BadZipFile,
        zipfile.LargeZipFile,
        zlib.error,
        EOFError,
        OSError,
        ValueError,
        KeyError,
        MemoryError,
        NotImplementedError,
        RuntimeError,
    ) as error:
        raise LogError(
            path, "", f"a readable .npz archive ({type(error).__name__}: {error})"
        ) from None
    return arrays


def _read_member(
    path: str | Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, key: str
) -> np.ndarray:
    from numpy.lib import format as npy

    with archive.open(info) as member:
        try:
            version = npy.read_magic(member)
            if version == (1, 0):
                shape, fortran, dtype = npy.read_array_header_1_0(member)
            elif version == (2, 0):  # 3.0 only serves structured dtypes, refused anyway
                shape, fortran, dtype = npy.read_array_header_2_0(member)
            else:
                raise ValueError(f"npy format version {version}")
        except ValueError as error:
            raise LogError(path, key, f"a valid .npy header ({error})") from None
        if dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
            raise LogError(path, key, f"a plain numeric or text array, not dtype {dtype}")
        if dtype.kind not in NUMERIC_KINDS + TEXT_KINDS or dtype.itemsize == 0:
            raise LogError(path, key, f"a numeric or text dtype, not {dtype}")
        if len(shape) > MAX_NDIM:
            raise LogError(path, key, f"at most {MAX_NDIM} dimensions, not shape {shape}")
        nbytes = math.prod(shape) * dtype.itemsize
        stored = info.file_size - member.tell()
        if nbytes != stored:
            raise LogError(
                path,
                key,
                f"{nbytes} bytes of data for shape {shape} of {dtype} (the member holds {stored})",
            )
        data = member.read(nbytes)
        if len(data) != nbytes or member.read(1):  # reaching the end checks the CRC
            raise LogError(path, key, f"{nbytes} bytes of data (read {len(data)})")
    array = np.frombuffer(bytearray(data), dtype=dtype)
    return array.reshape(shape, order="F") if fortran else array.reshape(shape)


def _text(path: Path, meta: dict[str, np.ndarray], key: str, required: bool = True) -> str:
    if key not in meta:
        if required:
            raise LogError(path, key, "a text entry (0-d str)")
        return ""
    value = meta[key]
    if value.shape != () or value.dtype.kind not in TEXT_KINDS:
        raise LogError(path, key, f"a text entry (0-d str), not {value.dtype} {value.shape}")
    return str(value)


def _names(path: Path, meta: dict[str, np.ndarray]) -> tuple[str, ...]:
    value = meta.get("joint_names")
    if value is None or value.ndim != 1 or value.dtype.kind not in TEXT_KINDS + "f":
        raise LogError(path, "joint_names", "the actuated joints' names (n,) str")
    if value.dtype.kind == "f" and len(value):  # an empty name list is saved as float64
        raise LogError(path, "joint_names", f"the actuated joints' names (n,) str, not {value}")
    if len(value) > MAX_LOG_JOINTS:
        raise LogError(path, "joint_names", f"at most {MAX_LOG_JOINTS} names ({len(value)})")
    return tuple(str(name) for name in value)


def _positive_seconds(path: Path, meta: dict[str, np.ndarray], key: str) -> float:
    value = meta.get(key)
    if value is None or value.shape != () or value.dtype.kind not in "iuf":
        raise LogError(path, key, "a number (0-d) [s]")
    seconds = float(value)
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise LogError(path, key, f"a finite period > 0 s, not {seconds!r}")
    return seconds


def _metrics(path: Path, meta: dict[str, np.ndarray]) -> dict[str, Any]:
    """The metrics stored in the archive; a legacy archive without them reads metrics.json."""
    if "metrics_json" in meta:
        text, source, key = _text(path, meta, "metrics_json"), path, "metrics_json"
    else:
        metrics_path = path.parent / METRICS_FILE
        if not metrics_path.is_file():
            return {}
        if metrics_path.stat().st_size > MAX_METRICS_BYTES:
            raise LogError(metrics_path, "", f"at most {MAX_METRICS_BYTES} bytes of JSON")
        try:
            text = metrics_path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise LogError(metrics_path, "", f"readable UTF-8 JSON ({error})") from None
        source, key = metrics_path, ""
    if len(text) > MAX_METRICS_BYTES:
        raise LogError(source, key, f"at most {MAX_METRICS_BYTES} bytes of JSON")
    try:
        metrics = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as error:
        raise LogError(source, key, f"valid JSON ({type(error).__name__}: {error})") from None
    if not isinstance(metrics, dict):
        raise LogError(source, key, f"a JSON object, not {type(metrics).__name__}")
    saved = _text(path, meta, "save_id", required=False)
    if saved and metrics.get("save_id") != saved:
        raise LogError(source, "save_id", f"{saved!r}, the id of the arrays' save")
    return metrics


def check_layout(path: Path, arrays: dict[str, np.ndarray], n_joints: int, complete: bool) -> None:
    """Check the arrays of a log: numeric, ``t`` finite and increasing, one row per sample.

    Args:
        path: The file (for messages).
        arrays: Name -> array.
        n_joints: Number of actuated joints (per-joint widths).
        complete: Whether the log claims a whole run (an incomplete one may have no rows).

    Raises:
        LogError: Naming the first key that breaks the layout.
    """
    for key, array in arrays.items():
        if array.dtype.kind not in NUMERIC_KINDS:
            raise LogError(path, key, f"a numeric array, not dtype {array.dtype}")
    for key in ("t", "q"):
        if key not in arrays:
            raise LogError(path, key, "an array (it is missing)")
    t = arrays["t"]
    if t.ndim != 1 or t.dtype.kind != "f":
        raise LogError(path, "t", f"sample times (N,) float [s], not {t.dtype} {t.shape}")
    if complete and len(t) == 0:
        raise LogError(path, "t", "at least one sample in a complete log")
    bad = np.flatnonzero(~np.isfinite(t))
    if len(bad):
        raise LogError(path, "t", f"finite times [s] (t[{bad[0]}] = {t[bad[0]]!r})")
    steps = np.flatnonzero(np.diff(t) <= 0.0)
    if len(steps):
        i = int(steps[0])
        raise LogError(
            path,
            "t",
            f"strictly increasing times [s] (t[{i}] = {t[i]!r}, t[{i + 1}] = {t[i + 1]!r})",
        )
    samples = len(t)
    for key, array in arrays.items():
        if array.ndim == 0 or array.shape[0] != samples:
            raise LogError(
                path, key, f"{samples} rows, one per sample of t (it has shape {array.shape})"
            )
    nv = arrays["q"].shape[1:] if arrays["q"].ndim == 2 else None
    for key in ("q", "v", "a"):
        if key in arrays and (nv is None or arrays[key].shape[1:] != nv):
            raise LogError(path, key, f"shape ({samples}, nv) like q, not {arrays[key].shape}")
    widths: dict[str, tuple[int, ...]] = {key: (n_joints,) for key in PER_JOINT}
    widths.update({key: (2 * n_joints,) for key in PER_MOTOR})
    widths.update(FIXED_WIDTH)
    for key, width in widths.items():
        if key in arrays and arrays[key].shape[1:] != width:
            raise LogError(path, key, f"shape {(samples, *width)}, not {arrays[key].shape}")
