"""Shared fixtures: a private ROS_DOMAIN_ID per test that starts nodes."""

import os

import pytest

from ftdob_ros.graph.launcher import DomainLease

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MPLBACKEND', 'Agg')


@pytest.fixture
def domain_id(monkeypatch):
    """
    A ROS_DOMAIN_ID that no other test, in this or a concurrent pytest process, uses while
    this test runs (an exclusive lock per id); set in the environment too.
    """
    lease = DomainLease()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(lease.id))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield lease.id
    lease.release()
