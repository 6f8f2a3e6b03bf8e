"""bringup's Session: what it changes in this process, and that it gives it back."""

import os
import signal

import pytest
from rclpy._rclpy_pybind11 import RCLError

from ftdob_ros.graph import launcher
from ftdob_ros.graph.runners import Run
from ftdob_ros.graph.runners import Session


def _run(tmp_path, domain_id):
    return Run(node_params={}, params_path=tmp_path / 'params.yaml', domain=domain_id,
               say=lambda _text: None)


def test_a_session_that_cannot_start_leaves_sigint_and_the_environment(tmp_path, domain_id,
                                                                       monkeypatch):
    monkeypatch.delenv(launcher.PROFILES_VAR, raising=False)
    before = signal.getsignal(signal.SIGINT)
    missing = ['--ros-args', '--params-file', str(tmp_path / 'missing.yaml')]
    with pytest.raises(RCLError):
        with Session(_run(tmp_path, domain_id), args=missing):
            pass
    assert signal.getsignal(signal.SIGINT) is before
    assert launcher.PROFILES_VAR not in os.environ


def test_a_session_gives_back_sigint_and_the_environment(tmp_path, domain_id, monkeypatch):
    monkeypatch.delenv(launcher.PROFILES_VAR, raising=False)
    before = signal.getsignal(signal.SIGINT)
    with Session(_run(tmp_path, domain_id), args=[]) as session:
        assert signal.getsignal(signal.SIGINT) is not before
        assert os.environ.get(launcher.PROFILES_VAR)
        session.spin(0.01)
    assert signal.getsignal(signal.SIGINT) is before
    assert launcher.PROFILES_VAR not in os.environ
