"""
The host-floor figure of ``ftdob bench --graph`` counts late and missed periods as defined.

It is checked on a scripted clock (the real one is measured by the benchmark, never
asserted).
"""

import contextlib

import pytest

from ftdob_ros.core.metrics import percentile
from ftdob_ros.tools.bench_graph import compare
from ftdob_ros.tools.bench_graph import host_round_trips
from ftdob_ros.tools.bench_graph import host_wakeups
from ftdob_ros.tools.bench_graph import layout_figures
from ftdob_ros.tools.bench_graph import report
from ftdob_ros.tools.bench_graph import round_trip_layouts
from ftdob_ros.tools.bench_graph import TARGETS

PERIOD = 2_000_000  # 500 Hz


class ScriptedHost:
    """
    A monotonic clock [ns] that moves 1 us per reading, and a sleep exact but for stalls.

    ``stalls`` maps the number of a sleep (1-based; host_wakeups sleeps once per wake-up) to
    the extra delay [ns] the host adds to it.
    """

    def __init__(self, stalls=None):
        self.now = 0
        self.sleeps = 0
        self.stalls = dict(stalls or {})

    def clock(self):
        self.now += 1_000
        return self.now

    def sleep(self, seconds):
        self.sleeps += 1
        self.now += round(seconds * 1e9) + self.stalls.get(self.sleeps, 0)


def run(stalls=None, n_periods=1000):
    host = ScriptedHost(stalls)
    return host_wakeups(500.0, n_periods / 500.0, clock=host.clock, sleep=host.sleep)


def test_an_undisturbed_loop_is_on_time():
    r = run()
    assert r['late_fraction'] == 0.0 and r['late_wakeup_fraction'] == 0.0
    assert r['lag_max_ms'] < 0.01


def test_a_late_wakeup_and_a_stall_are_counted_as_defined():
    # (the sleep ends 0.1 ms before the due time, so a stall s makes a lag of s - 0.1 ms)
    # wake-up 100 comes 0.6 periods late: late, nothing missed; wake-up 500 comes 10.3
    # periods late: late, and the 10 due times passed in the stall are missed
    r = run({100: int(0.6 * PERIOD), 500: int(10.3 * PERIOD)})
    assert r['late_fraction'] == pytest.approx((1 + 1 + 10) / 1000)
    assert r['late_wakeup_fraction'] == pytest.approx(2 / (1000 - 10))
    assert r['lag_max_ms'] == pytest.approx(10.3 * PERIOD * 1e-6 - 0.1, abs=0.01)


def test_a_lag_under_half_a_period_is_on_time():
    r = run({100: int(0.5 * PERIOD)})   # a lag of 0.9 ms < 1 ms
    assert r['late_fraction'] == 0.0
    assert r['lag_max_ms'] == pytest.approx(0.5 * PERIOD * 1e-6 - 0.1, abs=0.01)


def test_report_shows_the_host_floor():
    figures = {'runs': {}, 'tracking': {},
               'host': {'500': {'late_fraction': 0.05, 'late_wakeup_fraction': 0.012,
                                'lag_p99_ms': 1.6, 'lag_max_ms': 31.7}}}
    text = report(figures)
    assert 'host floor  500 Hz' in text and '5.00 % of its periods' in text
    assert '1.20 % of its wake-ups late' in text


def test_round_trip_probe_measures_and_leaves_the_affinity_alone():
    import os
    mine = os.sched_getaffinity(0)
    for cores in round_trip_layouts().values():
        # a scripted clock, 3 us a call: the round trips it times are 3 us (the real times
        # are the bench's to report, never a test's to assert)
        calls = iter(range(10**6))

        def clock():
            return next(calls) * 3_000
        r = host_round_trips(cores, n=50, clock=clock)
        assert r == {'p50_us': 3.0, 'p99_us': 3.0}, r
        assert os.sched_getaffinity(0) == mine
    text = report({'runs': {}, 'tracking': {}, 'host': {},
                   'host_round_trip': {'two_cores': {'p50_us': 70.0, 'p99_us': 180.0}}})
    assert 'host round trip, two cores: one byte' in text and 'p50 70.0 us' in text


def test_report_of_some_sections_and_missing_figures():
    """--only loaded, a run without Table 1 (too short): no crash, 'n/a'."""
    figures = {'runs': {}, 'host': {}, 'tracking': {},
               'realtime_loaded': {'busy_processes': 2, '1000': {
                   'late_fraction': None, 'latency_p50_ms': 1.0, 'latency_p99_ms': 2.0,
                   'me': None}}}
    text = report(figures)
    assert 'layout' not in text and 'host floor' not in text and 'Me (last' not in text
    assert '2 busy processes: late n/a, Me n/a' in text


def _layout(late, cpu, steps, p99=0.4):
    return {'late_fraction': late, 'latency_p50_ms': 0.2, 'latency_p99_ms': p99,
            'cpu': {'total': cpu, 'per_node': {'plant': cpu}}, 'steps_per_s': steps}


def test_a_layout_is_judged_against_the_bare_loop_and_the_floor():
    targets = TARGETS['processes']
    vs = compare(_layout(0.012, 0.52, 1600.0), _layout(0.003, 0.40, 2000.0), 0.002, targets)
    assert vs['cpu_x_bare'] == pytest.approx(1.3) and vs['lockstep_x_bare'] == 0.8
    assert vs['late_over_floor'] == pytest.approx(0.010)
    assert vs['bare_late_over_floor'] == pytest.approx(0.001)
    assert vs['met'] == {'cpu_x_bare': True, 'late_over_floor': True, 'p99_ms': True,
                         'lockstep_x_bare': True}   # (each bound itself is met)
    vs = compare(_layout(0.03, 0.9, 1000.0, p99=1.5), _layout(0.003, 0.40, 2000.0), 0.002,
                 targets)
    assert not any(vs['met'].values())
    graph = _layout(None, None, 1000.0)   # a layout measured in lockstep only
    vs = compare(graph, {'steps_per_s': 4000.0}, None, TARGETS['single'])
    assert vs['met'] == {'lockstep_x_bare': False} and vs['cpu_x_bare'] is None
    figures = {'runs': {}, 'host': {}, 'tracking': {}, 'layouts': {
        'processes': dict(_layout(0.012, 0.52, 1600.0), bare=_layout(0.003, 0.40, 2000.0),
                          floor_late_fraction=0.002,
                          vs_bare=compare(_layout(0.012, 0.52, 1600.0),
                                          _layout(0.003, 0.40, 2000.0), 0.002, targets)),
        'single': {'steps_per_s': 1000.0, 'bare': {'steps_per_s': 4000.0},
                   'floor_late_fraction': None, 'vs_bare': vs}}}
    text = report(figures)
    assert 'cpu 1.30x (target <= 1.3x) (met)' in text
    assert 'late +1.00 points over the floor (target <= 1) (met)' in text
    assert 'lockstep: graph 1000 steps/s, bare 4000 steps/s: 0.25x (target >= 0.8x) ' \
           '(missed)' in text


def test_the_reference_traffic_is_reported_against_the_bare_loop_and_the_graph():
    graph, bare, bare_ref = (_layout(0.012, 0.52, 1600.0), _layout(0.003, 0.40, 2000.0),
                             _layout(0.004, 0.44, 1500.0))
    processes = layout_figures(graph, bare, bare_ref, 0.002, TARGETS['processes'])
    assert processes['vs_bare'] == compare(graph, bare, 0.002, TARGETS['processes'])
    assert processes['reference_traffic'] == {'cpu_x_bare': pytest.approx(1.1),
                                              'lockstep_x_bare': 0.75}
    single = layout_figures({'steps_per_s': 1000.0}, {'steps_per_s': 4000.0},
                            {'steps_per_s': 2500.0}, None, TARGETS['single'])
    assert single['vs_bare_reference'] == {'cpu_x_bare': None, 'lockstep_x_bare': 0.4}
    text = report({'runs': {}, 'host': {}, 'tracking': {},
                   'layouts': {'processes': processes, 'single': single}})
    assert 'realtime 1000 Hz, bare + reference: late 0.40 %, latency p50 0.200 ms, p99 ' \
           '0.400 ms, cpu total 0.44 core' in text
    assert 'lockstep, bare + reference: 1500 steps/s' in text
    assert 'the reference traffic alone (bare + reference against bare): cpu 1.10x, ' \
           'lockstep 0.75x' in text
    assert 'the graph against bare + reference: cpu 1.18x, lockstep 1.07x' in text
    # lockstep only: no CPU ratio
    assert 'the reference traffic alone (bare + reference against bare): lockstep 0.62x' \
        in text
    assert 'the graph against bare + reference: lockstep 0.40x' in text
    # the JSON of a run from before the reference traffic: the lines without it
    old = {k: v for k, v in processes.items()
           if k not in ('bare_reference', 'reference_traffic', 'vs_bare_reference')}
    text = report({'runs': {}, 'host': {}, 'tracking': {}, 'layouts': {'processes': old}})
    assert 'bare + reference' not in text and 'lockstep: graph 1600 steps/s' in text


def test_percentile_is_the_nearest_rank():
    values = list(range(101))
    assert [percentile(values, p) for p in (0, 50, 99, 100)] == [0, 50, 99, 100]
    assert percentile([7], 99) == 7
    with pytest.raises(ValueError):
        percentile([], 50)


def test_only_loaded_without_busy_processes_is_refused(capsys):
    from ftdob_ros.cli import main
    assert main(['bench', '--graph', '--only', 'loaded']) == 2
    assert '--only loaded needs --load N' in capsys.readouterr().err


@pytest.mark.parametrize('load', [0, 2])
def test_faults_run_beside_the_busy_processes_of_load(monkeypatch, load):
    """--only faults [--load N]: each kill run has N busy processes beside it, as reported."""
    from types import SimpleNamespace

    from ftdob_ros import topics
    from ftdob_ros.tools import bench_graph
    from ftdob_ros.tools import faults

    started, beside = [], []
    busy_processes = bench_graph.busy_processes

    def spy(n, seconds):
        started.extend(busy_processes(n, seconds))
        return started[-n:] if n else []

    def kill_run(**_options):
        # (the figures of a kill run, as bench_graph keeps them)
        beside.append(sum(h.poll() is None for h in started))
        out = {v: {topic: 0.0125 for topic in names} for v, names in faults.SURVIVORS.items()}
        return dict(out, longest_gap_s=0.0125, kills=[], bag=None)

    monkeypatch.setattr(bench_graph, 'busy_processes', spy)
    monkeypatch.setattr(faults, 'kill_run', kill_run)
    # (the run across a link, as if this were root: a link that makes no namespaces)
    monkeypatch.setattr(bench_graph.netns, 'unavailable', lambda: '')
    monkeypatch.setattr(bench_graph.netns, 'Link', contextlib.nullcontext)
    args = SimpleNamespace(repeats=1, duration=None, only=['faults'], params=None, load=load)
    figures = bench_graph.run(args, say=lambda line: None)
    assert beside == [load] * (len(bench_graph.FAULT_TRANSPORTS) + 1)
    assert all(h.poll() is not None for h in started)
    text = bench_graph.report(figures)
    under = f'{load} busy processes' if load else 'no load'
    assert f'SIGKILL, loopback, {under}: longest gap of the survivors 12.5 ms' in text
    assert f'SIGKILL, fastdds defaults, {under}: longest gap' in text
    assert f'SIGKILL, network across a link, {under}: longest gap' in text
    assert f'controller killed: {topics.JOINT_STATES} 12.5 ms' in text


def _network_figures():
    row = {'late_fraction': 0.004, 'latency_p50_ms': 0.35, 'latency_p99_ms': 0.7, 'me': 0.21,
           'cpu': 0.6}
    late = dict(row, late_fraction=1.0, latency_p50_ms=4.3, me=0.46)
    return {'rate_hz': 1000.0, 'duration_s': 10.0, 'repeats': 3, 'runs': {},
            'one_host': {'freshest': row, 'same_stamp': row},
            'link': {'0 ms': {'freshest': row, 'same_stamp': row},
                     '2 ms': {'freshest': late, 'same_stamp': late},
                     '2 +- 1 ms': {'freshest': late, 'same_stamp': dict(late, me=None)}}}


def test_the_network_section_reports_each_link_and_timing_and_draws_them(tmp_path):
    from ftdob_ros.tools import bench_graph

    text = report({'host': {}, 'network': _network_figures()})
    assert '    one host           freshest  : late 0.40 %, latency p50 0.350 ms' in text
    assert '    link 2 ms          same_stamp: late 100.00 %, latency p50 4.300 ms' in text
    assert '    link 2 +- 1 ms     same_stamp: late 100.00 %' in text and 'Me n/a' in text
    assert 'Me 0.2100 rad, cpu 0.60 core' in text
    # drawn from the link settings the run recorded, and (an older run) from the defaults
    for figures in (dict(_network_figures(), delays=[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]],
                         timings=['freshest', 'same_stamp']), _network_figures()):
        [png] = bench_graph.draw({'network': figures}, tmp_path)
        assert png == tmp_path / 'network.png' and png.read_bytes()[:4] == b'\x89PNG'
    skipped = {'host': {}, 'network': {'skipped': 'network namespaces need root'}}
    assert 'across a link: not measured (network namespaces need root)' in report(skipped)
    assert bench_graph.draw(skipped, tmp_path / 'none') == []
    faults_skipped = {'host': {}, 'faults': {'busy_processes': 0, bench_graph.FAULT_ACROSS:
                                             {'skipped': 'network namespaces need root'}}}
    assert 'SIGKILL, network across a link: not measured (network namespaces need root)' \
        in report(faults_skipped)
