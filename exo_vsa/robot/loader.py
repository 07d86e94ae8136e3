"""``load_exoskeleton``: any fixed-base serial URDF -> :class:`ExoModel`, through the guard.

Pipeline: read the file (size bound) -> :func:`~exo_vsa.robot.urdf_guard.check_urdf` (hardened
parse, physics and path checks) -> read the actuator sidecar ``<stem>.actuators.toml`` -> if the
URDF has cuffs, fit it to the patient and attach the arm (:mod:`exo_vsa.robot.fit`) -> build the
Pinocchio models from the resulting text. Parsed and fitted text is cached per (file, mtime,
patient); each call builds fresh Pinocchio models (about a millisecond for the exoskeleton).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import importlib.metadata
import json
import os
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa._numba import cache_root
from exo_vsa.actuator import DSOVSAParams
from exo_vsa.exceptions import ParameterError, URDFError
from exo_vsa.robot import fit
from exo_vsa.robot.coupling import CoupledModel, build_coupled_model
from exo_vsa.robot.model import ExoModel
from exo_vsa.robot.patient import Anthropometry
from exo_vsa.robot.urdf_guard import MAX_URDF_BYTES, CheckedURDF, check_urdf, decode_utf8

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: File name of the default exoskeleton URDF (in the package's ``urdf/`` data folder).
DEFAULT_URDF_NAME = "exo_vsa_arm.urdf"
#: Actuated joints of the default exoskeleton, in kinematic order (contract).
EXO_JOINTS = ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion")
#: Default posture of the exoskeleton [rad]: 20 deg abduction, 30 deg flexion, 0, 90 deg elbow.
EXO_NEUTRAL = (0.349066, 0.523599, 0.0, 1.570796)
#: Name of the hand frame looked for first.
HAND_FRAME = "hand"


def default_urdf_path() -> Path:
    """The default exoskeleton URDF: installed package data, else the repository's ``urdf/``."""
    packaged = Path(str(resources.files("exo_vsa") / "urdf" / DEFAULT_URDF_NAME))
    if packaged.is_file():
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "urdf" / DEFAULT_URDF_NAME
    if checkout.is_file():
        return checkout
    raise URDFError(DEFAULT_URDF_NAME, f"not found in {packaged.parent} nor {checkout.parent}")


def sidecar_path(urdf_path: Path) -> Path:
    """``<folder>/<stem>.actuators.toml`` next to a URDF."""
    return urdf_path.with_name(f"{urdf_path.stem}.actuators.toml")


def read_actuator_overrides(path: Path, actuators: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Read a sidecar TOML: one table per actuator name, each key a :class:`DSOVSAParams` field.

    Args:
        path: The TOML file (a missing file means no overrides).
        actuators: The actuator names the URDF's transmissions declare.

    Raises:
        URDFError: Malformed TOML, a table naming an unknown actuator, or a key that is not a
            ``DSOVSAParams`` field.
    """
    if not path.is_file():
        return {}
    try:
        table = tomllib.loads(decode_utf8(path.read_bytes(), path.name))
    except tomllib.TOMLDecodeError as error:
        raise URDFError(path.name, f"malformed TOML: {error}") from None
    valid = {f.name for f in fields(DSOVSAParams)}
    overrides: dict[str, dict[str, Any]] = {}
    for actuator, values in table.items():
        if actuator not in actuators:
            raise URDFError(
                f"actuator '{actuator}'",
                f"in {path.name} is not declared by any transmission (known: {list(actuators)})",
            )
        if not isinstance(values, dict):
            raise URDFError(f"actuator '{actuator}'", f"in {path.name} must be a table")
        for key in values:
            if key not in valid:
                raise URDFError(
                    f"actuator '{actuator}'.{key}",
                    f"is not a DSOVSAParams field (valid: {sorted(valid)})",
                )
        overrides[actuator] = dict(values)
    return overrides


@dataclass(frozen=True)
class _Built:
    """Cached text-level result of loading (everything but the Pinocchio objects)."""

    xml: str
    arm_xml: str | None
    joint_names: tuple[str, ...]
    actuator_params: tuple[DSOVSAParams, ...]
    hand_frame: str
    patient: Anthropometry | None


def _leaf_link(checked: CheckedURDF) -> str:
    """The last link of the chain: the deepest leaf (ties: the later one in the file)."""
    parent_of = {}
    for joint in checked.root.findall("joint"):
        parent_of[joint.find("child").get("link")] = joint.find("parent").get("link")
    children = set(parent_of.values())

    def depth(link: str) -> int:
        steps = 0
        while link in parent_of and steps <= len(parent_of):
            link, steps = parent_of[link], steps + 1
        return steps

    leaves = [link for link in checked.links if link not in children]
    return max(reversed(leaves), key=depth) if leaves else checked.links[-1]


#: Distributions whose version a fitted URDF depends on (the editor, its XML writer, the human
#: model the segments are scaled from).
_FIT_DEPENDENCIES = ("yourdfpy", "lxml", "example-robot-data")


def _fit_key(text: str, patient: Anthropometry, attach_arm: bool) -> str:
    """The fitted URDF's cache key: its input, the body size, the versions it depends on and
    the code that fits it (every module of :mod:`exo_vsa.robot`)."""
    digest = hashlib.sha256()
    versions = []
    for name in _FIT_DEPENDENCIES:
        try:
            versions.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name} -")
    for part in (text, repr(patient), repr(attach_arm), *versions):
        digest.update(part.encode())
        digest.update(b"\0")
    for module in sorted(Path(fit.__file__ or "").parent.glob("*.py")):
        digest.update(module.name.encode())
        digest.update(module.read_bytes())
    return digest.hexdigest()[:32]


def _private_folder(folder: Path) -> bool:
    """Whether ``folder`` exists, is this user's and is writable by nobody else (POSIX; True
    where ownership cannot be checked): a cache entry elsewhere could be anyone's."""
    try:
        info = folder.stat()
    except OSError:
        return False
    if not hasattr(os, "getuid"):
        return True
    return info.st_uid == os.getuid() and not info.st_mode & 0o022


def fitted_urdf(
    text: str,
    patient: Anthropometry,
    attach_arm: bool,
    urdf_path: Path | None = None,
    package_dirs: tuple[str, ...] = (),
) -> tuple[str, str | None]:
    """``(fitted, arm)``: :func:`exo_vsa.robot.fit.fit_urdf` of ``text`` (already checked) and,
    with ``attach_arm``, :func:`~exo_vsa.robot.fit.arm_only_urdf` of it (else None), kept on
    disk.

    Both edit the URDF with yourdfpy, whose import (trimesh, scipy.spatial) costs about 0.5 s
    a process; the pair is cached in ``cache_root()/fitted`` under a hash of the input, the body
    size, the versions of yourdfpy, lxml and example-robot-data and the fitting code (every
    module of :mod:`exo_vsa.robot`), so a run with the same inputs reads it back instead.
    The cache is used only in a folder of this user's that nobody else may write; cached texts
    go through the guard (:func:`check_urdf`, with the input's ``urdf_path`` and
    ``package_dirs`` for its meshes) like any URDF; an unreadable or refused entry is fitted
    again. A cache that cannot be written is skipped.
    """
    folder = cache_root() / "fitted"
    path = folder / f"{_fit_key(text, patient, attach_arm)}.json"
    private = _private_folder(folder)
    if private:
        with contextlib.suppress(OSError, ValueError, KeyError, TypeError, URDFError):
            cached = json.loads(path.read_text(encoding="utf-8"))
            xml, arm = str(cached["xml"]), cached["arm_xml"]
            for part in (xml, arm) if arm is not None else (xml,):
                check_urdf(str(part), urdf_path, package_dirs)
            return xml, None if arm is None else str(arm)
    xml = fit.fit_urdf(text, patient, attach_arm=attach_arm)
    arm_xml = fit.arm_only_urdf(xml) if attach_arm else None
    with contextlib.suppress(OSError):
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not _private_folder(folder):
            return xml, arm_xml
        temporary = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
        temporary.write_text(json.dumps({"xml": xml, "arm_xml": arm_xml}), encoding="utf-8")
        os.replace(temporary, path)
    return xml, arm_xml


def _prepare(
    text: str,
    urdf_path: Path | None,
    patient: Anthropometry | None,
    attach_arm: bool,
    hand_frame: str | None,
    package_dirs: tuple[str, ...],
) -> _Built:
    checked = check_urdf(text, urdf_path, package_dirs)
    cuffs = fit.has_cuffs(checked.links)
    if patient is not None and not cuffs:
        raise URDFError(
            "patient",
            f"the URDF has no cuff links {fit.CUFF_LINKS}: a patient's arm cannot be attached",
        )
    fitted_patient = (patient or Anthropometry()) if cuffs else None
    xml, arm_xml = checked.xml, None
    if any(link.startswith(fit.PATIENT_PREFIX) for link in checked.links):
        # Already fitted (e.g. written by ``exo-vsa fit``): load it unchanged.
        if patient is not None or not attach_arm:
            raise URDFError("patient", "the URDF already carries a patient's arm")
        arm_xml, fitted_patient = fit.arm_only_urdf(xml), None
    elif cuffs:
        # fit_urdf reads only the body size (its annotation still names the deprecated alias)
        xml, arm_xml = fitted_urdf(
            text, patient or Anthropometry(), attach_arm, urdf_path, package_dirs
        )
    if checked.transmissions:
        actuated = {t.joint: t.actuator for t in checked.transmissions}
    else:
        actuated = {n: f"{n}_vsa" for n, kind in checked.joint_types.items() if kind == "revolute"}
    overrides = {}
    if urdf_path is not None:
        overrides = read_actuator_overrides(sidecar_path(urdf_path), list(actuated.values()))
    model = pin.buildModelFromXML(xml)
    joint_names = tuple(name for name in model.names[1:] if name in actuated)
    params = []
    for name in joint_names:
        try:
            params.append(DSOVSAParams(**overrides.get(actuated[name], {})))
        except ParameterError as error:
            raise URDFError(f"actuator '{actuated[name]}'.{error.field}", str(error)) from None
    if hand_frame is None:
        hand_frame = HAND_FRAME if HAND_FRAME in checked.links else _leaf_link(checked)
    if not model.existFrame(hand_frame):
        frames = sorted({frame.name for frame in model.frames})
        raise URDFError(f"hand_frame '{hand_frame}'", f"not a frame of the model ({frames})")
    return _Built(xml, arm_xml, joint_names, tuple(params), hand_frame, fitted_patient)


@functools.lru_cache(maxsize=32)
def _prepare_file(
    path: str,
    mtime_ns: int,
    size: int,
    patient: Anthropometry | None,
    attach_arm: bool,
    hand_frame: str | None,
    package_dirs: tuple[str, ...],
) -> _Built:
    del mtime_ns, size  # cache keys only: a changed file is read again
    if Path(path).stat().st_size > MAX_URDF_BYTES:
        raise URDFError(Path(path).name, f"file is above the {MAX_URDF_BYTES} byte bound")
    text = decode_utf8(Path(path).read_bytes(), Path(path).name)
    return _prepare(text, Path(path), patient, attach_arm, hand_frame, package_dirs)


#: Smallest singular value of the hand's linear Jacobian accepted for a neutral posture [m/rad].
NEUTRAL_MIN_SINGULAR = 0.02
#: Seeded candidate postures tried when Pinocchio's neutral is singular for the hand.
NEUTRAL_CANDIDATES = 64


def _hand_sigma_min(model: pin.Model, data: pin.Data, q: np.ndarray, frame_id: int) -> float:
    jacobian = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    return float(np.linalg.svd(jacobian, compute_uv=False)[-1]) if model.nv >= 3 else 0.0


def _neutral(
    model: pin.Model, joint_names: tuple[str, ...], q_idx: tuple[int, ...], frame_id: int
) -> np.ndarray:
    """The exoskeleton's :data:`EXO_NEUTRAL`; for another arm, Pinocchio's neutral moved inside
    the limits, or, if the hand Jacobian is (near) singular there, the best-conditioned of
    :data:`NEUTRAL_CANDIDATES` seeded postures in the middle half of the joint ranges."""
    q = pin.neutral(model)
    if joint_names == EXO_JOINTS:
        q[list(q_idx)] = EXO_NEUTRAL
        return q
    lower = np.maximum(model.lowerPositionLimit, -np.pi)
    upper = np.minimum(model.upperPositionLimit, np.pi)
    outside = (q < model.lowerPositionLimit) | (q > model.upperPositionLimit)
    q[outside] = 0.5 * (lower[outside] + upper[outside])
    data = model.createData()
    best, best_sigma = q, _hand_sigma_min(model, data, q, frame_id)
    if best_sigma >= NEUTRAL_MIN_SINGULAR:
        return q
    rng = np.random.default_rng(0)
    middle, half = 0.5 * (lower + upper), 0.25 * (upper - lower)
    for _ in range(NEUTRAL_CANDIDATES):
        candidate = middle + half * rng.uniform(-1.0, 1.0, size=model.nq)
        sigma = _hand_sigma_min(model, data, candidate, frame_id)
        if sigma > best_sigma:
            best, best_sigma = candidate, sigma
    return best


def _frozen(values: np.ndarray) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


def _body_size(patient: Any, anthropometry: Any) -> Anthropometry | None:
    """The one body size given as ``patient=`` or ``anthropometry=`` (refused if both, or if
    it is not an :class:`Anthropometry`)."""
    if patient is not None and anthropometry is not None:
        raise ParameterError(
            "anthropometry", anthropometry, "given once: patient= or anthropometry="
        )
    body = anthropometry if anthropometry is not None else patient
    if body is not None and not isinstance(body, Anthropometry):
        raise ParameterError(
            "anthropometry",
            body,
            "an exo_vsa.robot.Anthropometry (the body size; a behaviour model goes to "
            "simulate(patient=...))",
        )
    return body


def load_exoskeleton(
    urdf_path: str | os.PathLike[str] | None = None,
    patient: Anthropometry | None = None,
    hand_frame: str | None = None,
    *,
    attach_arm: bool = True,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    urdf_xml: str | None = None,
    anthropometry: Anthropometry | None = None,
) -> ExoModel:
    """Load a fixed-base serial URDF (default: the exoskeleton) into an :class:`ExoModel`.

    Actuated joints are those named by ``<transmission>`` elements; a URDF without any gets a
    DSO-VSA on every revolute joint (other joints stay unactuated). Actuator parameters are the
    ``DSOVSAParams`` defaults overridden by the sidecar ``<stem>.actuators.toml``. A URDF with
    cuffs (links ``upper_arm_cuff`` and ``forearm_cuff``) is fitted to the patient (its segment
    lengths set, :mod:`exo_vsa.robot.fit`) and the patient's arm is attached; a URDF without
    cuffs (e.g. a UR5) gets no arm (``patient`` and ``arm_model`` are None).

    Args:
        urdf_path: URDF file; None for the packaged exoskeleton.
        patient: The patient's body size (:class:`Anthropometry`; the historical name of
            ``anthropometry``, still accepted); None means the 50th-percentile default when
            the URDF has cuffs. Passing one for a URDF without cuffs is an error.
        hand_frame: Frame of the hand; default ``"hand"`` if the URDF has that link, else the
            last link of the chain.
        attach_arm: Attach the patient's arm (False: the fitted exoskeleton alone).
        package_dirs: Extra folders meshes may be found in (mesh path check).
        urdf_xml: URDF text to load instead of a file (no sidecar, relative meshes refused).
        anthropometry: The same as ``patient`` under its unambiguous name (give one of them).

    Raises:
        ParameterError: ``patient`` and ``anthropometry`` both given, or either is not an
            :class:`Anthropometry` (e.g. a behaviour model).
        URDFError: Any refused input (:mod:`exo_vsa.robot.urdf_guard`), a patient for a URDF
            without cuffs, an unknown hand frame, a bad sidecar.
    """
    patient = _body_size(patient, anthropometry)
    dirs = tuple(str(Path(d)) for d in package_dirs)
    if urdf_xml is not None:
        source: Path | None = None
        built = _prepare(urdf_xml, None, patient, attach_arm, hand_frame, dirs)
    else:
        source = Path(urdf_path) if urdf_path is not None else default_urdf_path()
        if not source.is_file():
            raise URDFError(str(source), "no such URDF file")
        stat = source.stat()
        built = _prepare_file(
            str(source.resolve()),
            stat.st_mtime_ns,
            stat.st_size,
            patient,
            attach_arm,
            hand_frame,
            dirs,
        )
    model = pin.buildModelFromXML(built.xml)
    joint_ids = [model.getJointId(name) for name in built.joint_names]
    q_idx = tuple(int(model.joints[j].idx_q) for j in joint_ids)
    v_idx = tuple(int(model.joints[j].idx_v) for j in joint_ids)
    arm_model = pin.buildModelFromXML(built.arm_xml) if built.arm_xml is not None else None
    hand_frame_id = int(model.getFrameId(built.hand_frame))
    coupling = None
    if arm_model is not None and built.patient is not None:
        coupling = _coupled(built.xml, built.patient, built.hand_frame)
    return ExoModel(
        model=model,
        data=model.createData(),
        joint_names=built.joint_names,
        actuator_params=built.actuator_params,
        hand_frame=built.hand_frame,
        hand_frame_id=hand_frame_id,
        q_indices=q_idx,
        v_indices=v_idx,
        lower=_frozen(model.lowerPositionLimit[list(q_idx)]),
        upper=_frozen(model.upperPositionLimit[list(q_idx)]),
        effort=_frozen(model.effortLimit[list(v_idx)]),
        velocity=_frozen(model.velocityLimit[list(v_idx)]),
        arm_model=arm_model,
        arm_data=arm_model.createData() if arm_model is not None else None,
        urdf_path=source,
        urdf_xml=built.xml,
        patient=built.patient,
        neutral_q=_neutral(model, built.joint_names, q_idx, hand_frame_id),
        coupling=coupling,
    )


def _coupled(xml: str, body: Anthropometry, hand_frame: str) -> CoupledModel | None:
    """The two-chain physical model of a fitted exoskeleton (:mod:`exo_vsa.robot.coupling`),
    or None if this URDF is not the shoulder/elbow exoskeleton the coupling knows."""
    try:
        return build_coupled_model(xml, body.misalignment, body.side, hand_frame)
    except URDFError:
        return None  # another exoskeleton with cuffs: it keeps the welded arm
