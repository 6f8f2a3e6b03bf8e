"""
Faults with real processes in realtime: nodes killed and restarted, a stalled lockstep.
"""


import math
import time

import numpy as np
import pytest

from ftdob_ros import topics
from ftdob_ros.bag.reader import header_stamp
from ftdob_ros.bag.reader import read_messages
from ftdob_ros.bag.reader import read_run
from ftdob_ros.core import params as P
from ftdob_ros.core.simulator import observe
from ftdob_ros.core.timebase import seconds
from ftdob_ros.core.timebase import to_ns
from ftdob_ros.nodes.common import read_joint
from ftdob_ros.nodes.common import StreamGuard
from graph_helpers import endless_params
from graph_helpers import Graph

pytestmark = pytest.mark.graph

RATE = 500.0  # realtime rate this 2-core machine sustains with five processes and pytest


def realtime_params(**sets):
    return endless_params(False, [f'plant.rate_hz={RATE}'] + [f'{k}={v}' for k, v in sets.items()])


def windows(run, t0_ns, t1_ns):
    return (run.t_ns >= t0_ns) & (run.t_ns < t1_ns)


BOUND = 60.0          # [rad] the tracking error of the loop without stalls stays below this
STALL_NS = 50_000_000  # a gap in a stream longer than this is a host stall
SETTLE_NS = 3_000_000_000  # a late-started observer agrees by then (test_observers: < 1e-8)


def stream_gaps(msgs, topic_names, t0_ns, t1_ns):
    """The gaps longer than STALL_NS in the stamps of ``topic_names`` within [t0, t1),
    merged across the topics (one stall of the host shows in several): [(start, end)]."""
    gaps = []
    for topic in topic_names:
        s = np.array(sorted({header_stamp(m) for m in msgs.get(topic, [])}), dtype=np.int64)
        s = s[(s >= t0_ns) & (s < t1_ns)]
        gaps += [(a, b) for a, b in zip(s[:-1], s[1:]) if b - a > STALL_NS]
    merged = []
    for a, b in sorted(gaps):
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
        else:
            merged.append([a, b])
    return merged


def stall_allowance(msgs, params, t0_ns, t1_ns):
    """
    The tracking error [rad] host stalls alone can explain in [t0 - 2 s, t1): while the
    plant, the controller or the reference stands, the reference runs on (at up to its top
    speed), and the loop wins the distance back over about a reference period. The gaps
    in /joint_states, /joint_commands or /reference (``stream_gaps``) count in full, with
    a margin of 1.5 for the catch-up under input saturation.
    """
    ref = params['reference']
    top_speed = 2.0 * math.pi * ref['frequency'] * ref['amplitude']
    gaps = stream_gaps(msgs, (topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.REFERENCE),
                       t0_ns - 2_000_000_000, t1_ns)
    return 1.5 * top_speed * sum(int(b - a) for a, b in gaps) * 1e-9


def core_estimates(msgs, observer_params, stamps):
    """
    d_hat [rad/s^2] of the core observer fed the recorded /joint_states with ``stamps``, in
    order, through the node's own steps (read_joint, its StreamGuard, observe): started fresh
    at the first, and again where the guard sees a restart of the source.
    """
    p = P.check_types('observer', observer_params)
    observer = P.build_observer(p)
    guard = StreamGuard(to_ns(p['reset_gap_s']))
    states = {header_stamp(m): m for m in msgs[topics.JOINT_STATES]}
    out, last = [], None
    for stamp in stamps:
        values, _kind, why = read_joint(states[stamp], p['joint_name'],
                                        ('position', 'velocity', 'effort'))
        assert values is not None, why
        verdict, why = guard.check(stamp, rx_ns=stamp)   # (received on time)
        assert verdict in ('new', 'reset'), (verdict, why)
        dt = None if last is None or verdict == 'reset' else seconds(stamp - last)
        out.append(observe(observer, values[:2], values[2], dt))
        last = stamp
    return np.array(out)


@pytest.fixture
def graph(tmp_path, domain_id):
    graphs = []

    def make(params, **kw):
        graphs.append(Graph(tmp_path, domain_id, params, **kw))
        return graphs[-1]

    yield make
    for g in graphs:
        g.stop_all()


def stop_cleanly(g):
    codes = g.stop_all()
    assert all(c == 0 for c in codes.values()), codes


def test_observer_killed_and_restarted(graph):
    g = graph(realtime_params())
    g.start_all()
    g.wait_recording()
    g.run_for(6.0)                       # the loop settles after the start transient

    def warnings():
        return [ln for ln in g.log('controller') if 'controlling with d_hat = 0' in ln]
    warned_before = len(warnings())      # (the start, before the first estimate, may warn)
    t_kill, t_back = g.outage('observer', 2.0, noticed=lambda: len(warnings()) > warned_before)
    # DDS discovery of the restarted observer can take seconds on a loaded host: the
    # recovery is measured from when the controller has its estimates again

    def backs():
        return sum('disturbance estimates are back' in ln for ln in g.log('controller'))
    seen = backs()  # (the start of the run may have said it already)
    assert g.run_for(30.0, check=lambda: backs() > seen)
    t_found = time.time_ns()
    warned = len(warnings()) - warned_before   # (those of the outage only)
    g.run_for(8.0)
    stop_cleanly(g)
    run = read_run(g.bag)
    msgs = read_messages(g.bag)
    e, u = np.abs(run.e), run.u
    assert np.isfinite(e).all() and np.isfinite(u).all()
    # one reference period (2 s) per window: a statistic over a full period does not depend
    # on where in the sine the window starts
    outage = windows(run, t_kill + 200_000_000, t_back)
    after = windows(run, t_found + 3_000_000_000, t_found + 5_000_000_000)
    # the controller kept controlling without the observer: commands all through the outage
    commands = {header_stamp(m) for m in msgs['/joint_commands']}
    out_stamps = run.t_ns[outage]
    assert outage.sum() > 0.5 * RATE
    assert np.mean([s in commands for s in out_stamps]) > 0.8
    assert np.max(np.abs(np.diff(u[outage]))) > 0.0
    # said so, throttled: about one warning per 2 s while the estimates were missing
    assert 0 < warned <= 2 + (t_found - t_kill) / 2e9, (warned, t_found - t_kill)
    # bounded throughout, but for what the host's stalls explain (a stall of a node is not
    # the controller's doing; 0.5 s at the reference's top speed is 157 rad)
    for name, w, t0, t1 in (('outage', outage, t_kill + 200_000_000, t_back),
                            ('after', after, t_found + 3_000_000_000, t_found + 5_000_000_000)):
        allowed = BOUND + stall_allowance(msgs, g.params, t0, t1)
        assert e[w].max() < allowed, (name, e[w].max(), allowed)
    # the observer is the paper's observer on the states it received, before the kill and
    # after the restart: each process's estimates are those of the core observer fed the same
    # recorded states. The replay starts fresh at the process's first estimate in the bag,
    # which need not be its first: the recorder may match a restarted publisher late and then
    # gets only the last DATA_DEPTH samples (in one CI run, 2.8 s late, which lost a restarted
    # observer's first 250 estimates). The difference of the start dies out (under 1e-8
    # rad/s^2 after 3 s, test_observers::test_a_late_start_is_forgotten): compared from
    # SETTLE_NS on
    d_hat_of = {header_stamp(m): m.accel.angular.z for m in msgs[topics.DISTURBANCE_ESTIMATE]}
    answered = np.array(sorted(d_hat_of), dtype=np.int64)
    for name, mine in (('first', answered < t_kill), ('restarted', answered > t_back)):
        stamps = answered[mine]
        replay = core_estimates(msgs, g.params['observer'], stamps.tolist())
        settled = stamps >= stamps[0] + SETTLE_NS
        assert settled.sum() > 0.5 * RATE, (name, settled.sum())
        got = np.array([d_hat_of[s] for s in stamps[settled].tolist()])
        diff = np.abs(got - replay[settled])
        assert diff.max() < 1e-6, (name, diff.max(), int(np.argmax(diff)), settled.sum())
    # ... and after the restart it estimates about as well as an observer that missed no
    # sample since. Judged against that observer on the same run, not against the window
    # before the kill: the estimate error follows the run's motion, which the host's stalls
    # change (a CI run's window before the kill had a median error of 23 rad/s^2, against the
    # 57-62 of local runs and the 62 of ftdob sim; the run after the restart had 61)
    states = np.array(sorted({header_stamp(m) for m in msgs[topics.JOINT_STATES]}))
    restarted_from = answered[answered > t_back][0]   # its first estimate in the bag
    every = states[states >= restarted_from].tolist()
    ideal = dict(zip(every, core_estimates(msgs, g.params['observer'], every)))
    assert np.isfinite(run.d_hat[after]).all()
    est = np.median(np.abs(run.d_hat - run.d)[after])
    est_ideal = np.median(np.abs(np.array([ideal[s] for s in run.t_ns[after].tolist()])
                                 - run.d[after]))
    assert est < 1.5 * est_ideal + 5.0, (est, est_ideal)


def test_controller_killed_watchdog_zeroes_input_then_restart(graph):
    g = graph(realtime_params(**{'plant.command_timeout_s': 0.05}))
    g.start_all()
    g.wait_recording()
    g.run_for(2.0)

    def count(text):
        return sum(text in ln for ln in g.log('plant'))
    # (a host stall before the kill may have tripped the watchdog)
    zeroed, seen = count('input set to zero (watchdog)'), count('watchdog released')
    t_kill, t_back = g.outage('controller', 1.5,
                              noticed=lambda: count('input set to zero (watchdog)') > zeroed)
    # DDS discovery of the restarted controller can take seconds on a loaded host: the
    # recovery is measured from when the plant has its commands again
    assert g.run_for(30.0, check=lambda: count('watchdog released') > seen), g.log('plant')[-5:]
    t_found = time.time_ns()
    g.run_for(4.0)
    stop_cleanly(g)
    # JointState.effort of sample k is the input the plant applied over the interval before
    msgs = read_messages(g.bag)
    eff = {header_stamp(m): m.effort[0] for m in msgs['/joint_states']}
    stamps = np.array(sorted(eff))
    applied = np.array([eff[s] for s in stamps])
    dead = (stamps > t_kill + 150_000_000) & (stamps < t_back)  # 50 ms timeout + slack
    assert dead.sum() > 100 and (applied[dead] == 0.0).all()
    # controlled again: from the release on, the plant applies the restarted controller's
    # commands: the input it applied over each sample is a command (saturated) the controller
    # sent for a state of the last 0.5 s (the plant applies the newest command it received,
    # which answers an older state when delivery lags). Not "a non-zero input": a controller
    # that has no reference yet holds the position, and the law holding a motor at rest gives
    # u = 0.0 exactly for d_hat = 0 (a CI run's restarted controller sent 0.8 s of exact
    # zeros, then 1.3 s under 0.02 V, before it tracked again). Left out: the stalls of the
    # controller longer than the timeout, which trip the watchdog rightly (CI saw 117 + 225
    # ms, 1.5 s after it first answered), and the time before its first command in the bag
    # (the recorder may match it late and keep only the last DATA_DEPTH samples)
    plant = P.build_plant(g.params['plant'])[0]
    timeout_ns = to_ns(g.params['plant']['command_timeout_s'])
    commands = sorted((header_stamp(m), plant.saturate(m.effort[0]))
                      for m in msgs[topics.JOINT_COMMANDS] if header_stamp(m) > t_back)
    c_stamps = np.array([c[0] for c in commands], dtype=np.int64)
    c_u = np.array([c[1] for c in commands])
    t1 = t_found + 3_000_000_000
    alive_again = (stamps > max(t_found, c_stamps[0] + timeout_ns)) & (stamps < t1)
    for a, b in stream_gaps(msgs, (topics.JOINT_COMMANDS,), t_found, t1):
        alive_again &= ~((stamps > a) & (stamps <= b + timeout_ns))
    assert alive_again.sum() > 0.5 * RATE * 1.0, alive_again.sum()
    # the commands for the states of the last 0.5 s before each sample: c_u[lo:hi]
    lo = np.searchsorted(c_stamps, stamps - 500_000_000)
    hi = np.searchsorted(c_stamps, stamps)
    driven = [applied[k] in c_u[lo[k]:hi[k]] for k in np.flatnonzero(alive_again)]
    assert np.mean(driven) > 0.9, (np.mean(driven), len(driven))


def test_plant_restart_resets_observer_and_controller(graph):
    g = graph(realtime_params())
    g.start_all()
    g.wait_recording()

    def resets():
        return (sum('observer restarted' in ln for ln in g.log('observer')),
                sum('dropping buffered inputs' in ln for ln in g.log('controller')))
    before = resets()   # (a host stall longer than reset_gap_s resets them too)
    g.outage('plant', 1.5)               # longer than reset_gap_s = 0.5
    # DDS discovery of the restarted plant can take seconds on a loaded host
    assert g.run_for(30.0, check=lambda: all(a > b for a, b in zip(resets(), before))), \
        (g.log('observer')[-5:], g.log('controller')[-5:])
    g.run_for(2.0)
    stop_cleanly(g)
    run = read_run(g.bag)
    assert np.isfinite(run.d_hat).all() and np.isfinite(run.u).all()


def test_lockstep_holds_when_a_node_stops_answering(graph):
    g = graph(endless_params(True, ['plant.lockstep_timeout_s=0.5']))
    g.start_all()
    g.wait_recording()       # the run is going before the kill

    def holds():
        return [ln for ln in g.log('plant') if 'no command for sample' in ln]
    seen = len(holds())      # (a slow start holds at sample 0; a lost sample holds too)
    g.kill('controller')
    assert g.run_for(30.0, check=lambda: len(holds()) > seen), g.log('plant')[-5:]
    k_held = int(holds()[seen].split('no command for sample ')[1].split()[0])
    g.start('controller')
    g.wait_recording()       # the run goes on with the new controller
    stop_cleanly(g)
    stamps = sorted({header_stamp(m) for m in read_messages(g.bag)['/joint_states']})
    # every sample is there once: nothing was skipped while the plant held ...
    assert stamps == list(range(0, stamps[-1] + 1, 1_000_000))
    # ... and the restarted controller took the run on past the sample it held at
    assert k_held > 100 and len(stamps) > k_held + 100, (k_held, len(stamps))
