"""Tests of the critical sections: signals wait for them, and are raised once they end."""

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from exo_vsa._signals import deferred_signals

#: A child that sends itself Ctrl-C while trimesh (through yourdfpy) imports inside one of its
#: ``except BaseException`` guards (``from networkx import Graph`` in trimesh/base.py).
KICK_DURING_IMPORT = textwrap.dedent(
    """
    import importlib.abc, os, signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)  # a background child ignores it

    class KickDuringImport(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name == "networkx":
                sys.meta_path.remove(self)
                os.kill(os.getpid(), signal.SIGINT)
            return None

    sys.meta_path.insert(0, KickDuringImport())
    if sys.argv[1] == "whole":
        from exo_vsa._signals import import_whole
        import_whole("yourdfpy")
    else:
        import yourdfpy
    print("import finished, Ctrl-C lost", flush=True)
    """
)


def test_ctrl_c_during_the_yourdfpy_import_is_raised_after_it():
    """Ctrl-C inside trimesh's import guards (a plain import loses it) is raised by import_whole."""
    child = subprocess.run(
        [sys.executable, "-c", KICK_DURING_IMPORT, "whole"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert child.returncode in (-signal.SIGINT, 128 + signal.SIGINT)
    assert "Ctrl-C lost" not in child.stdout and "KeyboardInterrupt" in child.stderr


def test_signal_inside_the_section_waits_then_interrupts():
    """SIGINT inside deferred_signals() lets the block finish, then raises KeyboardInterrupt."""
    finished = []
    with pytest.raises(KeyboardInterrupt), deferred_signals() as received:
        os.kill(os.getpid(), signal.SIGINT)
        finished.append(True)
    assert finished == [True] and received == [signal.SIGINT]


def test_absorbing_section_swallows_the_signal():
    """With reraise=False a signal received inside the block is recorded, not raised."""
    with deferred_signals(reraise=False) as received:
        os.kill(os.getpid(), signal.SIGINT)
    assert received == [signal.SIGINT]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
