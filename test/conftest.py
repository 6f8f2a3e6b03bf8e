"""Shared fixtures: a private ROS_DOMAIN_ID per test that starts nodes."""

import itertools
import os

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')

# one block of ids per pytest process, one id per test; 1..101 stay free for the user
_BASE = 102 + (os.getpid() % 5) * 25
_IDS = itertools.count()


@pytest.fixture
def domain_id(monkeypatch):
    """A ROS_DOMAIN_ID no other test of this session uses; set in the environment too."""
    value = _BASE + next(_IDS) % 25
    monkeypatch.setenv('ROS_DOMAIN_ID', str(value))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return value
