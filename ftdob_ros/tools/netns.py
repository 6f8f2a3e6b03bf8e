"""
Network namespaces that stand in for two hosts on one machine, made and removed here.

The one home of the namespace helpers of the tests across "hosts" and of ``ftdob bench
--graph --only network``. :class:`Link` makes two namespaces, ``a`` and ``b``, each with
its loopback up and one end of a link, and removes them on exit, also when the block
raises; :meth:`Link.prefix` is the command prefix that runs a process in one of them. The
namespaces are named ``ftdob-<pid>-<n>-<side>``: one left behind by a killed process (its
pid gone) is removed by the next :func:`sweep`, which every :class:`Link` runs first.

Addresses and routes exist only inside the namespaces made here (``10.231.<n>.1/24`` in
``a``, ``.2`` in ``b``, and a multicast route on the link), and the only traffic is
between them: nothing here touches the host's own interfaces, routes or qdiscs.

The link is a veth pair, or, with ``delay=True``, two veth pairs through a third namespace
in which :func:`bridge` (``python -m ftdob_ros.tools.netns bridge``) forwards every frame
after a set delay and jitter. It stands in for ``tc netem``, which this package's hosts may
lack (a kernel without sch_netem); being a Python process it adds some 0.1 ms of its own,
measured by the bench at delay 0. Jitter is uniform and keeps the frames' order.

Root only (CAP_NET_ADMIN and CAP_SYS_ADMIN): :func:`unavailable` says why not, for a test
to skip with the reason.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import os
import random
import re
import select
import signal
import socket
import subprocess
import sys
import time

PREFIX = 'ftdob'
PLANT_SIDE = {'plant', 'recorder'}   # the nodes that run in namespace a
_COUNTER = itertools.count()
_NAME = re.compile(rf'^{PREFIX}-(\d+)-\d+-[abm]$')


def _ip(*args, check=True) -> subprocess.CompletedProcess:
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


@functools.cache
def unavailable() -> str:
    """Return why namespaces cannot be made here ('' if they can), found out once."""
    if os.geteuid() != 0:
        return 'network namespaces need root (CAP_NET_ADMIN, CAP_SYS_ADMIN)'
    name = f'{PREFIX}-{os.getpid()}-probe-a'
    try:
        made = _ip('netns', 'add', name, check=False)
    except FileNotFoundError:
        return 'the ip command (iproute2) is not installed'
    if made.returncode != 0:
        return f'cannot make a network namespace: {made.stderr.strip()}'
    _ip('netns', 'del', name, check=False)
    return ''


def namespaces() -> list:
    """Return the names of this host's network namespaces."""
    out = _ip('netns', 'list', check=False).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove(name: str):
    """Kill what runs in namespace ``name`` and remove it (its links go with it)."""
    pids = _ip('netns', 'pids', name, check=False).stdout.split()
    for pid in pids:
        try:
            os.kill(int(pid), signal.SIGKILL)
        except (ProcessLookupError, ValueError):
            pass
    _ip('netns', 'del', name, check=False)


def sweep() -> list:
    """Remove the namespaces of this module whose process is gone; return their names."""
    gone = [n for n in namespaces()
            if (m := _NAME.match(n)) and not _alive(int(m.group(1)))]
    for name in gone:
        remove(name)
    return gone


class Link:
    """
    Two network namespaces ``a`` and ``b`` joined by a link, for the life of a ``with``.

    Parameters
    ----------
    delay : bool
        Join them through a middle namespace whose bridge delays frames
        (:meth:`set_delay`); without it, by a veth pair.

    Attributes
    ----------
    names : dict
        {'a': name, 'b': name} (and 'm' for the middle one).
    addresses : dict
        {'a': address, 'b': address}: each side's address on the link.

    """

    def __init__(self, *, delay: bool = False):
        n = next(_COUNTER)
        self.delay = delay
        base = f'{PREFIX}-{os.getpid()}-{n}'
        self.names = {side: f'{base}-{side}' for side in ('a', 'b', 'm')[:3 if delay else 2]}
        subnet = 10 + (os.getpid() * 7 + n) % 240
        self.addresses = {'a': f'10.231.{subnet}.1', 'b': f'10.231.{subnet}.2'}
        self.ifaces = {'a': f'fd{n}a', 'b': f'fd{n}b'}
        self._bridge = None
        self._made = []

    def __enter__(self) -> Link:
        sweep()
        try:
            self._make()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()

    def _make(self):
        for side, name in self.names.items():
            _ip('netns', 'add', name)
            self._made.append(name)
            _ip('-n', name, 'link', 'set', 'lo', 'up')
        a, b = self.ifaces['a'], self.ifaces['b']
        if not self.delay:
            _ip('link', 'add', a, 'netns', self.names['a'], 'type', 'veth', 'peer', 'name', b,
                'netns', self.names['b'])
        else:
            m = self.names['m']
            for side in ('a', 'b'):
                _ip('link', 'add', self.ifaces[side], 'netns', self.names[side], 'type', 'veth',
                    'peer', 'name', f'{self.ifaces[side]}m', 'netns', m)
                # the bridge reads every frame, not only those to its own address
                _ip('-n', m, 'link', 'set', f'{self.ifaces[side]}m', 'promisc', 'on', 'up')
        for side in ('a', 'b'):
            ns, dev = self.names[side], self.ifaces[side]
            _ip('-n', ns, 'addr', 'add', f'{self.addresses[side]}/24', 'dev', dev)
            _ip('-n', ns, 'link', 'set', dev, 'up')
            # multicast (DDS discovery on the subnet) goes out on the link, as a host's goes
            # out by its default route; without a route the namespace has none to send it on
            _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)
        if self.delay:
            self.set_delay(0.0)

    def hosts(self, processes) -> dict:
        """
        Return {process: prefix} for ``processes``: the plant's side (a) and the rest (b).

        The plant and the recorder run in ``a`` (the robot: its driver, and a recorder
        beside it); every other process (the control nodes, or their container) in ``b``.
        """
        return {p: self.prefix('a' if set(nodes) <= PLANT_SIDE else 'b')
                for p, nodes in dict(processes).items()}

    def graph(self, directory, domain_id: int, params: dict, *, layout: str = 'processes',
              record: bool = True, poll_s: float = 0.02):
        """
        Return the autostarted graph of ``params`` split over the link (:meth:`hosts`).

        Over the network transport, discovering on the subnet: the link's, the only one the
        namespaces have.
        """
        from ftdob_ros import config
        from ftdob_ros.graph.processes import NodeGraph

        return NodeGraph.autostarted(directory, domain_id, params, record=record,
                                     transport='network', layout=layout,
                                     hosts=self.hosts(config.processes(layout, record)),
                                     poll_s=poll_s)

    def prefix(self, side: str) -> list:
        """Return the command prefix that runs a process in namespace ``side``."""
        return ['ip', 'netns', 'exec', self.names[side]]

    def cut(self):
        """Take the link down (side a's end: both sides lose it)."""
        _ip('-n', self.names['a'], 'link', 'set', self.ifaces['a'], 'down')

    def restore(self):
        """Bring the link up again."""
        _ip('-n', self.names['a'], 'link', 'set', self.ifaces['a'], 'up')

    def set_delay(self, delay_ms: float, jitter_ms: float = 0.0):
        """Make the bridge delay every frame ``delay_ms`` +- ``jitter_ms`` (uniform)."""
        if not self.delay:
            raise ValueError('a Link made without delay=True has no bridge')
        self._stop_bridge()
        m = self.names['m']
        self._bridge = subprocess.Popen(
            self.prefix('m') + [sys.executable, '-m', 'ftdob_ros.tools.netns', 'bridge',
                                f'{self.ifaces["a"]}m', f'{self.ifaces["b"]}m',
                                '--delay-ms', str(delay_ms), '--jitter-ms', str(jitter_ms)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        line = self._bridge.stdout.readline()   # 'bridge: up' once its sockets are bound
        if 'bridge: up' not in line:
            rest = self._bridge.stdout.read() if self._bridge.poll() is not None else ''
            raise RuntimeError(f'the delaying bridge in {m} did not start: {line}{rest}')

    def _stop_bridge(self) -> str:
        bridge, self._bridge = self._bridge, None
        if bridge is None:
            return ''
        bridge.send_signal(signal.SIGINT)
        try:
            out, _ = bridge.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            bridge.kill()
            out, _ = bridge.communicate()
        return out

    def close(self):
        """Stop the bridge, kill what still runs in the namespaces, remove them."""
        self._stop_bridge()
        for name in reversed(self._made):
            remove(name)
        self._made = []


ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4


def _zero_udp_checksum(frame: bytearray):
    """
    Clear the UDP checksum of an IPv4 frame (0: none, which IPv4 allows).

    A frame read off a veth can carry a checksum the sender left for the device to finish
    (checksum offload); sent on by a raw socket it would arrive wrong and be dropped.
    """
    if len(frame) >= 42 and frame[12:14] == b'\x08\x00' and frame[23] == 17:
        ihl = (frame[14] & 0x0F) * 4
        offset = int.from_bytes(frame[20:22], 'big') & 0x1FFF
        if offset == 0 and len(frame) >= 14 + ihl + 8:
            frame[14 + ihl + 6:14 + ihl + 8] = b'\x00\x00'


def bridge(if_a: str, if_b: str, delay_ms: float, jitter_ms: float = 0.0, seed: int = 0):
    """
    Forward every frame between two interfaces after ``delay_ms`` +- ``jitter_ms``; until SIGINT.

    Each direction is a FIFO: a frame leaves at its receive time plus the delay and a
    uniform jitter, but never before the frame ahead of it (no reordering).
    """
    rng = random.Random(seed)
    socks = {}
    for name in (if_a, if_b):
        s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
        s.bind((name, 0))
        s.setblocking(False)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        socks[name] = s
    out = {if_a: socks[if_b], if_b: socks[if_a]}
    queues = {name: [] for name in socks}   # FIFO per incoming interface: (due, frame)
    heads = {name: 0 for name in socks}
    last_due = {name: 0 for name in socks}
    counts = {'forwarded': 0, 'dropped': 0}
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    delay_ns, jitter_ns = int(delay_ms * 1e6), int(jitter_ms * 1e6)
    by_fd = {s.fileno(): name for name, s in socks.items()}
    print('bridge: up', flush=True)
    while not stop:
        now = time.monotonic_ns()
        due = [queues[n][heads[n]][0] for n in socks if heads[n] < len(queues[n])]
        timeout = None if not due else max(0.0, (min(due) - now) * 1e-9)
        try:
            ready, _, _ = select.select(list(socks.values()), [], [],
                                        0.2 if timeout is None else min(timeout, 0.2))
        except InterruptedError:
            continue
        now = time.monotonic_ns()
        for s in ready:
            name = by_fd[s.fileno()]
            while True:
                try:
                    data, addr = s.recvfrom(1 << 16)
                except (BlockingIOError, InterruptedError):
                    break
                if addr[2] == PACKET_OUTGOING:
                    continue   # (what this bridge itself sent out on that interface)
                frame = bytearray(data)
                _zero_udp_checksum(frame)
                jitter = rng.randint(-jitter_ns, jitter_ns) if jitter_ns else 0
                leave = max(now + delay_ns + jitter, last_due[name])
                last_due[name] = leave
                queues[name].append((leave, frame))
        now = time.monotonic_ns()
        for name in socks:
            q, i = queues[name], heads[name]
            while i < len(q) and q[i][0] <= now:
                try:
                    out[name].send(q[i][1])
                    counts['forwarded'] += 1
                except OSError:
                    counts['dropped'] += 1
                i += 1
            if i > 1000:
                del q[:i]
                i = 0
            heads[name] = i
    print(f'bridge: down, {counts["forwarded"]} frames forwarded, {counts["dropped"]} '
          f'dropped', flush=True)


def main(argv=None) -> int:
    """``python -m ftdob_ros.tools.netns bridge IF_A IF_B --delay-ms D [--jitter-ms J]``."""
    ap = argparse.ArgumentParser(prog='ftdob_ros.tools.netns')
    sub = ap.add_subparsers(dest='command', required=True)
    b = sub.add_parser('bridge', help='forward frames between two interfaces, delayed')
    b.add_argument('if_a')
    b.add_argument('if_b')
    b.add_argument('--delay-ms', type=float, default=0.0)
    b.add_argument('--jitter-ms', type=float, default=0.0)
    b.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    bridge(args.if_a, args.if_b, args.delay_ms, args.jitter_ms, args.seed)
    return 0


if __name__ == '__main__':
    sys.exit(main())
