"""Study files: one TOML file describes a simulation study; :func:`run_study` runs it.

A study names the robot, the task and its parameters, one or more patients, the actuator,
simulator and allocator settings and what to write. Every table and key is optional except
``task.name``; what is left out keeps the library's default. Units are SI, as everywhere in
the library (the key's docstring in the parameter dataclass gives it)::

    [study]
    name = "reaching-short"        # output folder name, default the file's stem
    duration = 2.0                 # [s], default the task's own

    [robot]                        # default: the packaged exoskeleton
    urdf = "my_arm.urdf"           # relative to the study file
    hand_frame = "tool0"

    [task]
    name = "assist-reaching"       # an id of exo_vsa.tasks.TASKS
    impairment = 0.5               # the task's default patient [0, 1]
    [task.params]                  # the task's parameter dataclass (ReachingParams ...)
    move_time = 1.0
    [task.aan]                     # assist-reaching's adaptation rule (AssistAsNeededParams)
    gain = 15000.0

    [[patient]]                    # one table per patient (or a single [patient] table)
    name = "moderate"
    height = 1.68                  # [m]   } the body size (Anthropometry)
    mass = 70.0                    # [kg]  }
    side = "left"                  # "right" (default) or "left": the arm in the exoskeleton
    misalignment = "elbow=0,0,-0.02"  # exo joint centres off the anatomical ones [m, rad]
    impairment = 0.6               # overrides task.impairment for this patient
    model = "task"                 # "task": the task's default patient; "none": no patient
    spasticity = true              # or a table of SpasticityParams fields

    [actuator]                     # DSOVSAParams fields, every joint
    [dynamics]                     # DynamicsParams fields (scalars), every joint
    [controller]                   # CascadeGains fields (see below)
    [simulator]                    # SimSettings fields
    [allocator]                    # AllocatorSettings fields (not period, initial_pivot)
    [outputs]
    dir = "out/reaching-short"     # default out/<study name>; ``exo-vsa run --out`` wins
    plots = true                   # the PNGs of exo-vsa demo
    csv = false                    # log.csv (the ``tables`` extra)
    parquet = false                # log.parquet (the ``tables`` extra)
    [faults]                       # reserved for fault injection: must be empty for now

Refusals (:class:`~exo_vsa.exceptions.StudyError`, raised by :func:`load_study` before any
simulation) name the file, the dotted key and what is valid: unknown tables and keys, values of
the wrong type, and every value the parameter dataclasses refuse.

Sweeps: a ``[sweep]`` table maps dotted keys to lists of values (``"task.impairment" = [0.2,
0.5]``), plus the design's ``mode``, ``samples`` and ``seed`` (:data:`SWEEP_OPTIONS`,
:mod:`exo_vsa.sweep`). It is validated here (every value through :func:`with_overrides`) and
the axes kept in :attr:`Study.sweep` for the sweep runner; :func:`run_study` runs the base
study only and ``exo-vsa run`` refuses a study that has one (pointing at ``exo-vsa sweep``).
:func:`with_overrides` is the sweep runner's building block: it applies ``{"dotted.key":
value}`` to a study and validates the result.

Controller gains: ``[controller]`` holds :class:`CascadeGains` fields for every joint's cascade
PI (its ``rate`` is the simulator's ``control_period``, so it is not a key here).
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
import sys
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from exo_vsa.actuator import CascadeGains, DSOVSAParams, DynamicsParams
from exo_vsa.allocation import AllocatorSettings
from exo_vsa.exceptions import ParameterError, StudyError
from exo_vsa.patients import NoPatient, PatientModel, SpasticityParams
from exo_vsa.robot import Anthropometry
from exo_vsa.robot.misalignment import Misalignment
from exo_vsa.sim import SimSettings
from exo_vsa.tasks import TASKS, Task

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: Top-level tables of a study file.
TABLES = (
    "study",
    "robot",
    "task",
    "patient",
    "actuator",
    "dynamics",
    "controller",
    "simulator",
    "allocator",
    "outputs",
    "faults",
    "sweep",
)
#: Keys of the tables that are not parameter dataclasses: key -> (default, description).
STUDY_KEYS: dict[str, tuple[Any, str]] = {
    "name": ("", "a non-empty string"),
    "description": ("", "a string"),
    "duration": (None, "a duration > 0 [s]"),
}
ROBOT_KEYS: dict[str, tuple[Any, str]] = {
    "urdf": ("", "a URDF path (relative to the study file)"),
    "hand_frame": ("", "a frame name of the URDF"),
}
PATIENT_KEYS: dict[str, tuple[Any, str]] = {
    "name": ("", "a non-empty string without '/'"),
    "height": (None, "a stature in [1.2, 2.2] m"),
    "mass": (None, "a body mass in [35, 200] kg"),
    "side": ("", "'right' or 'left'"),
    "misalignment": ("", "e.g. 'elbow=0,0,-0.02;shoulder=0.01,0,0' [m] (tilts: *_tilt, rad)"),
    "impairment": (None, "a value in [0, 1]"),
    "model": ("task", "'task' (the task's default patient) or 'none'"),
    "spasticity": (None, "true, false or a table of SpasticityParams fields"),
}
OUTPUT_KEYS: dict[str, tuple[Any, str]] = {
    "dir": ("", "a folder path"),
    "plots": (True, "true or false"),
    "csv": (False, "true or false"),
    "parquet": (False, "true or false"),
}
#: AllocatorSettings fields the simulator sets itself (from [simulator]).
SIMULATOR_OWNED = {"period": "allocator_rate", "initial_pivot": "initial_pivot"}


@dataclass(frozen=True)
class PatientSpec:
    """One patient of a study.

    Attributes:
        name: Output sub-folder when a study has several patients.
        anthropometry: Body size, or None for the loader's default (and for arms without
            cuffs).
        impairment: The task's default patient's impairment [0, 1], or None: the task's.
        model: ``"task"`` (the task's default patient) or ``"none"``.
        spasticity: A stretch reflex added to the patient, or None.
    """

    name: str
    anthropometry: Anthropometry | None = None
    impairment: float | None = None
    model: str = "task"
    spasticity: SpasticityParams | None = None


@dataclass(frozen=True)
class Outputs:
    """What a run writes (``log.npz``, ``metrics.json`` and ``study.toml`` always).

    Attributes:
        directory: Output folder.
        plots: The run's PNGs (as ``exo-vsa demo``).
        csv: ``log.csv``. parquet: ``log.parquet`` (both need the ``tables`` extra).
    """

    directory: Path
    plots: bool = True
    csv: bool = False
    parquet: bool = False


@dataclass(frozen=True)
class Study:
    """A validated study (build it with :func:`load_study` or :func:`parse_study`).

    Attributes:
        name: Study name.
        source: The file it came from (``"<study>"`` for a document in memory).
        document: The validated document (a single ``[patient]`` normalised to a list):
            :func:`with_overrides` edits it, :func:`dump_toml` writes it.
        duration: Simulated time [s], or None: the task's default.
        urdf: URDF file, or None: the packaged exoskeleton.
        hand_frame: Hand frame, or None: the loader's choice.
        task_name: Task id (:data:`exo_vsa.tasks.TASKS`).
        task_options: Keyword arguments of the task class, parameter objects built.
        patients: One or more patients (each gets its own run).
        actuator: ``DSOVSAParams`` field overrides applied to every joint.
        dynamics: Actuator dynamics parameters.
        gains: Cascade PI gains (every joint; the rate follows ``simulator.control_period``).
        settings: Simulator settings.
        allocator: Allocator settings.
        outputs: What to write.
        sweep: Dotted key -> values, for the sweep runner (validated, not run here).
    """

    name: str
    source: str
    document: Mapping[str, Any] = field(repr=False)
    duration: float | None
    urdf: Path | None
    hand_frame: str | None
    task_name: str
    task_options: Mapping[str, Any]
    patients: tuple[PatientSpec, ...]
    actuator: Mapping[str, float]
    dynamics: DynamicsParams
    gains: CascadeGains
    settings: SimSettings
    allocator: AllocatorSettings
    outputs: Outputs
    sweep: Mapping[str, tuple[Any, ...]]

    def task(self, patient: PatientSpec | None = None) -> Task:
        """A fresh task instance (with ``patient``'s impairment when it sets one)."""
        options = dict(self.task_options)
        if patient is not None and patient.impairment is not None:
            options["impairment"] = patient.impairment
        return TASKS[self.task_name](**options)

    def patient_model(self, spec: PatientSpec, task: Task) -> PatientModel | None:
        """The behaviour model of ``spec`` for ``task`` (None: the simulator asks the task)."""
        base: PatientModel | None = NoPatient() if spec.model == "none" else None
        if spec.spasticity is None:
            return base
        return (base or task.patient()).with_spasticity(spec.spasticity)

    def to_toml(self) -> str:
        """The study as TOML text (:func:`load_study` reads it back to an equal study)."""
        return dump_toml(self.document)


@dataclass(frozen=True)
class StudyRun:
    """The outcome of one patient's run.

    Attributes:
        patient: The patient's name.
        log: The simulation log (``log.metrics`` holds the metrics).
        directory: Where its files are.
        files: Files written.
        task_metrics: Keys of ``log.metrics`` that are the task's own (``Task.metrics``).
    """

    patient: str
    log: Any
    directory: Path
    files: tuple[Path, ...]
    task_metrics: tuple[str, ...] = ()


# --- validation ---------------------------------------------------------------------------


class _Checker:
    """Refusals with the file's name, for one study document."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, value: Any, valid: str) -> StudyError:
        return StudyError(self.source, key, value, valid)

    def table(self, document: Mapping[str, Any], key: str) -> dict[str, Any]:
        value = document.get(key, {})
        if not isinstance(value, Mapping):
            raise self.fail(key, value, "a table")
        return dict(value)

    def known(self, table: Mapping[str, Any], prefix: str, keys: typing.Iterable[str]) -> None:
        valid = sorted(keys)
        for key in table:
            if key not in valid:
                raise self.fail(f"{prefix}.{key}", table[key], f"a key among {valid}")

    def plain(
        self, table: Mapping[str, Any], prefix: str, spec: Mapping[str, tuple[Any, str]]
    ) -> dict[str, Any]:
        """Check the keys of a plain table (``spec``: key -> (default, description))."""
        self.known(table, prefix, spec)
        out = {}
        for key, (default, valid) in spec.items():
            if key not in table:
                out[key] = default
                continue
            value = table[key]
            if isinstance(default, bool):
                ok = isinstance(value, bool)
            elif isinstance(default, str):
                ok = isinstance(value, str) and (value != "" or key == "description")
            elif key == "spasticity":
                ok = isinstance(value, (bool, Mapping))
            else:  # a number
                ok = _is_number(value)
            if not ok:
                raise self.fail(f"{prefix}.{key}", value, valid)
            out[key] = float(value) if _is_number(value) else value
        return out

    def params(
        self, cls: type, table: Mapping[str, Any], prefix: str, exclude: tuple[str, ...] = ()
    ) -> Any:
        """``cls(**table)`` after checking keys and value types against its fields' defaults;
        the dataclass's own ParameterError becomes a StudyError on the same key."""
        defaults = _defaults(cls)
        fields_ = {k: v for k, v in defaults.items() if k not in exclude}
        self.known(table, prefix, fields_)
        kinds = {f.name: str(f.type) for f in dataclasses.fields(cls)}
        values = {
            key: self.value(f"{prefix}.{key}", table[key], fields_[key], kinds[key])
            for key in table
        }
        try:
            return cls(**values)
        except ParameterError as error:
            name = error.field if error.field in values else next(iter(values), error.field)
            raise self.fail(
                f"{prefix}.{name}", values.get(name, error.value), error.valid
            ) from None
        except (TypeError, ValueError) as error:
            raise self.fail(prefix, table, f"valid {cls.__name__} fields ({error})") from None

    def value(self, key: str, value: Any, default: Any, kind: str = "") -> Any:
        """``value`` converted to the type of ``default`` (TOML arrays -> tuples; an array is
        accepted where the field's annotation ``kind`` allows a tuple)."""
        if isinstance(value, list) and "tuple" in kind:
            return _numbers(self, key, value)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise self.fail(key, value, "true or false")
            return value
        if isinstance(default, str):
            if not isinstance(value, str):
                raise self.fail(key, value, "a string")
            return value
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            if not _is_number(value):
                raise self.fail(key, value, f"a number (default {default!r})")
            return value if isinstance(default, int) and isinstance(value, int) else float(value)
        if isinstance(default, tuple) or default is None:
            return _numbers(self, key, value)
        raise self.fail(key, value, "a value this file format cannot set (library default)")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _numbers(checker: _Checker, key: str, value: Any) -> Any:
    """A number, or (nested) arrays of numbers as tuples of floats."""
    if _is_number(value):
        return float(value)
    if isinstance(value, list):
        return tuple(_numbers(checker, key, v) for v in value)
    raise checker.fail(key, value, "a finite number or an array of numbers")


def _defaults(cls: type) -> dict[str, Any]:
    """Public init fields of a dataclass -> their default (fields without one left out)."""
    out = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name.startswith("_"):
            continue
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


def task_options(cls: type[Task]) -> dict[str, type | None]:
    """The task class's keyword arguments -> their parameter dataclass (None: a number)."""
    hints = typing.get_type_hints(cls.__init__)
    out: dict[str, type | None] = {}
    for name in inspect.signature(cls.__init__).parameters:
        if name == "self":
            continue
        kinds = [t for t in typing.get_args(hints.get(name)) or (hints.get(name),)]
        data = [t for t in kinds if isinstance(t, type) and dataclasses.is_dataclass(t)]
        out[name] = data[0] if data else None
    return out


def parse_study(
    document: Mapping[str, Any], source: str = "<study>", base: Path | None = None
) -> Study:
    """Validate a study document (the parsed TOML) into a :class:`Study`.

    Args:
        document: The parsed TOML.
        source: Its file name, for messages.
        base: Folder relative paths are resolved against (the file's folder); default the
            current directory.

    Raises:
        StudyError: Unknown tables or keys, wrong types, refused values.
    """
    check = _Checker(source)
    document = copy.deepcopy(dict(document))  # a private copy: normalised below
    check.known(document, "<top>", TABLES)
    base = base or Path(".")
    stem = Path(source).stem if source != "<study>" else "study"

    study = check.plain(check.table(document, "study"), "study", STUDY_KEYS)
    if study["duration"] is not None and study["duration"] <= 0.0:
        raise check.fail("study.duration", study["duration"], STUDY_KEYS["duration"][1])
    name = study["name"] or stem
    robot = check.plain(check.table(document, "robot"), "robot", ROBOT_KEYS)
    urdf = (base / robot["urdf"]) if robot["urdf"] else None
    if urdf is not None and not urdf.is_file():
        raise check.fail("robot.urdf", robot["urdf"], f"an existing URDF file (looked in {base})")

    task_name, cls, options = _task(check, document)

    patients = _patients(check, document, cls, options)
    normalised = typing.cast(dict, document)  # our deep copy
    normalised["patient"] = [dict(p) for p in _patient_tables(check, document)]

    actuator_table = check.table(document, "actuator")
    actuator_obj = check.params(DSOVSAParams, actuator_table, "actuator")
    actuator = {k: getattr(actuator_obj, k) for k in actuator_table}
    dynamics = check.params(
        DynamicsParams,
        check.table(document, "dynamics"),
        "dynamics",
        exclude=("motor_1", "motor_2"),
    )
    gains = check.params(
        CascadeGains, check.table(document, "controller"), "controller", exclude=("rate",)
    )
    settings = check.params(SimSettings, check.table(document, "simulator"), "simulator")
    allocator = _allocator(check, document)
    outputs = _outputs(check, document, name)
    faults = check.table(document, "faults")
    if faults:
        key = next(iter(faults))
        raise check.fail(
            f"faults.{key}", faults[key], "nothing yet: [faults] is reserved for fault injection"
        )

    parsed = Study(
        name=name,
        source=source,
        document=document,
        duration=study["duration"],
        urdf=urdf,
        hand_frame=robot["hand_frame"] or None,
        task_name=task_name,
        task_options=options,
        patients=patients,
        actuator=actuator,
        dynamics=dynamics,
        gains=gains,
        settings=settings,
        allocator=allocator,
        outputs=outputs,
        sweep={},
    )
    sweep = _sweep(check, parsed, base)
    return dataclasses.replace(parsed, sweep=sweep)


def _task(check: _Checker, document: Mapping[str, Any]) -> tuple[str, type, dict[str, Any]]:
    """``(task name, task class, its options)`` of the ``[task]`` table, checked by building
    the task once."""
    task_table = check.table(document, "task")
    task_name = task_table.pop("name", None)
    if task_name not in TASKS:
        raise check.fail("task.name", task_name, f"one of {sorted(TASKS)}")
    cls = TASKS[task_name]
    options: dict[str, Any] = {}
    accepted = task_options(cls)
    check.known(task_table, "task", list(accepted) + ["name"])
    for key, value in task_table.items():
        kind = accepted[key]
        if kind is None:
            if not _is_number(value):
                raise check.fail(f"task.{key}", value, "a number")
            options[key] = float(value)
        else:
            if not isinstance(value, Mapping):
                raise check.fail(f"task.{key}", value, f"a table of {kind.__name__} fields")
            options[key] = check.params(kind, value, f"task.{key}")
    try:
        cls(**options)
    except ParameterError as error:
        raise check.fail(f"task.{error.field}", error.value, error.valid) from None
    return task_name, cls, options


def _allocator(check: _Checker, document: Mapping[str, Any]) -> AllocatorSettings:
    """The ``[allocator]`` table (its period and initial pivot belong to the simulator)."""
    allocator_table = check.table(document, "allocator")
    for key in allocator_table:
        if key in SIMULATOR_OWNED:
            raise check.fail(
                f"allocator.{key}",
                allocator_table[key],
                f"no value here: set simulator.{SIMULATOR_OWNED[key]}",
            )
    return typing.cast(
        AllocatorSettings, check.params(AllocatorSettings, allocator_table, "allocator")
    )


def _outputs(check: _Checker, document: Mapping[str, Any], name: str) -> Outputs:
    """The ``[outputs]`` table (default folder ``out/<study name>``)."""
    out = check.plain(check.table(document, "outputs"), "outputs", OUTPUT_KEYS)
    return Outputs(
        Path(out["dir"]) if out["dir"] else Path("out") / name,
        out["plots"],
        out["csv"],
        out["parquet"],
    )


def _patient_tables(check: _Checker, document: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    value = document.get("patient", [])
    tables = [value] if isinstance(value, Mapping) else value
    if not isinstance(tables, list) or not all(isinstance(t, Mapping) for t in tables):
        raise check.fail("patient", value, "a [patient] table or [[patient]] tables")
    return tables or [{}]


def _patients(
    check: _Checker, document: Mapping[str, Any], cls: type[Task], options: Mapping[str, Any]
) -> tuple[PatientSpec, ...]:
    tables = _patient_tables(check, document)
    specs = []
    for i, table in enumerate(tables):
        prefix = "patient" if len(tables) == 1 else f"patient.{i}"
        values = check.plain(table, prefix, PATIENT_KEYS)
        default_name = "patient" if len(tables) == 1 else f"patient-{i + 1}"
        name = values["name"] or default_name
        if "/" in name or name in (".", ".."):
            raise check.fail(f"{prefix}.name", name, PATIENT_KEYS["name"][1])
        if values["model"] not in ("task", "none"):
            raise check.fail(f"{prefix}.model", values["model"], PATIENT_KEYS["model"][1])
        body = None
        if any(values[k] not in (None, "") for k in ("height", "mass", "side", "misalignment")):
            sizes: dict[str, Any] = {
                k: values[k] for k in ("height", "mass", "side") if values[k] not in (None, "")
            }
            try:
                if values["misalignment"]:
                    sizes["misalignment"] = Misalignment.parse(values["misalignment"])
                body = Anthropometry(**sizes)
            except ParameterError as error:
                raise check.fail(f"{prefix}.{error.field}", error.value, error.valid) from None
        impairment = values["impairment"]
        if impairment is not None:
            if "impairment" not in task_options(cls):
                raise check.fail(f"{prefix}.impairment", impairment, "no value: the task has none")
            try:
                cls(**{**options, "impairment": impairment})
            except ParameterError as error:
                raise check.fail(f"{prefix}.impairment", impairment, error.valid) from None
        spasticity = values["spasticity"]
        if spasticity is True:
            spasticity = SpasticityParams()
        elif spasticity is False:
            spasticity = None
        elif spasticity is not None:
            spasticity = check.params(SpasticityParams, spasticity, f"{prefix}.spasticity")
        specs.append(PatientSpec(name, body, impairment, values["model"], spasticity))
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise check.fail("patient.name", names, "a different name for every patient")
    return tuple(specs)


#: Keys of ``[sweep]`` that set the design rather than name an axis: key -> what is valid.
SWEEP_OPTIONS: dict[str, str] = {
    "mode": "'grid' (every combination) or 'random' (samples drawn from the axes)",
    "samples": "an integer >= 1 (random designs)",
    "seed": "an integer >= 0",
}


def _sweep(check: _Checker, study: Study, base: Path) -> dict[str, tuple[Any, ...]]:
    table = check.table(study.document, "sweep")
    axes = {}
    for key, value in table.items():
        if key not in SWEEP_OPTIONS:
            continue
        ok = (
            value in ("grid", "random")
            if key == "mode"
            else isinstance(value, int) and not isinstance(value, bool) and value >= (key != "seed")
        )
        if not ok:
            raise check.fail(f"sweep.{key}", value, SWEEP_OPTIONS[key])
    for key, values in table.items():
        if key in SWEEP_OPTIONS:
            continue
        if not isinstance(values, list) or not values:
            raise check.fail(f"sweep.{key}", values, "a non-empty array of values")
        if key.split(".", 1)[0] in ("sweep", "outputs"):
            raise check.fail(f"sweep.{key}", values, "a key outside [sweep] and [outputs]")
        for value in values:
            try:
                with_overrides(study, {key: value}, base=base, keep_sweep=False)
            except StudyError as error:
                raise check.fail(f"sweep.{key}", value, f"{error.valid} (as {error.key})") from None
        axes[key] = tuple(values)
    return axes


def with_overrides(
    study: Study,
    overrides: Mapping[str, Any],
    base: Path | None = None,
    keep_sweep: bool = True,
) -> Study:
    """``study`` with dotted keys set (``{"task.params.move_time": 1.0, "patient.0.mass":
    80.0}``; an integer part indexes ``[[patient]]``), validated again.

    Args:
        study: The study to start from (not modified).
        overrides: Dotted key -> value (a TOML value: number, string, bool, array, table).
        base: Folder for relative paths; default the study file's folder.
        keep_sweep: Keep the ``[sweep]`` table (False: drop it, e.g. for one sweep point).

    Raises:
        StudyError: A key that does not exist or a refused value.
    """
    document = copy.deepcopy(dict(study.document))
    if not keep_sweep:
        document.pop("sweep", None)
    check = _Checker(study.source)
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        if parts[0] not in TABLES or len(parts) < 2:
            raise check.fail(dotted, value, f"a dotted key 'table.key' with table in {TABLES}")
        node: Any = document
        for i, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise check.fail(dotted, value, f"an index below {len(node)} at '{part}'")
                node = node[int(part)]
            else:
                if part not in node:
                    node[part] = [{}] if (i == 0 and part == "patient") else {}
                node = node[part]
                if isinstance(node, list) and i == len(parts) - 2:
                    raise check.fail(dotted, value, f"an index after '{part}' (e.g. {part}.0)")
        if isinstance(node, list):
            raise check.fail(dotted, value, "a key after the index")
        node[parts[-1]] = value
    if base is None and study.source != "<study>":
        base = Path(study.source).parent
    return parse_study(document, study.source, base)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file.

    Raises:
        StudyError: The file is missing, not TOML, or refused (module docstring).
    """
    path = Path(path)
    if not path.is_file():
        raise StudyError(str(path), "<file>", str(path), "an existing TOML study file")
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise StudyError(str(path), "<file>", path.name, f"valid TOML ({error})") from None
    return parse_study(document, str(path), path.parent)


# --- writing ------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        if math.isnan(value):
            return "nan"
        return repr(value)
    if isinstance(value, str):
        escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
        return f'"{escaped}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise ParameterError("value", value, "a TOML value (number, string, bool, array, table)")


def _toml_key(key: str) -> str:
    bare = key.replace("_", "").replace("-", "").isalnum()
    return key if bare else _toml_value(key)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, Mapping) for v in value)


def _emit(lines: list[str], table: Mapping[str, Any], path: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, Mapping)}
    scalars = {k: v for k, v in scalars.items() if not _is_table_array(v)}
    for key, value in scalars.items():
        lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, Mapping):
            lines.append("")
            lines.append("[" + ".".join(_toml_key(p) for p in [*path, key]) + "]")
            _emit(lines, value, [*path, key])
        elif _is_table_array(value):
            for item in value:
                lines.append("")
                lines.append("[[" + ".".join(_toml_key(p) for p in [*path, key]) + "]]")
                _emit(lines, item, [*path, key])


def dump_toml(document: Mapping[str, Any]) -> str:
    """A study document as TOML text (tables, arrays of tables, the values a study holds)."""
    lines: list[str] = []
    _emit(lines, document, [])
    return "\n".join(lines).lstrip("\n") + "\n"


# --- running ------------------------------------------------------------------------------


def load_model(study: Study, spec: PatientSpec) -> Any:
    """The ``ExoModel`` of ``spec``'s run: the study's URDF and hand frame fitted to the
    patient's body size (before the ``[actuator]`` overrides, which :func:`build_simulator`
    applies)."""
    from exo_vsa.robot import load_exoskeleton

    return load_exoskeleton(
        study.urdf, hand_frame=study.hand_frame, anthropometry=spec.anthropometry
    )


def build_simulator(study: Study, spec: PatientSpec, exo: Any = None) -> Any:
    """The :class:`~exo_vsa.sim.Simulator` of one patient's run (its ``duration`` is the
    study's, or the task's default).

    Args:
        study: The study.
        spec: One of ``study.patients``.
        exo: The model from :func:`load_model` for this patient, to reuse one already loaded
            (the sweep runner keeps one per worker); default: load it.
    """
    from exo_vsa.sim import Simulator

    if exo is None:
        exo = load_model(study, spec)
    if study.actuator:
        params = tuple(dataclasses.replace(p, **study.actuator) for p in exo.actuator_params)
        exo = dataclasses.replace(exo, actuator_params=params)
    task = study.task(spec)
    duration = study.duration or task.default_duration
    return Simulator(
        exo,
        task,
        patient=study.patient_model(spec, task),
        settings=study.settings,
        allocator_settings=study.allocator,
        dynamics=study.dynamics,
        gains=study.gains,
        duration=duration,
    )


def run_study(study: Study, out: str | Path | None = None) -> list[StudyRun]:
    """Run every patient of ``study`` and write its outputs.

    Each patient's run goes to ``out`` (default ``study.outputs.directory``), in a sub-folder
    named after the patient when there are several: ``log.npz``, ``metrics.json``,
    ``study.toml`` (the study as run) and what ``[outputs]`` asks for.

    Raises:
        MissingExtraError: CSV or Parquet output without the ``tables`` extra (before running).
        ExoVsaError: Whatever the robot loader or the simulator refuses.
    """
    from exo_vsa import tables

    if study.outputs.csv or study.outputs.parquet:
        tables.require("pandas", "study outputs csv/parquet")
    if study.outputs.parquet:
        tables.require("pyarrow", "study outputs parquet")
    root = Path(out) if out is not None else study.outputs.directory
    runs = []
    for spec in study.patients:
        sim = build_simulator(study, spec)
        exo, task = sim.exo, sim.task
        log = sim.run(sim.duration)
        directory = root / spec.name if len(study.patients) > 1 else root
        files = list(log.save(directory))
        study_file = directory / "study.toml"
        study_file.write_text(study.to_toml(), encoding="utf-8")
        files.append(study_file)
        if study.outputs.plots:
            from exo_vsa.report import plot_run

            files += list(plot_run(log, directory, exo))
        if study.outputs.csv:
            files.append(tables.write_csv(log, directory / "log.csv"))
        if study.outputs.parquet:
            files.append(tables.write_parquet(log, directory / "log.parquet"))
        own = tuple(task.metrics(log))
        runs.append(StudyRun(spec.name, log, directory, tuple(files), own))
    return runs


__all__ = [
    "SWEEP_OPTIONS",
    "Outputs",
    "PatientSpec",
    "Study",
    "StudyRun",
    "build_simulator",
    "dump_toml",
    "load_model",
    "load_study",
    "parse_study",
    "run_study",
    "with_overrides",
]
