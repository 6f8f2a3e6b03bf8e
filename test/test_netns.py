"""
The namespaces that stand in for hosts (``tools.netns``): made, joined, and always removed.

Root only but the checksum one; without root they skip with the reason.
"""

import os
import subprocess
import sys

import pytest

from ftdob_ros.tools import netns

UNAVAILABLE = netns.unavailable()
needs_root = pytest.mark.skipif(bool(UNAVAILABLE), reason=UNAVAILABLE or 'ok')

# sends N numbered datagrams from side a to side b and prints what b received, in order
ECHO = """
import socket, sys, time
role, addr, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
if role == 'rx':
    s.bind((addr, 47000)); s.settimeout(5.0); print('ready', flush=True); got = []
    try:
        while len(got) < n:
            got.append(int(s.recv(64)))
    except socket.timeout:
        pass
    print(' '.join(map(str, got)), flush=True)
else:
    for k in range(n):
        s.sendto(str(k).encode(), (addr, 47000)); time.sleep(0.001)
"""


def _send(link, n):
    rx = subprocess.Popen(link.prefix('b') + [sys.executable, '-c', ECHO, 'rx',
                                              link.addresses['b'], str(n)],
                          stdout=subprocess.PIPE, text=True)
    assert rx.stdout.readline().strip() == 'ready'
    subprocess.run(link.prefix('a') + [sys.executable, '-c', ECHO, 'tx', link.addresses['b'],
                                       str(n)], check=True, timeout=30)
    out, _ = rx.communicate(timeout=30)
    return [int(k) for k in out.split()]


@needs_root
def test_a_link_carries_udp_between_its_sides_and_is_removed_after():
    with netns.Link() as link:
        names = set(link.names.values())
        assert names <= set(netns.namespaces())
        assert _send(link, 50) == list(range(50))
    assert not names & set(netns.namespaces())


@needs_root
def test_the_delaying_bridge_keeps_every_datagram_in_order_under_jitter():
    with netns.Link(delay=True) as link:
        link.set_delay(2.0, 1.5)
        assert _send(link, 200) == list(range(200))
        names = set(link.names.values())
    assert not names & set(netns.namespaces())


@needs_root
def test_the_namespaces_are_removed_when_the_block_raises():
    with pytest.raises(RuntimeError, match='inside'):
        with netns.Link() as link:
            names = set(link.names.values())
            raise RuntimeError('inside')
    assert not names & set(netns.namespaces())


@needs_root
def test_sweep_removes_the_namespaces_of_a_process_that_is_gone_and_keeps_the_others():
    dead = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'],
                          capture_output=True, text=True, check=True)
    gone = f'{netns.PREFIX}-{int(dead.stdout)}-0-a'
    alive = f'{netns.PREFIX}-{os.getpid()}-99-a'     # this process's: it runs
    for name in (gone, alive):
        subprocess.run(['ip', 'netns', 'add', name], check=True)
    try:
        netns.sweep()   # (another test's Link may sweep it first: the outcome is the same)
        assert gone not in netns.namespaces()
        assert alive in netns.namespaces()
    finally:
        netns.remove(gone)
        netns.remove(alive)


def test_a_frame_with_a_checksum_left_to_the_device_goes_on_with_none():
    frame = bytearray(14 + 20 + 8 + 4)
    frame[12:14] = b'\x08\x00'
    frame[14] = 0x45          # IPv4, 20-byte header
    frame[23] = 17            # UDP
    frame[14 + 20 + 6:14 + 20 + 8] = b'\xab\xcd'
    netns._zero_udp_checksum(frame)
    assert frame[14 + 20 + 6:14 + 20 + 8] == b'\x00\x00'
    tcp = bytearray(frame)
    tcp[23], tcp[40:42] = 6, b'\xab\xcd'
    netns._zero_udp_checksum(tcp)
    assert tcp[40:42] == b'\xab\xcd'
