"""Tests of ``exo-vsa view LOG``: serves the log headless with --serve, skips cleanly without."""

import numpy as np
import psutil
import pytest
from _viz_data import short_log

from exo_vsa.cli import main


@pytest.fixture()
def log_path(tmp_path):
    """The short synthetic log saved as an .npz (the layout a demo writes)."""
    path = tmp_path / "run.npz"
    np.savez(path, **short_log())
    return path


def test_view_without_display_skips_with_a_reason(log_path, capsys, monkeypatch):
    """With no display and no browser, `view` prints why it skipped and exits 0 at once."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("BROWSER", "")
    from exo_vsa.viz import viewer

    if viewer.display_available()[0]:
        pytest.skip("this machine has a browser, so the viewer is not skipped")
    assert main(["view", str(log_path)]) == 0
    assert "skipped" in capsys.readouterr().out


def test_view_serve_plays_the_log_on_loopback_and_cleans_up(log_path, capsys):
    """`view --serve --loops 1` prints a 127.0.0.1 URL, plays once, and leaves no server."""
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    assert main(["view", str(log_path), "--serve", "--loops", "1"]) == 0
    out = capsys.readouterr().out
    assert "http://127.0.0.1:" in out and "listening loopback only" in out
    after = {p.pid for p in psutil.Process().children(recursive=True) if p.is_running()}
    leftover = [psutil.Process(p) for p in after - before]
    assert all(p.status() == psutil.STATUS_ZOMBIE for p in leftover), leftover


def test_view_rejects_a_missing_log(tmp_path, capsys):
    """A missing file is a typed error (exit 2) naming the log."""
    assert main(["view", str(tmp_path / "none.npz"), "--serve"]) == 2
    assert "log" in capsys.readouterr().err


def test_ctrl_c_stops_view_and_its_server(log_path):
    """SIGINT (Ctrl-C) to a running `exo-vsa view` exits 0 and leaves no server process."""
    import signal
    import subprocess
    import sys

    child = subprocess.Popen(
        [sys.executable, "-m", "exo_vsa.cli", "view", str(log_path), "--serve"],
        stdout=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as in a terminal
    )
    try:
        for line in child.stdout:
            if "looping" in line:
                break
        servers = psutil.Process(child.pid).children(recursive=True)
        assert servers, "view started no server"
        child.send_signal(signal.SIGINT)
        assert child.wait(timeout=20) == 0
        assert "stopped" in child.stdout.read()
    finally:
        if child.poll() is None:
            child.kill()
    gone, alive = psutil.wait_procs(servers, timeout=5)
    assert not alive, alive


@pytest.mark.parametrize("port", ["0", "70000", "-1"])
def test_view_refuses_ports_outside_1_to_65535(log_path, capsys, port):
    """--port 0, 70000 or -1 exits 2 naming the port and the valid range (no URL printed)."""
    assert main(["view", str(log_path), "--serve", "--port", port]) == 2
    captured = capsys.readouterr()
    assert f"port = {port} is invalid: expected an integer in [1, 65535]" in captured.err
    assert "http://" not in captured.out


def _spawn_view(log_path):
    import signal
    import subprocess
    import sys

    return subprocess.Popen(
        [sys.executable, "-m", "exo_vsa.cli", "view", str(log_path), "--serve"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as in a terminal
    )


def test_ctrl_c_in_the_first_seconds_stops_view(log_path):
    """Ctrl-C right after the URL is printed (replay not yet looping) stops view and its server."""
    import signal

    child = _spawn_view(log_path)
    try:
        line = child.stdout.readline()
        assert "open http://127.0.0.1:" in line, line
        servers = psutil.Process(child.pid).children(recursive=True)
        assert servers, "view started no server"
        child.send_signal(signal.SIGINT)
        child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 0
    gone, alive = psutil.wait_procs(servers, timeout=5)
    assert not alive, alive


def test_view_refuses_a_damaged_log_with_a_log_error(tmp_path, capsys):
    """A truncated .npz is refused (exit 2) with the LogError naming the file, not BadZipFile."""
    path = tmp_path / "run.npz"
    np.savez(path, **short_log())
    path.write_bytes(path.read_bytes()[:5000])
    assert main(["view", str(path), "--serve"]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "a readable .npz archive" in err


def test_view_refuses_a_log_whose_urdf_names_an_outside_mesh(tmp_path, capsys):
    """A log whose urdf_xml names a mesh outside the allowed roots exits 2; nothing is served."""
    log = dict(short_log())
    xml = str(log["urdf_xml"].item())
    end = xml.index("</link>")
    mesh = '<visual><geometry><mesh filename="/etc/hostname"/></geometry></visual>'
    log["urdf_xml"] = np.array(xml[:end] + mesh + xml[end:])
    path = tmp_path / "run.npz"
    np.savez(path, **log)
    assert main(["view", str(path), "--serve"]) == 2
    captured = capsys.readouterr()
    assert "outside the allowed roots" in captured.err and "http://" not in captured.out
