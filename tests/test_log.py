"""Tests of ``SimLog`` saving (atomic, kill-safe) and loading (bounded, validated, typed errors)."""

import io
import json
import multiprocessing
import os
import random
import signal
import zipfile

import numpy as np
import pytest

from exo_vsa.exceptions import LogError
from exo_vsa.sim.log import LOG_FILE, METRICS_FILE, SimLog

N_JOINTS = 2


def make_log(samples: int = 50, version: int = 0) -> SimLog:
    """A small synthetic log of a 2-joint arm; ``version`` is stamped in q[0, 0] and metrics."""
    rng = np.random.default_rng(version)
    t = np.arange(1, samples + 1) * 1e-3
    arrays = {
        "t": t,
        "q": rng.normal(size=(samples, N_JOINTS)),
        "stiffness": rng.uniform(1.0, 50.0, size=(samples, N_JOINTS)),
        "hand_ref": np.full((samples, 3), np.nan),
        "hand_position": rng.normal(size=(samples, 3)),
        "current": rng.normal(size=(samples, 2 * N_JOINTS)),
        "hard_stop": np.zeros((samples, N_JOINTS)),
    }
    arrays["q"][0, 0] = version
    return SimLog(
        arrays=arrays,
        task="hold",
        joint_names=("shoulder", "elbow"),
        hand_frame="hand",
        urdf_xml="<robot name='r'/>",
        dt=1e-3,
        metrics={"version": version, "duration_s": float(t[-1])},
    )


def rewrite(path, **members):
    """Rewrite the archive at ``path``: each keyword replaces a member (None removes it)."""
    with zipfile.ZipFile(path) as archive:
        contents = {info.filename: archive.read(info) for info in archive.infolist()}
    for key, array in members.items():
        contents.pop(f"{key}.npy", None)
        if array is not None:
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asanyarray(array), allow_pickle=True)
            contents[f"{key}.npy"] = buffer.getvalue()
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in contents.items():
            archive.writestr(name, data)


def test_round_trip_keeps_arrays_metadata_and_metrics(tmp_path):
    """save then load gives the same arrays, metadata and metrics, marked complete."""
    log = make_log()
    log.save(tmp_path)
    back = SimLog.load(tmp_path)
    for key, array in log.arrays.items():
        assert np.array_equal(back.arrays[key], array, equal_nan=True)
    assert back.joint_names == log.joint_names and back.dt == log.dt
    assert back.metrics["version"] == 0 and back.complete
    on_disk = json.loads((tmp_path / METRICS_FILE).read_text())
    assert on_disk["save_id"] == back.metrics["save_id"] and on_disk["complete"] is True
    assert not list(tmp_path.glob(".*.tmp"))


def test_incomplete_log_loads_with_its_flag_and_reason(tmp_path):
    """A log marked incomplete loads, and says so with the reason."""
    log = make_log()
    log.mark_incomplete("interrupted (SIGINT, Ctrl-C)")
    log.save(tmp_path)
    back = SimLog.load(tmp_path)
    assert not back.complete
    assert back.metrics["incomplete_reason"] == "interrupted (SIGINT, Ctrl-C)"


def test_stale_metrics_json_is_never_mixed_with_new_arrays(tmp_path):
    """A metrics.json from another save (killed between the renames) is not read back."""
    make_log(version=1).save(tmp_path)
    stale = (tmp_path / METRICS_FILE).read_text()
    make_log(version=2).save(tmp_path)
    (tmp_path / METRICS_FILE).write_text(stale)
    back = SimLog.load(tmp_path)
    assert back.metrics["version"] == 2 == back.q[0, 0]


def _save_forever(out, ready) -> None:
    """Child process: save two versions of a log over each other until killed."""
    logs = [make_log(samples=20000, version=v) for v in (1, 2)]
    ready.set()
    k = 0
    while True:
        logs[k % 2].save(out)
        k += 1


def test_kill_at_random_moments_while_saving_leaves_a_consistent_log(tmp_path):
    """SIGKILL at random moments of saves over a good log: the log loads, arrays match metrics."""
    out = tmp_path / "run"
    make_log(version=1).save(out)
    context = multiprocessing.get_context("fork")  # a real process, without re-importing
    rng = random.Random(16)
    for _ in range(10):
        ready = context.Event()
        child = context.Process(target=_save_forever, args=(out, ready), daemon=True)
        child.start()
        assert ready.wait(timeout=60)
        child.join(timeout=rng.uniform(0.0, 0.3))
        os.kill(child.pid, signal.SIGKILL)
        child.join()
        assert child.exitcode == -signal.SIGKILL
        back = SimLog.load(out)
        assert back.metrics["version"] in (1, 2)
        assert back.q[0, 0] == back.metrics["version"]


def good_log(tmp_path):
    make_log().save(tmp_path)
    return tmp_path / LOG_FILE


@pytest.mark.parametrize(
    ("members", "key", "expected"),
    [
        ({"t": None}, "t", "missing"),
        ({"t": np.r_[np.arange(49) * 1e-3, np.nan]}, "t", "finite"),
        ({"t": np.r_[np.arange(48) * 1e-3, 0.01, 0.01]}, "t", "strictly increasing"),
        ({"q": np.zeros((49, N_JOINTS))}, "q", "50 rows"),
        ({"stiffness": np.zeros((50, 3))}, "stiffness", r"shape \(50, 2\)"),
        ({"current": np.zeros((50, 2))}, "current", r"shape \(50, 4\)"),
        ({"q": np.array([[object()]] * 50, dtype=object)}, "q", "numeric or text array"),
        ({"q": np.array([["a", "b"]] * 50)}, "q", "numeric array"),
        ({"dt": np.array(-1e-3)}, "dt", "finite period"),
        ({"task": None}, "task", "text entry"),
        ({"joint_names": np.zeros(2)}, "joint_names", "names"),
        ({"metrics_json": np.array("{not json")}, "metrics_json", "valid JSON"),
        ({"metrics_json": np.array("[1, 2]")}, "metrics_json", "JSON object"),
        ({"metrics_json": np.array("[" * 100_000)}, "metrics_json", "valid JSON"),
    ],
)
def test_load_refuses_a_broken_layout_naming_the_key(tmp_path, members, key, expected):
    """Missing/NaN/non-increasing t, row or width mismatches, bad dtypes, bad metadata: LogError."""
    path = good_log(tmp_path)
    rewrite(path, **members)
    with pytest.raises(LogError, match=expected) as info:
        SimLog.load(path)
    assert info.value.key == key and info.value.path == str(path)


def test_load_refuses_a_zip_bomb_before_decompressing(tmp_path):
    """A member declaring more than the bound (uncompressed) is refused before it is read."""
    path = good_log(tmp_path)
    rewrite(path, bomb=np.zeros((4, 1024, 1024)))  # 32 MiB of zeros, about 32 kB compressed
    assert path.stat().st_size < 1_000_000
    with pytest.raises(LogError, match="total uncompressed size") as info:
        SimLog.load(path, max_bytes=8 * 1024**2)
    assert info.value.key == "bomb"


def test_load_refuses_a_header_declaring_more_data_than_stored(tmp_path):
    """An .npy header claiming 7 TiB in a small member is refused before any allocation."""
    path = good_log(tmp_path)
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    )
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("huge.npy", buffer.getvalue() + b"\0" * 64)
    with pytest.raises(LogError, match="bytes of data for shape") as info:
        SimLog.load(path)
    assert info.value.key == "huge"


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "flip"])
def test_damaged_archives_become_log_errors(tmp_path, damage):
    """Truncated, garbage, empty or bit-flipped files: LogError, never BadZipFile/EOFError."""
    path = good_log(tmp_path)
    data = bytearray(path.read_bytes())
    if damage == "truncate":
        data = data[: len(data) // 2]
    elif damage == "garbage":
        data = bytearray(os.urandom(len(data)))
    elif damage == "empty":
        data = bytearray()
    else:
        data[len(data) // 3] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(LogError):
        SimLog.load(path)


def test_missing_file_is_a_log_error(tmp_path):
    """A folder without log.npz is a LogError naming the path."""
    with pytest.raises(LogError, match="an existing log.npz"):
        SimLog.load(tmp_path)


def test_legacy_log_reads_its_metrics_json_and_refuses_a_broken_one(tmp_path):
    """A log saved without embedded metrics reads metrics.json; broken JSON is a LogError."""
    path = good_log(tmp_path)
    rewrite(path, metrics_json=None, save_id=None)
    (tmp_path / METRICS_FILE).write_text('{"duration_s": 0.05}')
    assert SimLog.load(path).metrics == {"duration_s": 0.05}
    (tmp_path / METRICS_FILE).write_text('{"duration_s": ')
    with pytest.raises(LogError, match="valid JSON"):
        SimLog.load(path)
