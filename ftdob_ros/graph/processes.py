"""
The node processes of one graph: started, killed, restarted and stopped, one by one.

The one process driver: ``ftdob bringup``, the fault bench and the graph tests all start
nodes through it. Each process hosts one node (the executable ``ros2 run`` starts) or
several (a container, as the layout says), with its output relayed line by line;
:func:`stop_graph` stops them as Ctrl-C in each terminal would. :class:`NodeGraph` holds
the processes of one graph on one params file, so that one of them can be SIGKILLed and
started again while the others run on.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from ftdob_ros import config
from ftdob_ros import topics
from ftdob_ros.bag.load import SUFFIXES
from ftdob_ros.config import graph_params
from ftdob_ros.errors import GraphError
from ftdob_ros.graph import environment

PACKAGE = config.PACKAGE


def executable(name: str) -> list:
    """
    Command that starts node ``name`` the way ``ros2 run ftdob_ros <name>`` does.

    On a ROS install (AMENT_PREFIX_PATH) that is <prefix>/lib/ftdob_ros/<name>; in this
    repository's venv the same console script sits next to the interpreter.
    """
    for prefix in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        exe = Path(prefix) / 'lib' / PACKAGE / name
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    exe = Path(sys.executable).parent / name
    if exe.is_file():
        return [str(exe)]
    found = shutil.which(name)
    if found:
        return [found]
    return [sys.executable, '-m', f'ftdob_ros.nodes.{name}']


class NodeProcess:
    """One node process with its output relayed line by line (prefixed with its name)."""

    def __init__(self, name: str, args: list, env: dict, *, relay=print, cmd=None):
        self.name = name
        # ``cmd``: another command than ``name``'s executable (a host's prefix before it,
        # the bench's bare loop)
        self.cmd = (executable(name) if cmd is None else list(cmd)) + list(args)
        self.lines = []
        self._relay = relay
        self.proc = subprocess.Popen(self.cmd, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1,
                                     start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip('\n')
            self.lines.append(line)
            if self._relay is not None:
                self._relay(f'[{self.name}] {line}')

    @property
    def running(self) -> bool:
        return self.proc.poll() is None

    def _signal_group(self, sig):
        if self.running:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def interrupt(self):
        """Send SIGINT (what Ctrl-C does)."""
        self._signal_group(signal.SIGINT)

    def wait(self, timeout: float) -> int | None:
        """Wait for the exit; None if still running after ``timeout`` seconds."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        self._reader.join(timeout=2.0)
        return code

    def cpu_seconds(self) -> float | None:
        """Return the CPU time the process has used (user + system) [s], None once gone."""
        try:
            fields = Path(f'/proc/{self.proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')  # utime, stime

    def kill(self):
        """SIGKILL (the last resort)."""
        self._signal_group(signal.SIGKILL)
        self.wait(5.0)


class CpuMeter:
    """
    The CPU some processes use between two moments, as fractions of one core.

    ``sources`` maps a name to a function giving the CPU seconds used so far (a node
    process's :meth:`NodeProcess.cpu_seconds`, or this process's). :meth:`begin` takes the
    first snapshot (once: later calls keep it), :meth:`stop` the second.
    """

    def __init__(self, sources: dict):
        self.sources = sources
        self.start = None

    def _snapshot(self):
        return time.monotonic(), {n: f() for n, f in self.sources.items()}

    def begin(self):
        """Take the first snapshot, unless it was taken already."""
        if self.start is None:
            self.start = self._snapshot()

    def stop(self) -> dict:
        """Return {name: fraction of one core} since :meth:`begin` ({} without it)."""
        if self.start is None:
            return {}
        (t0, cpu0), (t1, cpu1) = self.start, self._snapshot()
        return {n: (cpu1[n] - cpu0[n]) / (t1 - t0) for n in cpu0
                if cpu0[n] is not None and cpu1.get(n) is not None and t1 > t0}


STOP_TIMEOUT_S = 20.0  # a node that has not exited this long after SIGINT is killed


def stop_graph(procs: dict, stages, *, timeout_s: float = STOP_TIMEOUT_S, say=None,
               between=None) -> tuple[dict, list]:
    """
    Stop node processes stage by stage, as Ctrl-C in each terminal would.

    The running processes of ``procs`` ({name: NodeProcess}) named in a stage (a sequence of
    names) get SIGINT together and up to ``timeout_s`` to exit; one that does not is killed
    (and said so through ``say``). The next stage starts once the last has exited.
    ``between()`` runs after each stage (bringup drains its monitor there).

    Returns
    -------
    codes : dict
        Name -> exit code (negative: killed by that signal).
    killed : list
        The names of the nodes that had to be killed.

    """
    codes, killed = {}, []
    for stage in stages:
        names = [n for n in stage if n in procs]
        for name in names:
            procs[name].interrupt()
        end = time.monotonic() + timeout_s
        for name in names:
            p = procs[name]
            if p.wait(max(end - time.monotonic(), 0.0)) is None:
                if say is not None:
                    say(f'node {name} did not stop on SIGINT within {timeout_s:g} s: killed')
                p.kill()
                killed.append(name)
            codes[name] = p.proc.returncode
        if between is not None:
            between()
    return codes, killed


# the recorder writes its buffer out this often, so that the growing bag tells that the
# graph runs (its default suits a long recording, not a watcher)
FLUSH_PERIOD_S = 0.2
LOG_LINES = 10  # the last lines of a node's output an error quotes


class NodeGraph:
    """
    The processes of one graph, each started with the same ``--ros-args``.

    A process hosts one node (its executable) or several (a container, ``-p nodes:=[...]``):
    ``processes`` maps each process to its nodes (``config.processes``). ``ftdob bringup``
    starts its graph through one (the nodes wait for its lifecycle transitions);
    :meth:`autostarted` makes the graph the fault bench and the tests drive, whose nodes
    activate themselves, so that a process started again comes back alone.

    Parameters
    ----------
    processes : dict
        {process: the nodes it hosts}, in start order.
    args : sequence of str
        The arguments of every process (``--ros-args --params-file ...``).
    env : dict
        The environment of the node processes (``environment.graph_env``).
    relay : callable, optional
        Takes each line a process prints, prefixed with ``[process] ``, as it comes.
    poll_s : float
        How often [s] :meth:`run_for` checks the processes and its condition.
    hosts : dict, optional
        {process: the command prefix that starts it elsewhere}, e.g. ``ip netns exec NAME``
        for a "host" that is a network namespace (``tools.netns``); the others start here.
    command : callable, optional
        ``command(process, nodes)``: the program that runs a process, before ``args``,
        instead of the node's executable or the container (the bench's bare loop).

    Attributes
    ----------
    lines : list of str
        Every process's output so far, line by line, each prefixed with ``[process] ``.
    procs : dict
        {process: NodeProcess}, the last one started of each.
    down : set
        The processes killed on purpose and not started again yet.
    params, path, bag : dict, Path, Path
        Of an :meth:`autostarted` graph: the parameters the nodes run with, the params
        file and the bag directory (written only with a recorder); None otherwise.

    """

    def __init__(self, processes: dict, args, env: dict, *, relay=None, poll_s: float = 0.05,
                 hosts: dict | None = None, command=None):
        self.processes = {name: tuple(nodes) for name, nodes in processes.items()}
        self.hosts = dict(hosts or {})
        self.command = command
        self.names = list(self.processes)
        self.args, self.env = list(args), env
        self.poll_s = poll_s
        self._relay = relay
        self.params = self.path = self.bag = None
        self._pattern = None
        self.lines = []
        self.procs = {}
        self.down = set()

    @classmethod
    def autostarted(cls, directory, domain_id: int, params: dict, *, record: bool = True,
                    storage: str = 'mcap', transport: str | None = None,
                    layout: str = 'processes',
                    hosts: dict | None = None, poll_s: float = 0.05) -> NodeGraph:
        """
        Return the graph of ``params`` whose nodes activate themselves (``autostart``).

        The parameters are those bringup gives the nodes (``config.graph_params``), but for
        the start-up. With ``record`` the recorder writes the bag ``directory/bag`` and
        flushes it every FLUSH_PERIOD_S.

        Parameters
        ----------
        directory : path-like
            Where the params file (``params.yaml``) and the bag go; it must exist.
        domain_id : int
            The ROS_DOMAIN_ID of the node processes.
        params : dict
            {node: parameters} of the graph (``config.apply_overrides``' output).
        record : bool
            Start a recorder too.
        storage : str
            The recorder's storage, 'mcap' or 'sqlite3'.
        transport : str, optional
            The Fast DDS transport (``environment.TRANSPORTS``, with its discovery range;
            default: loopback, on this host).
        layout : str
            How the nodes are spread over processes (``config.LAYOUTS``).
        hosts : dict, optional
            As for the constructor.
        poll_s : float
            As for the constructor.

        """
        directory = Path(directory)
        bag = directory / 'bag'
        params = graph_params(params, record=bag if record else None, storage=storage,
                              managed=False)
        if record:
            params['recorder']['flush_period_s'] = FLUSH_PERIOD_S
        path = directory / 'params.yaml'
        path.write_text(config.dump_params(params))
        graph = cls(config.processes(layout, record),
                    ['--ros-args', '--params-file', str(path)],
                    environment.graph_env(domain_id, transport=transport),
                    hosts=hosts, poll_s=poll_s)
        graph.params, graph.path, graph.bag = params, path, bag
        graph._pattern = '*' + {s: suffix for suffix, s in SUFFIXES.items()}[storage]
        return graph

    def start(self, name: str) -> NodeProcess:
        """Start process ``name`` (again, if it was killed); return it."""
        self.down.discard(name)
        nodes = self.processes[name]
        if self.command is not None:
            cmd, args = list(self.command(name, nodes)), self.args
        else:
            cmd = executable(name)
            args = self.args if nodes == (name,) else \
                self.args + ['-p', f'nodes:=[{", ".join(nodes)}]']
        self.procs[name] = NodeProcess(name, args, self.env, relay=self._line,
                                       cmd=list(self.hosts.get(name, ())) + cmd)
        return self.procs[name]

    def host(self, node: str) -> str:
        """Return the process that hosts ``node``."""
        return next(p for p, nodes in self.processes.items() if node in nodes)

    def _line(self, line: str):
        self.lines.append(line)
        if self._relay is not None:
            self._relay(line)

    def start_all(self):
        """Start every process of the graph, in start order."""
        for name in self.names:
            self.start(name)

    def kill(self, name: str):
        """SIGKILL node ``name``: it is down on purpose until started again."""
        self.down.add(name)
        self.procs[name].kill()

    def _process_lines(self, name: str) -> list:
        return [ln for ln in self.lines if ln.startswith(f'[{name}]')]

    def log(self, node: str) -> list:
        """Return the output lines of ``node`` so far (of every process that hosted it)."""
        host = self.host(node)
        lines = self._process_lines(host)
        if self.processes[host] == (node,):
            return lines
        return [ln for ln in lines if f'[{node}]' in ln[len(host) + 2:]]

    def check_alive(self):
        """
        Check that every node not killed on purpose is running.

        Raises
        ------
        GraphError
            A process has exited; the message names its nodes and quotes its last
            LOG_LINES lines.

        """
        for name, p in self.procs.items():
            if name not in self.down and not p.running:
                p.wait(1.0)   # (its last lines are read to the end)
                nodes = self.processes[name]
                what = f'node {name}' if nodes == (name,) else \
                    f'process {name} (nodes {", ".join(nodes)})'
                raise GraphError(
                    f'{what} died (exit code {p.proc.returncode}):\n' +
                    '\n'.join(self._process_lines(name)[-LOG_LINES:]))

    def run_for(self, seconds: float, check=None) -> bool:
        """
        Let the graph run ``seconds`` while every node not killed on purpose stays alive.

        Parameters
        ----------
        seconds : float
            How long [s] at most.
        check : callable, optional
            Stop as soon as ``check()`` is true.

        Returns
        -------
        bool
            True if ``check()`` came true in time, False otherwise (always False without
            ``check``).

        Raises
        ------
        GraphError
            A node died meanwhile (:meth:`check_alive`).

        """
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.check_alive()
            if check is not None and check():
                return True
            time.sleep(self.poll_s)
        return False

    def cpu_meter(self) -> CpuMeter:
        """Return a :class:`CpuMeter` of the graph's processes (those started so far)."""
        return CpuMeter({n: p.cpu_seconds for n, p in self.procs.items()})

    def run_until_complete(self, deadline_s: float) -> bool:
        """Run until the plant has run its duration_s (it logs so); False at the deadline."""
        return self.run_for(deadline_s, check=lambda: any(
            topics.PLANT_COMPLETE in line for line in self.log('plant')))

    def recorded_bytes(self) -> int:
        """Return the size [bytes] of the recording so far (flushed every FLUSH_PERIOD_S)."""
        files = list(self.bag.glob(self._pattern))
        return files[0].stat().st_size if files else 0

    def wait_recording(self, more_bytes: int = 300 * 300, deadline_s: float = 30.0):
        """
        Run until the recording has grown by ``more_bytes`` (300 * 300: about 300 samples).

        Then the graph is going: DDS discovery on a loaded host can take seconds, and the
        plant starts only once the graph is there.

        Raises
        ------
        GraphError
            It did not grow so within ``deadline_s`` [s] (the message quotes the plant's
            last lines), or a node died.

        """
        target = self.recorded_bytes() + more_bytes
        if not self.run_for(deadline_s, check=lambda: self.recorded_bytes() > target):
            raise GraphError(
                f'the recording did not grow by {more_bytes} bytes in {deadline_s:g} s:\n' +
                '\n'.join(self.log('plant')[-LOG_LINES:]))

    def outage(self, name: str, seconds: float, noticed=None) -> tuple[int, int]:
        """
        Kill ``name``, let the graph run ``seconds``, start it again.

        Parameters
        ----------
        name : str
            The node.
        seconds : float
            How long [s] it stays down.
        noticed : callable, optional
            The wait starts once ``noticed()`` is true (up to 30 s): an outage counts from
            when the rest of the graph runs without the node (a node killed hard can stall
            its peers for a while, see docs/graph.md, "The transport").

        Returns
        -------
        t_kill, t_back : int
            The wall times [ns] of the kill and of the new start.

        Raises
        ------
        GraphError
            ``noticed()`` did not come true within 30 s, or another node died.

        """
        t_kill = time.time_ns()
        self.kill(name)
        if noticed is not None and not self.run_for(30.0, check=noticed):
            raise GraphError(f'the graph did not notice {name} gone in 30 s')
        self.run_for(seconds)
        t_back = time.time_ns()
        self.start(name)
        return t_kill, t_back

    def stop_all(self, *, say=None, between=None) -> tuple[dict, list]:
        """
        SIGINT the processes one by one, the last started first (the recorder last).

        One at a time: a process that destroys its DDS participant while its discovery
        still removes a peer that is going away can hang for good with the Fast DDS 2.14
        of the PyPI wheels (DomainParticipant::set_listener waits for the discovery
        callback on a deadline that overflows without pthread_cond_clockwait, and spins
        holding the mutex the callback needs to finish). See :func:`stop_graph`.

        Returns
        -------
        codes : dict
            {process: exit code} (negative: killed by that signal, as a process killed on
            purpose and not started again).
        killed : list
            The processes that did not stop on SIGINT in time and were killed.

        """
        return stop_graph(self.procs, [(n,) for n in reversed(self.names)], say=say,
                          between=between)
