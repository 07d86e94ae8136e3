"""What the therapy asks of the allocator each tick: an impedance target at a frame."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from exo_vsa.exceptions import ParameterError

#: Eigenvalues of K_d down to ``-PSD_TOLERANCE * max(1, max|eig|)`` are accepted (and zeroed).
PSD_TOLERANCE = 1e-9
#: Relative asymmetry ``|K - K^T| / max(1, |K|)`` accepted (and symmetrised).
SYMMETRY_TOLERANCE = 1e-9


#: Decompositions of recently seen K_d (tasks often repeat the same matrix every tick).
_DECOMPOSITIONS: dict[bytes, tuple[np.ndarray, int, np.ndarray]] = {}
_CACHE_SIZE = 64
_FLOAT = np.dtype(float)
_isfinite = math.isfinite


def _decompose(stiffness: np.ndarray) -> tuple[np.ndarray, int, np.ndarray]:
    """``(K_d^(1/2), rank, symmetrised K_d)`` after checking symmetry and PSD (cached)."""
    key = stiffness.tobytes()
    cached = _DECOMPOSITIONS.get(key)
    if cached is not None:
        return cached
    scale = max(1.0, float(np.abs(stiffness).max()))
    if np.abs(stiffness - stiffness.T).max() > SYMMETRY_TOLERANCE * scale:
        raise ParameterError(
            "cartesian_stiffness", stiffness.tolist(), "a symmetric 3x3 matrix [N/m]"
        )
    stiffness = 0.5 * (stiffness + stiffness.T)
    eigenvalues, eigenvectors = np.linalg.eigh(stiffness)
    if eigenvalues.min() < -PSD_TOLERANCE * max(1.0, float(np.abs(eigenvalues).max())):
        raise ParameterError(
            "cartesian_stiffness",
            eigenvalues.tolist(),
            "positive semi-definite (eigenvalues >= 0) [N/m]",
            "eigenvalues shown",
        )
    eigenvalues = np.where(
        eigenvalues > PSD_TOLERANCE * max(1.0, eigenvalues.max()), eigenvalues, 0.0
    )
    # K_d^(1/2) and the rank: the weighted, scale-free match (reference section 8).
    root = (eigenvectors * np.sqrt(eigenvalues)) @ eigenvectors.T
    result = (root, int(np.count_nonzero(eigenvalues)), stiffness)
    for array in result[::2]:
        array.setflags(write=False)  # shared between targets through the cache
    if len(_DECOMPOSITIONS) >= _CACHE_SIZE:
        _DECOMPOSITIONS.pop(next(iter(_DECOMPOSITIONS)))
    _DECOMPOSITIONS[key] = result
    return result


def _finite_array(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != shape:
        raise ParameterError(name, array.shape, f"an array of shape {shape}")
    _check_finite(name, value, array)
    return array


def _check_finite(name: str, value: object, array: np.ndarray) -> None:
    """Raise unless every entry of ``array`` (float) is finite (the error shows ``value``)."""
    if not all(map(_isfinite, array.ravel().tolist())):
        raise ParameterError(name, value, "finite values (no NaN or inf)")


def _vector(name: str, value: object) -> np.ndarray:
    """A validated finite float copy of ``value`` of at most one dimension (``_finite_array``
    with the copy's own length, without copying twice)."""
    array = np.array(value, dtype=float)
    if array.ndim > 1:  # as before: a 0-d value passes here, check_size rejects it
        raise ParameterError(name, array.shape, f"an array of shape {array.shape[:1]}")
    _check_finite(name, array, array)
    return array


@dataclass(frozen=True)
class ImpedanceTarget:
    """Task-space impedance goal for one allocator tick (validated at construction).

    Attributes:
        cartesian_stiffness: Desired Cartesian stiffness K_d at ``frame`` [N/m], 3x3, symmetric
            positive semi-definite, expressed in the world-aligned frame at the frame's origin.
            Zero eigenvalues are free directions. Default: zeros (no Cartesian task).
        wrench: Desired wrench at ``frame`` [N, N·m], shape (6,) = (force, moment) in the
            world-aligned frame, or (3,) = force only. Mapped to joints by ``J^T wrench``.
        joint_torque: Desired joint torque feed-forward [N·m], shape (n,), added to ``J^T wrench``
            (e.g. gravity compensation plus assistance). Sign: torque applied to the link.
        joint_stiffness: Optional per-joint stiffness targets [N·m/rad], shape (n,), > 0.
        frame: Name of the frame the Cartesian terms refer to; ``None`` means the hand frame.
        cartesian_weight: Weight of the relative Cartesian stiffness match [-].
        joint_stiffness_weight: Weight of each joint-stiffness target [-], scalar or (n,);
            0 disables a joint's target.
        torque_weight: Weight of the torque match, relative to the nominal torque [-].
        nominal_stiffness: Joint stiffness [N·m/rad] (n,) the weak log pull draws toward, or
            ``None`` (default): each joint's own share of the target,
            ``clip(j_i^T K_d j_i, k_floor,i, k_max)`` with ``j_i`` the i-th column of the
            translational Jacobian and ``k_floor,i`` the softest stiffness whose envelope holds
            the demanded torque (``laws.stiffness_for_torque``); with ``K_d = 0`` that is the
            softest stiffness that holds the torque (the old softness push).
        nominal_weight: Weight of the pull ``w_n sum_i (ln k_i - ln k_nom,i)^2`` [-]. Default
            1e-2: 1 % of a full log miss of one Cartesian axis, so it decides only what the
            target leaves open (a flat direction, e.g. the abduction joint at the neutral
            posture, where the hand lies 19 mm from its axis).
        swivel_stiffness: Stiffness of the elbow swivel (the joint-space null direction ``n``
            of the hand's translational Jacobian, unit norm) [N·m/rad], ``k_n = n^T K_q n``,
            or ``None`` (no swivel term). Default 100 N·m/rad: the patient feels it when the
            elbow is pushed sideways with the hand held; a human elbow holding a posture is
            of that order (tens to a hundred N·m/rad), stiff enough that the swivel does not
            flop, soft enough not to fight the patient's own elbow placement.
        swivel_weight: Weight of the swivel residual ``w_n' ln(k_n / swivel_stiffness)^2`` [-].
            Default 0.1.
        damping_ratio: Damping ratio rendered on every mode of the joints' rendered stiffness
            and the joint-space inertia [-] when no damping matrix is given
            (:func:`~exo_vsa.allocation.damping.joint_damping`). Default 0.5: holds and pushes
            settle in about one period with 16 % overshoot.
        cartesian_damping: Hand damping D_x [N·s/m] (3, 3), symmetric PSD, or None; rendered
            as ``J^T D_x J``. Given (or ``joint_damping`` given), it replaces the ratio.
        joint_damping: Joint damping [N·m·s/rad] (n,), added to ``J^T D_x J``, or None.
        physical_limit: Hybrid field [N/m], or None (default: all physical). The physical
            springs are asked for K_d with its eigenvalues capped at this value; the rest,
            ``K_d - K_x`` (K_x the springs' achieved hand stiffness; stiffening where the
            springs are softer, softening where they are stiffer), is rendered actively by
            the motors every control tick (``Allocation.active_stiffness``). The rule and its
            safety reason: :mod:`exo_vsa.allocation.hybrid`.
    """

    cartesian_stiffness: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    wrench: np.ndarray | None = None
    joint_torque: np.ndarray | None = None
    joint_stiffness: np.ndarray | None = None
    frame: str | None = None
    cartesian_weight: float = 1.0
    joint_stiffness_weight: float | np.ndarray = 1.0
    torque_weight: float = 1.0
    nominal_stiffness: np.ndarray | None = None
    nominal_weight: float = 1e-2
    swivel_stiffness: float | None = 100.0
    swivel_weight: float = 0.1
    damping_ratio: float = 0.5
    cartesian_damping: np.ndarray | None = None
    joint_damping: np.ndarray | None = None
    physical_limit: float | None = None

    def __post_init__(self) -> None:
        value = self.cartesian_stiffness
        cached = None
        if type(value) is np.ndarray and value.dtype == _FLOAT and value.shape == (3, 3):
            # a K_d seen before (same bytes, so already validated): no copy, no checks
            cached = _DECOMPOSITIONS.get(value.tobytes())
        if cached is None:
            cached = _decompose(_finite_array("cartesian_stiffness", value, (3, 3)))
        root, rank, stiffness = cached
        object.__setattr__(self, "cartesian_stiffness", stiffness)
        object.__setattr__(self, "_sqrt_stiffness", root)
        object.__setattr__(self, "_rank", rank)
        if self.wrench is not None:
            wrench = np.array(self.wrench, dtype=float)
            if wrench.shape not in ((3,), (6,)):
                raise ParameterError("wrench", wrench.shape, "an array of shape (6,) or (3,)")
            wrench = _finite_array("wrench", wrench, wrench.shape)
            if wrench.shape == (3,):
                wrench = np.concatenate([wrench, np.zeros(3)])
            object.__setattr__(self, "wrench", wrench)
        if self.joint_torque is not None:
            object.__setattr__(self, "joint_torque", _vector("joint_torque", self.joint_torque))
        if self.joint_stiffness is not None:
            target = _vector("joint_stiffness", self.joint_stiffness)
            if (target <= 0.0).any():
                raise ParameterError("joint_stiffness", target.tolist(), "values > 0 [N·m/rad]")
            object.__setattr__(self, "joint_stiffness", target)
        for name in ("cartesian_weight", "torque_weight", "nominal_weight", "swivel_weight"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ParameterError(name, value, "a finite value >= 0")
        self._check_impedance_extras()
        weight = self.joint_stiffness_weight
        if isinstance(weight, (int, float)):
            if not (math.isfinite(weight) and weight >= 0.0):
                raise ParameterError("joint_stiffness_weight", weight, ">= 0")
        else:
            array = np.array(weight, dtype=float)
            if not (np.isfinite(array).all() and (array >= 0.0).all()):
                raise ParameterError("joint_stiffness_weight", weight, ">= 0")

    def _check_impedance_extras(self) -> None:
        """Validate the nominal, swivel, damping and hybrid fields (SI, see the class)."""
        if self.nominal_stiffness is not None:
            nominal = _vector("nominal_stiffness", self.nominal_stiffness)
            if (nominal <= 0.0).any():
                raise ParameterError("nominal_stiffness", nominal.tolist(), "values > 0 [N·m/rad]")
            object.__setattr__(self, "nominal_stiffness", nominal)
        for name in ("swivel_stiffness", "physical_limit"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ParameterError(name, value, "None or a finite value > 0")
        if not (math.isfinite(self.damping_ratio) and 0.0 <= self.damping_ratio <= 2.0):
            raise ParameterError("damping_ratio", self.damping_ratio, "a value in [0, 2]")
        if self.cartesian_damping is not None:
            damping = _finite_array("cartesian_damping", self.cartesian_damping, (3, 3))
            damping = 0.5 * (damping + damping.T)
            if np.linalg.eigvalsh(damping).min() < -PSD_TOLERANCE * max(
                1.0, float(np.abs(damping).max())
            ):
                raise ParameterError("cartesian_damping", damping.tolist(), "symmetric PSD [N·s/m]")
            object.__setattr__(self, "cartesian_damping", damping)
        if self.joint_damping is not None:
            damping = _vector("joint_damping", self.joint_damping)
            if (damping < 0.0).any():
                raise ParameterError("joint_damping", damping.tolist(), "values >= 0 [N·m·s/rad]")
            object.__setattr__(self, "joint_damping", damping)

    @property
    def damped_by_matrix(self) -> bool:
        """Whether damping is given as a matrix (``cartesian_damping``/``joint_damping``)."""
        return self.cartesian_damping is not None or self.joint_damping is not None

    @property
    def sqrt_stiffness(self) -> np.ndarray:
        """K_d^(1/2) [N^0.5/m^0.5], 3x3 symmetric."""
        return self._sqrt_stiffness  # type: ignore[attr-defined,no-any-return]

    @property
    def rank(self) -> int:
        """Number of constrained (non-free) Cartesian directions."""
        return self._rank  # type: ignore[attr-defined,no-any-return]

    def check_size(self, n: int) -> None:
        """Raise :class:`ParameterError` if a per-joint array does not have ``n`` entries."""
        for name in ("joint_torque", "joint_stiffness", "nominal_stiffness", "joint_damping"):
            value = getattr(self, name)
            if value is not None and value.shape != (n,):
                raise ParameterError(name, value.shape, f"shape ({n},), one per actuated joint")
        if isinstance(self.joint_stiffness_weight, (int, float)):
            return
        weight = np.asarray(self.joint_stiffness_weight)
        if weight.ndim and weight.shape != (n,):
            raise ParameterError("joint_stiffness_weight", weight.shape, f"a scalar or ({n},)")
