"""
``ftdob bench --graph``: the ROS graph's timing, medians of several runs (never asserted).

- lockstep: steps per second of the dc_motor scenario through the four node processes,
  and the same nodes composed in one process;
- realtime at 1000 Hz and 500 Hz: the fraction of samples whose command had not arrived
  when the next sample was due (late), and the latency from publishing a state to
  receiving its command at the plant (p50, p99);
- tracking: Me of a realtime run against the lockstep one (10 s each);
- host: the floor this machine sets, before any node runs: the fraction of periods in which
  a bare Python loop, alone, does not wake within half a period of its due time.
"""

from __future__ import annotations

import math
import statistics
import time

from ftdob_ros.graph import config
from ftdob_ros.graph import launcher
from ftdob_ros.graph.bringup import apply_overrides
from ftdob_ros.graph.bringup import bringup


def _params(args, **overrides):
    params = config.load_params_file(args.params) if getattr(args, 'params', None) \
        else config.scenario_node_params('dc_motor')
    return apply_overrides(params, **overrides)


def _run(params, say, **kw):
    result = bringup(params, say=say, quiet=True, timeout_s=300.0, **kw)
    if result['code'] != 0:
        raise RuntimeError('a benchmark run failed:\n' + '\n'.join(result['summary']))
    return result


def _me(result):
    return result['table1']['max_abs_error'] if result['table1'] else None


def _median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def host_wakeups(hz: float, duration_s: float = 5.0, *, clock=time.monotonic_ns,
                 sleep=time.sleep) -> dict:
    """
    A bare loop due every 1/hz s on the monotonic clock (sleep to 0.1 ms before the due
    time, then poll): the fraction of the periods it did not wake within half a period of
    the due time (woke later, or missed the period in a stall), the fraction of its
    wake-ups that came later than that (stalls counted once, as the plant's ticks count),
    and the lag percentiles.

    Like a ROS timer, after a stall it goes on at the next due time still ahead (the
    periods passed in the stall count as missed). No ROS, no other work: the floor the host
    sets for any loop at that rate.
    """
    period = round(1e9 / hz)
    n = max(1, int(round(duration_s * hz)))
    t0 = clock()
    on_time = 0
    lags = []
    k = 1
    while k <= n:
        due = t0 + k * period
        while True:
            now = clock()
            if now >= due:
                break
            if due - now > 200_000:
                sleep((due - now - 100_000) * 1e-9)
        lag = now - due
        lags.append(lag)
        if lag <= period // 2:
            on_time += 1
        k = max(k + 1, (now - t0) // period + 1)  # the due times passed in a stall: missed
    lags.sort()
    return {'late_fraction': 1.0 - on_time / n,
            'late_wakeup_fraction': 1.0 - on_time / len(lags),
            'lag_p99_ms': lags[min(len(lags) - 1, math.ceil(0.99 * len(lags)) - 1)] * 1e-6,
            'lag_max_ms': lags[-1] * 1e-6}


def run(args, say=print) -> dict:
    """All graph figures; returns the JSON-shaped dict."""
    repeats = max(1, int(getattr(args, 'repeats', 3)))
    duration = getattr(args, 'duration', None) or 5.0
    quiet = [].append
    out = {'lockstep': {}, 'realtime': {}, 'tracking': {}, 'host': {}, 'runs': {}}
    say(f'host: a bare loop at 1000 and 500 Hz, {repeats} x {duration:g} s ...')
    for hz in (1000, 500):
        runs = [host_wakeups(hz, duration) for _ in range(repeats)]
        out['host'][str(hz)] = {key: _median([r[key] for r in runs]) for key in runs[0]}
        out['runs'][f'host_{hz}'] = runs
    say(f'lockstep, 4 processes, {repeats} x {duration:g} s ...')
    rates = [_run(_params(args, lockstep=True, duration=duration), quiet,
                  collect=False)['stats']['steps_per_s'] for _ in range(repeats)]
    out['lockstep']['steps_per_s'] = _median(rates)
    out['runs']['lockstep'] = rates
    say('lockstep, composed ...')
    rates = [_run(_params(args, lockstep=True, duration=duration), quiet, collect=False,
                  compose=True)['stats']['steps_per_s'] for _ in range(repeats)]
    out['lockstep']['composed_steps_per_s'] = _median(rates)
    out['runs']['composed'] = rates
    for hz in (1000, 500):
        say(f'realtime at {hz} Hz, {repeats} x {duration:g} s ...')
        stats = []
        for _ in range(repeats):
            p = _params(args, lockstep=False, duration=duration,
                        sets=[f'plant.rate_hz={float(hz)}'])
            stats.append(_run(p, quiet, collect=False)['stats'])
        out['realtime'][str(hz)] = {
            'late_fraction': _median([s['late_fraction'] for s in stats]),
            'latency_p50_ms': _median([s['latency_p50_ms'] for s in stats]),
            'latency_p99_ms': _median([s['latency_p99_ms'] for s in stats]),
        }
        out['runs'][f'realtime_{hz}'] = stats
    load = int(getattr(args, 'load', 0) or 0)
    if load:
        say(f'realtime at 1000 Hz with {load} busy processes loading the cores ...')
        hogs = launcher.busy_processes(load, 3600)
        try:
            stats, mes = [], []
            for _ in range(repeats):
                p = _params(args, lockstep=False, duration=10.0)
                result = _run(p, quiet, collect=True)
                stats.append(result['stats'])
                mes.append(_me(result))
        finally:
            for h in hogs:
                h.kill()
                h.wait()
        out['realtime_loaded'] = {'busy_processes': load, '1000': {
            'late_fraction': _median([s['late_fraction'] for s in stats]),
            'latency_p50_ms': _median([s['latency_p50_ms'] for s in stats]),
            'latency_p99_ms': _median([s['latency_p99_ms'] for s in stats]),
            'me': _median(mes)}}
        out['runs']['realtime_loaded'] = stats
    say('tracking: Me of realtime (1000 Hz) against lockstep, 10 s each ...')
    for mode, lockstep in (('lockstep', True), ('realtime', False)):
        result = _run(_params(args, lockstep=lockstep, duration=10.0), quiet, collect=True)
        out['tracking'][mode] = _me(result)
    return out


def report(f: dict) -> str:
    """Human-readable figures."""
    lk = f['lockstep']
    lines = ['ROS graph (dc_motor scenario):',
             f'  lockstep, 4 processes : {lk["steps_per_s"]:.0f} steps/s (median; runs '
             f'{", ".join(f"{v:.0f}" for v in f["runs"]["lockstep"])})',
             f'  lockstep, composed    : {lk["composed_steps_per_s"]:.0f} steps/s']
    for hz, r in f['realtime'].items():
        p50 = r['latency_p50_ms']
        p99 = r['latency_p99_ms']
        late = f'late {100 * r["late_fraction"]:.2f} %'
        lat = f', latency p50 {p50:.3f} ms, p99 {p99:.3f} ms' if p50 is not None else ''
        lines.append(f'  realtime {hz:>4} Hz      : {late}{lat}')
    for hz, r in f.get('host', {}).items():
        lines.append(f'  host floor {hz:>4} Hz    : a bare loop alone misses '
                     f'{100 * r["late_fraction"]:.2f} % of its periods, '
                     f'{100 * r["late_wakeup_fraction"]:.2f} % of its wake-ups late (lag p99 '
                     f'{r["lag_p99_ms"]:.3f} ms, max {r["lag_max_ms"]:.1f} ms)')
    if 'realtime_loaded' in f:
        r = f['realtime_loaded']['1000']
        n = f['realtime_loaded']['busy_processes']
        lines.append(f'  realtime 1000 Hz, {n} busy processes: '
                     f'late {100 * r["late_fraction"]:.2f} %, Me {r["me"]:.4f} rad')
    t = f['tracking']
    if t.get('lockstep') is not None and t.get('realtime') is not None:
        lines.append(f'  Me (last 2 periods of 10 s): lockstep {t["lockstep"]:.4f} rad, '
                     f'realtime {t["realtime"]:.4f} rad')
    return '\n'.join(lines)
