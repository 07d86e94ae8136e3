"""Tests of the live viewer: loopback-only sockets (from the OS), cleanup, decimated updates."""

import ipaddress
import subprocess
import sys

import numpy as np
import psutil
import pytest
from _viz_data import ARM_URDF, short_log

from exo_vsa.exceptions import ParameterError
from exo_vsa.viz.viewer import LiveViewer, replay_loop


def _listening(pid):
    return [c for c in psutil.Process(pid).net_connections(kind="inet") if c.status == "LISTEN"]


@pytest.fixture(scope="module")
def viewer():
    """A live viewer of the test arm (closed at the end of the module)."""
    with LiveViewer(ARM_URDF, hand_frame="hand", quiet=True) as live:
        yield live


def test_server_listens_on_loopback_only(viewer):
    """Every listening socket of the server process (HTTP and ZeroMQ) is on a loopback address."""
    sockets = _listening(viewer.server.process.pid)
    assert len(sockets) >= 2  # the HTTP/websocket listener and the ZeroMQ socket
    for sock in sockets:
        assert ipaddress.ip_address(sock.laddr.ip).is_loopback, sock
    ports = {sock.laddr.port for sock in sockets}
    assert int(viewer.url.rsplit(":", 1)[1].split("/")[0]) in ports  # the printed URL is served
    assert viewer.url.startswith("http://127.0.0.1:")


def _stream(viewer):
    log = short_log()
    names = ("stiffness", "spring_torque", "hand_position", "cartesian_stiffness")
    return [
        viewer.on_state(float(t), q, {k: log[k][i] for k in names})
        for i, (t, q) in enumerate(zip(log["t"], log["q"], strict=True))
    ]


def test_on_state_is_decimated_to_the_rate(viewer):
    """A 1 kHz stream for 1.5 s has a frame due every 1/30 s (46); each is drawn or counted."""
    before = viewer.frames_drawn + viewer.frames_skipped
    drawn = _stream(viewer)
    assert sum(drawn) == 46  # frames due at k / 30 s, k = 0 .. 45, each on the next sample
    log = short_log()
    gaps = np.diff(log["t"][np.flatnonzero(drawn)])
    dt = 1e-3  # [s] the log's sample period
    assert np.all(gaps >= viewer.period_s - dt - 1e-9) and np.all(gaps <= viewer.period_s + dt)
    assert viewer.flush()
    assert viewer.frames_drawn + viewer.frames_skipped - before == 46  # none lost uncounted
    assert not viewer.failed


def test_synchronous_viewer_draws_every_due_frame():
    """With background=False every due call draws before returning (46 frames for 1.5 s)."""
    with LiveViewer(ARM_URDF, hand_frame="hand", quiet=True, background=False) as live:
        assert sum(_stream(live)) == live.frames_drawn == 46
        assert live.frames_skipped == 0


def test_time_going_back_draws_at_once(viewer):
    """After t restarts (a looping replay) the next call draws."""
    viewer.on_state(10.0, np.zeros(4))
    assert viewer.on_state(0.0, np.zeros(4))


def test_replay_loop_plays_the_log_once(viewer):
    """replay_loop with loops=1 draws one frame per 1/30 s of the log."""
    log = {k: v[:301] for k, v in short_log().items() if np.ndim(v) and len(v) == 1501}
    assert replay_loop(viewer, log, loops=1, speed=10.0) == 10  # 0.3 s at 30 fps


def test_close_leaves_no_server_process():
    """After close() the server process is gone (its pid no longer runs)."""
    live = LiveViewer(ARM_URDF, quiet=True)
    pid = live.server.process.pid
    assert psutil.pid_exists(pid)
    live.close()
    live.close()  # idempotent
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def test_server_exits_when_its_parent_is_killed():
    """A viewer whose process is SIGKILLed (no cleanup runs) does not leave its server behind."""
    code = (
        "import sys, time\n"
        "from exo_vsa.viz.viewer import LiveViewer\n"
        f"v = LiveViewer({str(ARM_URDF)!r}, quiet=True)\n"
        "print('pid', v.server.process.pid, flush=True)\n"
        "time.sleep(60)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    line = ""
    while not line.startswith("pid "):
        line = child.stdout.readline()
        assert line, "the child exited before printing its server's pid"
    server_pid = int(line.split()[1])
    assert psutil.pid_exists(server_pid)
    child.kill()
    child.wait()
    server = psutil.Process(server_pid)
    try:
        server.wait(timeout=10)  # the server polls its parent every 0.5 s
    except psutil.TimeoutExpired:
        server.kill()
        pytest.fail("the server outlived its killed parent")


def test_explicit_host_is_honoured_and_rate_is_checked():
    """A bad rate raises ParameterError; an explicit host (127.0.0.2) is the one bound."""
    with pytest.raises(ParameterError, match="rate_hz"):
        LiveViewer(ARM_URDF, rate_hz=0.0, quiet=True)
    with LiveViewer(ARM_URDF, host="127.0.0.2", quiet=True) as live:
        addresses = {s.laddr.ip for s in _listening(live.server.process.pid)}
        assert addresses == {"127.0.0.2"}
        assert live.url.startswith("http://127.0.0.2:")


@pytest.mark.parametrize("port", [0, 70000, -5, 1.5, True])
def test_viewer_refuses_a_port_before_starting_a_server(port):
    """A port outside [1, 65535] (or not an integer) is a ParameterError; no server is started."""
    before = psutil.Process().children(recursive=True)
    with pytest.raises(ParameterError, match="port"):
        LiveViewer(ARM_URDF, port=port, quiet=True)
    assert psutil.Process().children(recursive=True) == before


def test_exposure_warning_names_the_web_and_zeromq_ports():
    """A non-loopback host gets a warning naming both exposed URLs; loopback hosts get none."""
    from exo_vsa.viz.viewer import exposure_warning

    web, zmq = "http://0.0.0.0:7000/static/", "tcp://0.0.0.0:6000"
    warning = exposure_warning("0.0.0.0", web, zmq)
    assert "WARNING" in warning and web in warning and zmq in warning
    for host in ("127.0.0.1", "127.0.0.2", "::1", "localhost"):
        assert exposure_warning(host, web, zmq) == ""
