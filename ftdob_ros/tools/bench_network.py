"""
The network section of ``ftdob bench --graph``: the loop across a link with a delay.

The dc_motor graph at 1000 Hz, realtime, split as on a robot (``tools.netns``: the plant and
the recorder in namespace a, the control nodes in b) over the network transport, with the
link delaying every frame each way by each of DELAYS (one-way delay and uniform jitter, ms),
for each controller ``estimate_timing``; beside it the same graph on one host (loopback
transport), measured in the same run. Per run: the plant's late fraction (a command that
had not come by the next sample) and its state-to-command latency (p50, p99), and Me over
the last two reference periods (Table 1, from the bag), and the CPU of all the graph's
processes together (fractions of a core, from the recorder's first bytes to the run's
end: the network profile's cost beside the loopback one's). A state crosses the link once and
its command once, so a command is late at 1000 Hz once the one-way delay passes about
0.5 ms: then the loop runs on the command of an earlier sample, and Me says what that
costs. Medians of ``repeats`` runs. Root only (the namespaces); ``netns.unavailable`` says
why not.
"""

from __future__ import annotations

import json
from pathlib import Path
import tempfile

from ftdob_ros.analysis.run_metrics import analyze
from ftdob_ros.bag.reader import read_run
from ftdob_ros.config import apply_overrides
from ftdob_ros.graph import environment
from ftdob_ros.graph.processes import NodeGraph
from ftdob_ros.tools import netns
from ftdob_ros.tools.figures import medians
from ftdob_ros.tools.figures import num
from ftdob_ros.tools.figures import pct

# the link's one-way delay and jitter [ms]: (delay, jitter)
DELAYS = ((0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (5.0, 0.0), (2.0, 1.0))
TIMINGS = ('freshest', 'same_stamp')
KEYS = ('late_fraction', 'latency_p50_ms', 'latency_p99_ms', 'me', 'cpu')
STATS = KEYS[:3]   # what the plant's statistics file gives


def delay_key(delay_ms: float, jitter_ms: float) -> str:
    """Return the figures' key of one link setting: '2 ms', '2 +- 1 ms'."""
    return f'{delay_ms:g} ms' if not jitter_ms else f'{delay_ms:g} +- {jitter_ms:g} ms'


def _one_run(base: dict, timing: str, rate_hz: float, duration_s: float, *, link=None) -> dict:
    """Run the graph for ``duration_s`` of plant time; return KEYS of the run."""
    with tempfile.TemporaryDirectory(prefix='ftdob_bench_network_') as tmp:
        stats_file = Path(tmp) / 'plant_stats.json'
        params = apply_overrides(base, lockstep=False, duration=duration_s,
                                 sets=[f'plant.rate_hz={rate_hz:.1f}',
                                       f'controller.estimate_timing={timing}'])
        params['plant']['stats_file'] = str(stats_file)
        domain = environment.private_domain_id()
        graph = link.graph(tmp, domain, params) if link is not None else \
            NodeGraph.autostarted(tmp, domain, params, poll_s=0.02)
        try:
            graph.start_all()
            graph.wait_recording(20_000, 60.0)
            meter = graph.cpu_meter()
            meter.begin()
            complete = graph.run_until_complete(duration_s + 60.0)
            cpu = meter.stop()
            if not complete:
                raise RuntimeError('the plant did not complete its run:\n'
                                   + '\n'.join(graph.log('plant')[-10:]))
            graph.run_for(0.5)   # (the recorder drains what is on its way)
        finally:
            codes, killed = graph.stop_all()
        if killed or set(codes.values()) - {0}:
            raise RuntimeError(f'a node did not stop cleanly: {codes}')
        stats = json.loads(stats_file.read_text())
        # Me as ftdob analyze gives it for the bag (Table 1, the last two periods)
        me = analyze(read_run(graph.bag)).get('max_abs_error')
    return dict({k: stats.get(k) for k in STATS}, me=me,
                cpu=sum(cpu.values()) if len(cpu) == len(graph.procs) else None)


def run(base: dict, *, repeats: int = 3, duration_s: float = 10.0, rate_hz: float = 1000.0,
        delays=DELAYS, timings=TIMINGS, say=print) -> dict:
    """
    Return the section's figures, medians of ``repeats`` runs of the graph of ``base``.

    {'one_host': {timing: KEYS}, 'link': {delay_key: {timing: KEYS}}, 'rate_hz',
    'duration_s', 'repeats', 'delays' ([delay_ms, jitter_ms] as run), 'timings', 'runs':
    every run's KEYS}. The runs of one repeat are interleaved, so that a drift of the host
    shows in all.
    """
    out = {'rate_hz': rate_hz, 'duration_s': duration_s, 'repeats': repeats,
           'delays': [list(d) for d in delays], 'timings': list(timings),
           'one_host': {}, 'link': {}, 'runs': {}}
    runs = {}
    with netns.Link(delay=True) as link:
        for i in range(repeats):
            for timing in timings:
                say(f'network: one host, {timing}, {duration_s:g} s at {rate_hz:g} Hz '
                    f'({i + 1}/{repeats}) ...')
                runs.setdefault(('one host', timing), []).append(
                    _one_run(base, timing, rate_hz, duration_s))
            for delay_ms, jitter_ms in delays:
                link.set_delay(delay_ms, jitter_ms)
                key = delay_key(delay_ms, jitter_ms)
                for timing in timings:
                    say(f'network: across the link, {key} each way, {timing} '
                        f'({i + 1}/{repeats}) ...')
                    runs.setdefault((key, timing), []).append(
                        _one_run(base, timing, rate_hz, duration_s, link=link))
    for (where, timing), rs in runs.items():
        into = out['one_host'] if where == 'one host' else out['link'].setdefault(where, {})
        into[timing] = medians(rs, KEYS)
        out['runs'][f'{where}, {timing}'] = rs
    return out


def report_lines(f: dict) -> list:
    """Return the section's lines of the bench report."""
    lines = [f'  across a link, {f["rate_hz"]:g} Hz realtime, {f["duration_s"]:g} s, median '
             f'of {f["repeats"]} (plant in one namespace, control nodes in the other):']
    rows = [('one host', f['one_host'])] + [(f'link {k}', v) for k, v in f['link'].items()]
    for where, by_timing in rows:
        for timing, r in by_timing.items():
            lines.append(f'    {where:<18} {timing:<10}: late {pct(r["late_fraction"])}, '
                         f'latency p50 {num(r["latency_p50_ms"], ".3f", " ms")}, p99 '
                         f'{num(r["latency_p99_ms"], ".3f", " ms")}, Me '
                         f'{num(r["me"], ".4f", " rad")}, cpu {num(r.get("cpu"), ".2f")} core')
    return lines


def figure(f: dict, path) -> Path:
    """Draw Me and the state-to-command latency against the one-way delay; return the file."""
    from ftdob_ros.analysis.figures import _save
    from ftdob_ros.analysis.figures import plt

    fig, (ax_me, ax_lat) = plt.subplots(1, 2, figsize=(10, 3.8))
    # the link's settings as run (the defaults for the figures of an older run): without
    # jitter on the line, with it as marks
    delays = [tuple(d) for d in f.get('delays', DELAYS)]
    for timing in f.get('timings', TIMINGS):
        pts = [(d, f['link'][delay_key(d, j)][timing]) for d, j in sorted(delays)
               if not j and timing in f['link'].get(delay_key(d, j), {})]
        if not pts:
            continue
        x = [p[0] for p in pts]
        line, = ax_me.plot(x, [p[1]['me'] for p in pts], 'o-', label=f'across the link, {timing}')
        color = line.get_color()
        ax_lat.plot(x, [p[1]['latency_p50_ms'] for p in pts], 'o-', color=color,
                    label=f'p50, {timing}')
        ax_lat.plot(x, [p[1]['latency_p99_ms'] for p in pts], 'v--', color=color,
                    label=f'p99, {timing}')
        one = f['one_host'].get(timing)
        if one:
            ax_me.axhline(one['me'], color=color, ls=':', label=f'one host, {timing}')
        for d, j in delays:
            r = f['link'].get(delay_key(d, j), {})
            if j and timing in r:
                ax_me.plot([d], [r[timing]['me']], 's', color=color, mfc='none',
                           label=f'{delay_key(d, j)}, {timing}')
    ax_lat.axhline(1e3 / f['rate_hz'], color='k', lw=0.8, ls=':',
                   label='one sample period: later is late')
    ax_me.set(xlabel='one-way delay of the link [ms]', ylabel='Me [rad]',
              title=f'tracking (dc_motor, {f["rate_hz"]:g} Hz realtime)')
    ax_lat.set(xlabel='one-way delay of the link [ms]', ylabel='latency [ms]',
               title='a state to its command, at the plant')
    ax_me.legend(fontsize=7)
    ax_lat.legend(fontsize=7)
    return _save(fig, path)
