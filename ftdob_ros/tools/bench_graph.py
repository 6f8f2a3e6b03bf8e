"""
``ftdob bench --graph``: the ROS graph's timing, medians of several runs (never asserted).

Every figure is measured beside a floor taken in the same run, since hosts of the same size
differ by 2x:

- host: the floor this machine sets, before any node runs: the fraction of periods in which
  a bare Python loop, alone, does not wake within half a period of its due time; and the
  round trip of one byte between two bare processes over pipes (each hop of the graph wakes
  a waiting process, as each half of this round trip does);
- layouts: for each process layout (``config.LAYOUTS``: every node its own process; the
  control nodes in one container; and, in lockstep, everything in one), the dc_motor graph
  at 1000 Hz beside the bare loop in the same layout (``tools.bare_loop``: plain rclpy
  nodes passing the loop's three messages per sample, no computation) and the host floor:
  the fraction of samples whose command had not arrived when the next sample was due
  (late), the latency from publishing a state to receiving its command at the plant (p50,
  p99), the CPU of each process (fractions of a core), the lockstep rate, and the ratios
  to the bare loop, against TARGETS. Beside them the bare loop with the graph's reference
  traffic (``bare_loop`` with ``reference``: in lockstep /clock and a reference per step,
  which the controller waits for; in realtime a reference at the graph's rate): what that
  traffic alone costs the bare loop, and the graph against a floor that passes it;
- tracking: Me of a realtime run against the lockstep one (10 s each);
- joints: CPU of one joint and of six joints in one graph at 1000 Hz, both with the
  timing settings of the one (estimate timing, reference rate);
- faults: the longest gap in the surviving nodes' streams when the observer, then the
  controller, is SIGKILLed 5 times each at 1000 Hz (tools.faults), with config/fastdds.xml
  and with Fast DDS's defaults, and (root only) with the network profile across a link
  between two network namespaces; beside the busy processes of ``--load N`` if given;
- network: the 1000 Hz loop split over two network namespaces (the plant's and the control
  nodes') whose link delays each frame 0 to 5 ms, each estimate timing, beside the same
  graph on one host (``tools.bench_network``; root only, else the report says why not);
- levers: the 1000 Hz loop with each pair of timing settings (LEVERS: the freshest estimate
  or the same stamp's, a 100 Hz or a 1000 Hz reference): late, latency and CPU per node,
  and Me (last two periods) of one 10 s run.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import subprocess
import sys
import time

from ftdob_ros import config
from ftdob_ros.config import apply_overrides
from ftdob_ros.core import params as P
from ftdob_ros.core.metrics import percentile
from ftdob_ros.core.metrics import TABLE1_CYCLES
from ftdob_ros.core.timebase import next_due
from ftdob_ros.core.timebase import woke_late
from ftdob_ros.graph.bringup import bringup
from ftdob_ros.tools import bench_network
from ftdob_ros.tools import faults
from ftdob_ros.tools import netns
from ftdob_ros.tools.figures import median
from ftdob_ros.tools.figures import medians
from ftdob_ros.tools.figures import num
from ftdob_ros.tools.figures import pct


def _run(params, say, **kw):
    result = bringup(params, say=say, quiet=True, timeout_s=300.0, **kw)
    if result['code'] != 0:
        raise RuntimeError('a benchmark run failed:\n' + '\n'.join(result['summary']))
    return result


def _me(result):
    return result['table1']['max_abs_error'] if result['table1'] else None


def host_wakeups(hz: float, duration_s: float = 5.0, *, clock=time.monotonic_ns,
                 sleep=time.sleep) -> dict:
    """
    Measure how late a bare loop due every 1/hz s on the monotonic clock wakes.

    The loop sleeps to 0.1 ms before the due time, then polls. Returns the fraction of the
    periods it did not wake within half a period of the due time (woke later, or missed the
    period in a stall), the fraction of its wake-ups that came later than that (stalls
    counted once, as the plant's ticks count), and the lag's p99 and maximum.

    Like a ROS timer, after a stall it goes on at the next due time still ahead (the
    periods passed in the stall count as missed). No ROS, no other work: the floor the host
    sets for any loop at that rate.
    """
    period = round(1e9 / hz)
    n = max(1, int(round(duration_s * hz)))
    t0 = clock()
    on_time = 0
    lags = []
    due, end = t0 + period, t0 + n * period
    while due <= end:
        while True:
            now = clock()
            if now >= due:
                break
            if due - now > 200_000:
                sleep((due - now - 100_000) * 1e-9)
        lag, due = next_due(due, now, period)  # (the periods passed in a stall: missed)
        lags.append(lag)
        on_time += not woke_late(lag, period)
    lags.sort()
    return {'late_fraction': 1.0 - on_time / n,
            'late_wakeup_fraction': 1.0 - on_time / len(lags),
            'lag_p99_ms': percentile(lags, 99) * 1e-6,
            'lag_max_ms': lags[-1] * 1e-6}


# the echo side of host_round_trips: answer each byte at once, stop at end of input
_ECHO = ('import os\n'
         'while True:\n'
         '    b = os.read(0, 1)\n'
         '    if not b:\n'
         '        break\n'
         '    os.write(1, b)\n')


def host_round_trips(cores, n: int = 2000, *, clock=time.perf_counter_ns) -> dict:
    """
    Measure the round trip of one byte to a bare echo process over a pipe and back.

    The byte is sent and read back ``n`` times in a row (after 100 not counted), this
    process on ``cores[0]`` and the echo on ``cores[1]``: returns the round trip's p50 and
    p99 [us]. No ROS and no other work: two process wake-ups, which each hop of the graph
    pays too (a lockstep step is three hops in a row: plant, observer, controller, plant).
    On one core a wake-up is a context switch; across cores the waiting core has to be
    woken.
    """
    mine = os.sched_getaffinity(0)
    echo = subprocess.Popen([sys.executable, '-c', _ECHO], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, bufsize=0)
    w, r = echo.stdin.fileno(), echo.stdout.fileno()
    trips = []
    try:
        os.sched_setaffinity(echo.pid, {cores[1]})
        os.sched_setaffinity(0, {cores[0]})
        for i in range(n + 100):
            t0 = clock()
            os.write(w, b'x')
            if os.read(r, 1) != b'x':
                raise RuntimeError('the echo process of the round-trip probe died')
            if i >= 100:
                trips.append(clock() - t0)
    finally:
        os.sched_setaffinity(0, mine)
        echo.stdin.close()       # end of input: the echo stops ...
        try:
            echo.wait(10.0)
        except subprocess.TimeoutExpired:
            echo.kill()          # ... or is stopped
            echo.wait()
        echo.stdout.close()
    trips.sort()
    return {'p50_us': percentile(trips, 50) * 1e-3, 'p99_us': percentile(trips, 99) * 1e-3}


def round_trip_layouts() -> dict:
    """{'one_core': (a, a), 'two_cores': (a, b)} on the cores this process may use."""
    cores = sorted(os.sched_getaffinity(0))
    out = {'one_core': (cores[0], cores[0])}
    if len(cores) > 1:
        out['two_cores'] = (cores[0], cores[1])
    return out


def busy_processes(n: int, seconds: float) -> list:
    """Start ``n`` processes that each keep a core busy for at most ``seconds`` (a load)."""
    code = (f'import time\nend = time.monotonic() + {float(seconds)}\n'
            'while time.monotonic() < end:\n    pass\n')
    return [subprocess.Popen([sys.executable, '-c', code]) for _ in range(n)]


@contextlib.contextmanager
def busy(n: int, seconds: float = 3600.0):
    """Run the block beside ``n`` busy processes (:func:`busy_processes`); n = 0: none."""
    hogs = busy_processes(n, seconds)
    try:
        yield
    finally:
        for h in hogs:
            h.kill()
            h.wait()


def _load_text(n: int) -> str:
    return f'{n} busy processes' if n else 'no load'


SECTIONS = ('host', 'layouts', 'loaded', 'tracking', 'joints', 'faults', 'levers', 'network')
# the layouts measured, and those measured in realtime too (the plant in the container of
# the control nodes is not how a robot runs: its driver is a process of its own)
LAYOUTS = tuple(config.LAYOUTS)
REALTIME_LAYOUTS = ('processes', 'control')
# the graph against the bare loop and the host floor, per layout: CPU at most cpu_x_bare
# times the bare loop's, late within late_over_floor of the floor's fraction, p99 latency
# under p99_ms, and a lockstep rate at least lockstep_x_bare times the bare loop's
TARGETS = {'processes': {'cpu_x_bare': 1.3, 'late_over_floor': 0.01, 'p99_ms': 1.0,
                         'lockstep_x_bare': 0.8},
           'control': {'cpu_x_bare': 1.3, 'late_over_floor': 0.005, 'p99_ms': 0.5,
                       'lockstep_x_bare': 0.8},
           'single': {'lockstep_x_bare': 0.8}}
# the timing settings that ``levers`` measures, each pair explicit; the last is the
# default (and config/dc_motor.yaml's)
_SAME, _FRESH = 'controller.estimate_timing=same_stamp', 'controller.estimate_timing=freshest'
_REF1K, _REF100 = 'reference.rate_hz=1000.0', 'reference.rate_hz=100.0'
LEVERS = {'same_stamp_reference_1000hz': (_SAME, _REF1K),
          'freshest_reference_1000hz': (_FRESH, _REF1K),
          'same_stamp_reference_100hz': (_SAME, _REF100),
          'freshest_reference_100hz': (_FRESH, _REF100)}
# the faults section's runs on this host, by transport, and across a link between two
# namespaces (the network profile)
FAULT_TRANSPORTS = ('loopback', 'fastdds_defaults')
FAULT_ACROSS = 'network_across_a_link'
STAT_KEYS = ('late_fraction', 'late_after_late_tick_fraction', 'latency_p50_ms',
             'latency_p99_ms')
BARE_KEYS = ('late_fraction', 'latency_p50_ms', 'latency_p99_ms')


def cpu_medians(results) -> dict:
    """
    Return the median CPU of each node over runs, and of their sum, as fractions of a core.

    {'per_node': {node: fraction}, 'total': the median of the runs' sums}.
    """
    cpus = [r.get('cpu') or {} for r in results]
    nodes = sorted({n for c in cpus for n in c})
    return {'per_node': {n: median([c.get(n) for c in cpus]) for n in nodes},
            'total': median([sum(c.values()) if c else None for c in cpus])}


def _ratio(a, b):
    return a / b if a is not None and b else None


def ratios(a: dict, b: dict) -> dict:
    """Return a's CPU and lockstep rate as multiples of b's (None where one is missing)."""
    return {'cpu_x_bare': _ratio((a.get('cpu') or {}).get('total'),
                                 (b.get('cpu') or {}).get('total')),
            'lockstep_x_bare': _ratio(a.get('steps_per_s'), b.get('steps_per_s'))}


def compare(graph: dict, bare: dict, floor, targets: dict) -> dict:
    """
    Return the graph's figures of one layout against the bare loop's and the host floor's.

    ``graph`` and ``bare``: late_fraction, latency_p99_ms, cpu {'total'}, steps_per_s
    (medians); ``floor``: the host's late fraction at the same rate. Returns the ratios
    (cpu_x_bare, lockstep_x_bare), the graph's late fraction over the floor's
    (late_over_floor, and the bare loop's beside it), and for each target whether it is met
    (None where a figure is missing).
    """
    late = graph.get('late_fraction')
    out = {**ratios(graph, bare),
           'late_over_floor': None if late is None or floor is None else late - floor,
           'bare_late_over_floor': None if bare.get('late_fraction') is None or floor is None
           else bare['late_fraction'] - floor,
           'p99_ms': graph.get('latency_p99_ms')}
    met = {}
    for key, bound in targets.items():
        value = out[key]
        met[key] = None if value is None else (value >= bound if key == 'lockstep_x_bare'
                                               else value <= bound)
    return dict(out, targets=dict(targets), met=met)


def layout_figures(graph: dict, bare: dict, bare_reference: dict, floor, targets: dict) -> dict:
    """
    Return one layout's figures: the graph's, and against the floors (the layouts section).

    ``vs_bare`` judges the graph against the bare loop and ``targets``; beside it what the
    reference traffic alone costs the bare loop (``reference_traffic``) and the graph
    against the floor that passes it (``vs_bare_reference``), as :func:`ratios`.
    """
    return dict(graph, bare=bare, bare_reference=bare_reference, floor_late_fraction=floor,
                vs_bare=compare(graph, bare, floor, targets),
                reference_traffic=ratios(bare_reference, bare),
                vs_bare_reference=ratios(graph, bare_reference))


def run(args, say=print) -> dict:
    """Return the graph figures of ``args.only`` (default: all sections) as a JSON-shaped dict."""
    from ftdob_ros.graph import environment
    from ftdob_ros.tools import bare_loop

    repeats = max(1, args.repeats)
    duration = args.duration or 5.0
    only = set(args.only or SECTIONS)
    base = config.load_params_files(args.params) if args.params \
        else config.scenario_node_params('dc_motor')
    if getattr(args, 'observer', None):
        base = apply_overrides(base, observer=args.observer[0])
    quiet = [].append

    def params(**overrides):
        return apply_overrides(base, **overrides)

    def realtime(hz, seconds, collect=False, node_params=None, sets=(), layout='processes'):
        # the plant at hz; the reference at the rate the params give it (dc_motor's: 100 Hz,
        # the controller advancing it to each state's stamp) unless ``sets`` say
        rates = [f'plant.rate_hz={hz:.1f}']
        return _run(apply_overrides(base if node_params is None else node_params,
                                    lockstep=False, duration=seconds,
                                    sets=rates + list(sets)), quiet,
                    collect=collect, layout=layout)

    out = {'tracking': {}, 'host': {}, 'runs': {}}
    if 'host' in only:
        say(f'host: a bare loop at 1000 and 500 Hz, {repeats} x {duration:g} s ...')
        for hz in (1000, 500):
            runs = [host_wakeups(hz, duration) for _ in range(repeats)]
            out['host'][str(hz)] = medians(runs, runs[0])
            out['runs'][f'host_{hz}'] = runs
        say(f'host: a two-process round trip, {repeats} x 2000 ...')
        out['host_round_trip'] = {}
        for layout, cores in round_trip_layouts().items():
            trips = [host_round_trips(cores) for _ in range(repeats)]
            out['host_round_trip'][layout] = medians(trips, trips[0])
            out['runs'][f'round_trip_{layout}'] = trips
    if 'layouts' in only:
        out['layouts'] = {}
        env = environment.graph_env(environment.private_domain_id())
        # the bare loop as the targets define it, and with the graph's reference traffic at
        # the graph's own reference rate
        bare_runs = {'bare': {}, 'bare_reference': {
            'reference': True, 'reference_hz': P.value('reference', base['reference'],
                                                       'rate_hz')}}
        for layout in LAYOUTS:
            in_realtime = layout in REALTIME_LAYOUTS
            say(f'layout {layout}: {"realtime at 1000 Hz and " if in_realtime else ""}'
                f'lockstep, the graph and the bare loop (without and with the reference '
                f'traffic), {repeats} x {duration:g} s ...')
            runs = {'graph': [], 'graph_lockstep': [], 'floor': []}
            runs.update({k: [] for b in bare_runs for k in (b, f'{b}_lockstep')})
            for _ in range(repeats):   # interleaved: a drift of the host shows in all
                if in_realtime:
                    runs['floor'].append(host_wakeups(1000, duration)['late_fraction'])
                    r = realtime(1000, duration, layout=layout)
                    runs['graph'].append(dict(r['stats'], cpu=r.get('cpu')))
                    for b, kw in bare_runs.items():
                        runs[b].append(bare_loop.run(layout, rate_hz=1000.0,
                                                     duration_s=duration, env=env, **kw))
                r = _run(params(lockstep=True, duration=duration), quiet, collect=False,
                         layout=layout)
                runs['graph_lockstep'].append(r['stats']['steps_per_s'])
                for b, kw in bare_runs.items():
                    runs[f'{b}_lockstep'].append(bare_loop.run(
                        layout, duration_s=duration, lockstep=True, env=env,
                        **kw)['steps_per_s'])
            graph = {'steps_per_s': median(runs['graph_lockstep'])}
            bares = {b: {'steps_per_s': median(runs[f'{b}_lockstep'])} for b in bare_runs}
            if in_realtime:
                graph.update(medians(runs['graph'], STAT_KEYS), cpu=cpu_medians(runs['graph']))
                for b, figures in bares.items():
                    figures.update(medians(runs[b], BARE_KEYS), cpu=cpu_medians(runs[b]))
            floor = median(runs['floor'])
            out['layouts'][layout] = layout_figures(graph, **bares, floor=floor,
                                                    targets=TARGETS[layout])
            out['runs'][f'layout_{layout}'] = runs
    if 'joints' in only:
        # one motor (the scenario) and six (six_motors) at 1 kHz, six with the one's timing
        # settings (estimate timing, reference rate): what the five extra joints cost a
        # node that computes them in one call, and nothing else
        out['joints'] = {}
        timing = [f'controller.estimate_timing='
                  f'{P.value("controller", base["controller"], "estimate_timing")}',
                  f'reference.rate_hz={P.value("reference", base["reference"], "rate_hz")}']
        for joints, node_params, sets in (('1', base, ()),
                                          ('6', config.scenario_node_params('six_motors'),
                                           timing)):
            say(f'realtime at 1000 Hz, {joints} joint(s), {repeats} x {duration:g} s ...')
            results = [realtime(1000, duration, node_params=node_params, sets=sets)
                       for _ in range(repeats)]
            out['joints'][joints] = dict(medians([r['stats'] for r in results], STAT_KEYS),
                                         cpu=cpu_medians(results))
        one, six = (out['joints'][k]['cpu']['total'] for k in ('1', '6'))
        out['joints']['cpu_ratio'] = six / one if one and six else None
    if 'loaded' in only and args.load > 0:
        say(f'realtime at 1000 Hz with {args.load} busy processes loading the cores ...')
        with busy(args.load):
            results = [realtime(1000, 10.0, collect=True) for _ in range(repeats)]
        stats = [r['stats'] for r in results]
        out['realtime_loaded'] = {'busy_processes': args.load, '1000': dict(
            medians(stats, STAT_KEYS), me=median([_me(r) for r in results]))}
        out['runs']['realtime_loaded'] = stats
    if 'tracking' in only:
        say('tracking: Me of realtime (1000 Hz) against lockstep, 10 s each ...')
        out['tracking']['lockstep'] = _me(_run(params(lockstep=True, duration=10.0), quiet,
                                               collect=True))
        out['tracking']['realtime'] = _me(realtime(1000, 10.0, collect=True))
    if 'levers' in only:
        # timing and CPU as the layouts section measures them (no monitor collecting);
        # Me from one more 10 s run whose series the monitor collects (last two periods)
        out['levers'] = {}
        for name, sets in LEVERS.items():
            say(f'lever {name}: realtime at 1000 Hz, {repeats} x {duration:g} s and one '
                f'10 s run for Me ...')
            results = [realtime(1000, duration, sets=sets) for _ in range(repeats)]
            stats = [r['stats'] for r in results]
            me = _me(realtime(1000, 10.0, collect=True, sets=sets))
            out['levers'][name] = dict(medians(stats, STAT_KEYS), cpu=cpu_medians(results),
                                       me=me)
            out['runs'][f'lever_{name}'] = [dict(s, cpu=r.get('cpu'))
                                            for s, r in zip(stats, results)]
    if 'faults' in only:
        # beside the busy processes of --load, if any (the figure on a loaded host)
        out['faults'] = {'busy_processes': args.load}
        with busy(args.load):
            def kill_run(key, **where):
                say(f'faults: SIGKILL observer, then controller, 5 times each at 1000 Hz '
                    f'({key.replace("_", " ")}, {_load_text(args.load)}) ...')
                r = faults.kill_run(rate_hz=1000.0, kills=5, say=quiet, **where)
                out['faults'][key] = {k: r[k] for k in (*faults.SURVIVORS, 'longest_gap_s')}

            for transport in FAULT_TRANSPORTS:
                kill_run(transport, transport=transport)
            reason = netns.unavailable()
            if reason:
                out['faults'][FAULT_ACROSS] = {'skipped': reason}
            else:
                with netns.Link() as link:
                    kill_run(FAULT_ACROSS, link=link)
    if 'network' in only:
        reason = netns.unavailable()
        out['network'] = {'skipped': reason} if reason else bench_network.run(
            base, repeats=repeats, duration_s=args.duration or 10.0, say=say)
    return out


def _cpu(cpu: dict) -> str:
    """Return 'total 0.85 core (plant 0.30, ...)' of :func:`cpu_medians`' figures."""
    nodes = ', '.join(f'{n} {num(v, ".2f")}' for n, v in cpu['per_node'].items())
    return f'total {num(cpu["total"], ".2f")} core ({nodes})'


def _met(vs: dict, key: str, text: str) -> str:
    if key not in vs['met']:
        return text
    met = vs['met'][key]
    return f'{text} ({"met" if met else "missed" if met is not None else "n/a"})'


def _layout_lines(layout: str, r: dict) -> list:
    """Return the lines of one layout: the graph, the bare loop, the ratios to the targets."""
    vs, bare, t = r['vs_bare'], r['bare'], r['vs_bare']['targets']
    ref = r.get('bare_reference')   # (missing in the JSON of older runs)
    lines = [f'  layout {layout} ({config.LAYOUTS[layout]}):']
    realtime = 'late_fraction' in r
    if realtime:
        for who, x in (('graph', r), ('bare ', bare), ('bare + reference', ref)):
            if x is None:
                continue
            lines.append(f'    realtime 1000 Hz, {who}: late {pct(x["late_fraction"])}, latency '
                         f'p50 {num(x["latency_p50_ms"], ".3f", " ms")}, p99 '
                         f'{num(x["latency_p99_ms"], ".3f", " ms")}, cpu {_cpu(x["cpu"])}')
        over = None if vs['late_over_floor'] is None else 100 * vs['late_over_floor']
        lines.append('    against the bare loop and the host floor ('
                     f'{pct(r["floor_late_fraction"])} late): ' + ', '.join([
                         _met(vs, 'cpu_x_bare', f'cpu {num(vs["cpu_x_bare"], ".2f", "x")} '
                                                f'(target <= {t["cpu_x_bare"]:g}x)'),
                         _met(vs, 'late_over_floor', f'late {num(over, "+.2f", " points")} '
                                                     f'over the floor (target <= '
                                                     f'{100 * t["late_over_floor"]:g})'),
                         _met(vs, 'p99_ms', f'p99 {num(vs["p99_ms"], ".3f", " ms")} (target '
                                            f'< {t["p99_ms"]:g} ms)')]))
    lines.append('    lockstep: ' + _met(vs, 'lockstep_x_bare', (
        f'graph {num(r["steps_per_s"], ".0f")} steps/s, bare '
        f'{num(bare["steps_per_s"], ".0f")} steps/s: '
        f'{num(vs["lockstep_x_bare"], ".2f", "x")} (target >= {t["lockstep_x_bare"]:g}x)')))
    if ref is None:
        return lines
    lines.append(f'    lockstep, bare + reference: {num(ref["steps_per_s"], ".0f")} steps/s')
    for label, x in (('the reference traffic alone (bare + reference against bare)',
                      r['reference_traffic']),
                     ('the graph against bare + reference', r['vs_bare_reference'])):
        lines.append(f'    {label}: ' + ', '.join(
            ([f'cpu {num(x["cpu_x_bare"], ".2f", "x")}'] if realtime else [])
            + [f'lockstep {num(x["lockstep_x_bare"], ".2f", "x")}']))
    return lines


def draw(f: dict, directory) -> list:
    """Draw the figures of the sections that have one into ``directory``; return the files."""
    net = f.get('network')
    if not net or 'skipped' in net:
        return []
    return [bench_network.figure(net, Path(directory) / 'network.png')]


def report(f: dict) -> str:
    """Human-readable figures (of the sections that were run)."""
    lines = ['ROS graph (dc_motor scenario):']
    for hz, r in f['host'].items():
        lines.append(f'  host floor {hz:>4} Hz    : a bare loop alone misses '
                     f'{100 * r["late_fraction"]:.2f} % of its periods, '
                     f'{100 * r["late_wakeup_fraction"]:.2f} % of its wake-ups late (lag p99 '
                     f'{r["lag_p99_ms"]:.3f} ms, max {r["lag_max_ms"]:.1f} ms)')
    for layout, r in f.get('host_round_trip', {}).items():
        lines.append(f'  host round trip, {layout.replace("_", " "):<9}: one byte to a bare '
                     f'process and back over pipes, p50 {r["p50_us"]:.1f} us, '
                     f'p99 {r["p99_us"]:.1f} us')
    for layout, r in f.get('layouts', {}).items():
        lines += _layout_lines(layout, r)
    if 'realtime_loaded' in f:
        r = f['realtime_loaded']['1000']
        n = f['realtime_loaded']['busy_processes']
        lines.append(f'  realtime 1000 Hz, {n} busy processes: late '
                     f'{pct(r["late_fraction"])}, Me {num(r["me"], ".4f", " rad")}')
    if f.get('joints'):
        j = f['joints']
        for k in ('1', '6'):
            lines.append(f'  {k} joint{"s" if k != "1" else " "} at 1000 Hz  : {_cpu(j[k]["cpu"])}'
                         f', late {pct(j[k]["late_fraction"])}')
        lines.append(f'  six joints cost {num(j["cpu_ratio"], ".2f")}x the CPU of one')
    for name, r in f.get('levers', {}).items():
        lines.append(f'  lever {name:<24}: late {pct(r["late_fraction"])}, p99 '
                     f'{num(r["latency_p99_ms"], ".3f", " ms")}, Me '
                     f'{num(r["me"], ".4f", " rad")}, cpu {_cpu(r["cpu"])}')
    fault_runs = f.get('faults', {})
    load = _load_text(fault_runs.get('busy_processes', 0))
    for key in [k for k in (*FAULT_TRANSPORTS, FAULT_ACROSS) if k in fault_runs]:
        r = fault_runs[key]
        if 'skipped' in r:
            lines.append(f'  SIGKILL, {key.replace("_", " ")}: not measured ({r["skipped"]})')
            continue
        gaps = '; '.join(f'{victim} killed: ' + ', '.join(
            f'{topic} {1e3 * gap:.1f} ms' for topic, gap in r[victim].items())
            for victim in faults.SURVIVORS)
        lines.append(f'  SIGKILL, {key.replace("_", " ")}, {load}: longest gap of the '
                     f'survivors {num(1e3 * r["longest_gap_s"], ".1f", " ms")} ({gaps})')
    net = f.get('network')
    if net and 'skipped' in net:
        lines.append(f'  across a link: not measured ({net["skipped"]})')
    elif net:
        lines += bench_network.report_lines(net)
    t = f.get('tracking')
    if t:
        lines.append(f'  Me (last {TABLE1_CYCLES} periods of 10 s): lockstep '
                     f'{num(t["lockstep"], ".4f", " rad")}, realtime '
                     f'{num(t["realtime"], ".4f", " rad")}')
    return '\n'.join(lines)
