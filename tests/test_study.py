"""Study files: load -> validate -> run, the round trip, the refusals, dotted overrides."""

import json
from pathlib import Path

import pytest

from exo_vsa.cli import main
from exo_vsa.exceptions import StudyError
from exo_vsa.study import dump_toml, load_study, parse_study, run_study, with_overrides

EXAMPLE = Path(__file__).resolve().parents[1] / "demos" / "study_example.toml"

SHORT = """
[study]
name = "short"
duration = 0.3

[task]
name = "passive-rom"

[task.params]
move_time = 0.2
hold_time = 0.05
joint_stiffness = [3000, 3000, 3000, 2500]

[patient]
height = 1.7
mass = 70

[simulator]
allocator_rate = 50

[outputs]
plots = false
"""


def write(tmp_path: Path, text: str, name: str = "study.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_example_study_round_trips_through_toml(tmp_path):
    """The shipped example loads, writes back as TOML and loads again to an equal study."""
    study = load_study(EXAMPLE)
    assert study.task_name == "assist-reaching" and len(study.patients) == 2
    assert study.patients[1].spasticity.gain == (1.0, 0.0, 0.5, 2.0)
    again = load_study(write(tmp_path, study.to_toml(), EXAMPLE.name))
    assert again.document == study.document
    assert again.patients == study.patients and again.task_options == study.task_options
    assert (again.settings, again.allocator, again.dynamics) == (
        study.settings,
        study.allocator,
        study.dynamics,
    )


def test_values_reach_the_parameter_objects(tmp_path):
    """Integers become floats, arrays tuples, and each table its parameter dataclass."""
    study = load_study(write(tmp_path, SHORT))
    params = study.task_options["params"]
    assert params.move_time == 0.2 and params.joint_stiffness == (3000.0, 3000.0, 3000.0, 2500.0)
    assert study.settings.allocator_rate == 50.0 and study.patients[0].anthropometry.mass == 70.0
    assert study.duration == 0.3 and study.outputs.directory == Path("out/short")


@pytest.mark.parametrize(
    ("edit", "key", "valid"),
    [
        ({"simulator": {"dtt": 0.001}}, "simulator.dtt", "a key among"),
        ({"simulator": {"dt": -1.0}}, "simulator.dt", "> 0"),
        ({"simulator": {"dt": "fast"}}, "simulator.dt", "a number"),
        ({"task": {"name": "juggling"}}, "task.name", "one of"),
        ({"task": {"name": "passive-rom", "impairment": 3.0}}, "task.impairment", "[0.0, 1.0]"),
        ({"task": {"name": "passive-rom", "params": {"speed": 1}}}, "task.params.speed", "among"),
        ({"patient": {"height": 3.0}}, "patient.height", "[1.2, 2.2]"),
        ({"patient": {"model": "robot"}}, "patient.model", "'task'"),
        ({"patient": {"spasticity": {"gain": [-1, 0, 0, 0]}}}, "patient.spasticity.gain", ">="),
        ({"actuator": {"nominal_torque": 0}}, "actuator.nominal_torque", "> 0"),
        ({"allocator": {"period": 0.01}}, "allocator.period", "simulator.allocator_rate"),
        ({"outputs": {"csv": "yes"}}, "outputs.csv", "true or false"),
        ({"faults": {"encoder": "stuck"}}, "faults.encoder", "reserved"),
        ({"controller": {"pivot_kp": -1.0}}, "controller.pivot_kp", ">= 0"),
        ({"controller": {"rate": 500.0}}, "controller.rate", "a key among"),
        ({"sweeps": {}}, "<top>.sweeps", "a key among"),
        ({"sweep": {"task.impairment": [0.2, 7.0]}}, "sweep.task.impairment", "[0.0, 1.0]"),
    ],
)
def test_refusals_name_file_key_and_valid_range(tmp_path, edit, key, valid):
    """Unknown keys and bad values raise StudyError with the file, the dotted key and the
    valid range, before any simulation."""
    document = {"task": {"name": "assist-reaching"}, **edit}
    with pytest.raises(StudyError) as caught:
        parse_study(document, str(tmp_path / "bad.toml"))
    error = caught.value
    assert error.key == key and valid in error.valid
    assert str(tmp_path / "bad.toml") in str(error) and key in str(error)


def test_a_file_that_is_not_toml_is_refused(tmp_path):
    """Broken TOML is a StudyError naming the file."""
    with pytest.raises(StudyError, match="valid TOML"):
        load_study(write(tmp_path, "[task\nname = 1"))


def test_overrides_apply_dotted_keys_and_validate(tmp_path):
    """with_overrides sets nested and patient-indexed keys, validates, leaves the base alone."""
    study = load_study(EXAMPLE)
    changed = with_overrides(study, {"task.params.move_time": 0.8, "patient.1.mass": 90.0})
    assert changed.task_options["params"].move_time == 0.8
    assert changed.patients[1].anthropometry.mass == 90.0
    assert study.task_options["params"].move_time == 1.0
    with pytest.raises(StudyError, match="patient.1.mass"):
        with_overrides(study, {"patient.1.mass": 500.0})
    with pytest.raises(StudyError, match="index"):
        with_overrides(study, {"patient.5.mass": 70.0})


def test_sweep_axes_are_validated_and_kept_for_the_sweep_runner(tmp_path, capsys):
    """A [sweep] table loads into Study.sweep; exo-vsa run refuses it (exit 2) pointing at
    exo-vsa sweep, and runs the base study alone with --base."""
    text = SHORT + '\n[sweep]\nmode = "grid"\n"task.params.move_time" = [0.2, 0.3]\n'
    path = write(tmp_path, text)
    assert load_study(path).sweep == {"task.params.move_time": (0.2, 0.3)}
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "exo-vsa sweep" in capsys.readouterr().err
    assert main(["run", "--base", str(path), "--out", str(tmp_path / "out")]) == 0
    as_run = load_study(tmp_path / "out" / "study.toml")
    assert as_run.task_options["params"].move_time == 0.2 and not as_run.sweep


def test_run_writes_logs_metrics_and_the_study_as_run(tmp_path, capsys):
    """exo-vsa run: a table in clinical units on stdout, log, metrics, study.toml, CSV."""
    path = write(tmp_path, SHORT.replace("plots = false", "plots = false\ncsv = true"))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "rom achieved" in captured.out and "deg" in captured.out
    assert "wrote" in captured.err and "wrote" not in captured.out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["task"] == "passive-rom" and metrics["duration_s"] == pytest.approx(0.3)
    assert load_study(out / "study.toml").document == load_study(path).document
    assert (out / "log.csv").read_text().startswith("t_s,")


def test_run_study_gives_each_patient_its_folder(tmp_path):
    """Two patients: two runs in sub-folders named after them, each with its own body size."""
    text = SHORT.replace("[patient]\nheight = 1.7\nmass = 70\n", "")
    text += '\n[[patient]]\nname = "a"\nheight = 1.6\n\n[[patient]]\nname = "b"\nmodel = "none"\n'
    runs = run_study(load_study(write(tmp_path, text)), tmp_path / "out")
    assert [r.patient for r in runs] == ["a", "b"]
    assert all((tmp_path / "out" / r.patient / "log.npz").is_file() for r in runs)
    assert runs[1].log.metrics["patient_work_J"] == 0.0  # model = "none"
    assert "rom_achieved_deg" in runs[0].task_metrics


def test_dump_toml_writes_what_tomllib_reads():
    """dump_toml's output parses back to the same document (strings, arrays, tables)."""
    from exo_vsa.study import tomllib  # tomllib, or tomli on Python 3.10

    document = {
        "study": {"name": 'a "quoted" name', "duration": 1.5},
        "task": {"name": "resistive", "params": {"stiffness": [0.0, 3.0, 0.0, 4.0]}},
        "patient": [{"name": "x", "spasticity": {"gain": [1.0, 0.0, 0.5, 1.5]}}, {"name": "y"}],
        "outputs": {"plots": False},
    }
    assert tomllib.loads(dump_toml(document)) == document


def test_run_json_is_each_patients_metrics(tmp_path, capsys):
    """exo-vsa run --json prints strict JSON keyed by patient name on stdout."""
    path = write(tmp_path, SHORT.replace("duration = 0.3", "duration = 0.1"))
    assert main(["run", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    data = json.loads(capsys.readouterr().out, parse_constant=lambda name: pytest.fail(name))
    assert data["patient"]["task"] == "passive-rom"
