"""
Read a recorded run (a rosbag2 bag) into an aligned :class:`RunSeries`.

The timeline is the header stamps of ``/joint_states``; the other topics are matched to it
by header stamp, which every node of the graph copies from the state it answers. A bag
left by a killed recorder (no ``metadata.yaml``, a truncated mcap or a db3 with a hot
journal) is recovered: whatever reached the storage file is read and the run is marked
``meta['recovered']``.
"""

from __future__ import annotations

import functools
import json
import shutil
import sqlite3
import struct
import tempfile
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.highlevel import AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores
from ruamel.yaml import YAML
from ruamel.yaml import YAMLError

from ftdob_ros import topics
from ftdob_ros.core import params as P
from ftdob_ros.core.metrics import estimate_period
from ftdob_ros.core.references import at_stamps
from ftdob_ros.core.series import hold_at
from ftdob_ros.core.series import RunSeries
from ftdob_ros.core.timebase import NS_PER_S
from ftdob_ros.core.timebase import header_ns as header_stamp  # the public name here

DEFAULT_JOINT = P.defaults('observer')['joint_name']
DATA_TOPICS = (topics.JOINT_STATES, topics.JOINT_COMMANDS, topics.REFERENCE,
               topics.DISTURBANCE_ESTIMATE, topics.TRUE_DISTURBANCE)
SUFFIXES = {'.mcap': 'mcap', '.db3': 'sqlite3'}
MCAP_MAGIC = b'\x89MCAP0\r\n'


class BagError(Exception):
    """A bag cannot be written or read, or lacks what a run needs (message says why)."""


@functools.lru_cache(maxsize=1)
def jazzy_typestore():
    """The ROS 2 Jazzy typestore (built once)."""
    return get_typestore(Stores.ROS2_JAZZY)


# -- public entry point ---------------------------------------------------------------------

def read_run(path, *, joint_name: str | None = None) -> RunSeries:
    """
    Read one recorded run.

    Parameters
    ----------
    path : str or Path
        A rosbag2 bag directory, or its ``.mcap`` / ``.db3`` storage file.
    joint_name : str, optional
        The joint to take from ``/joint_states``. Default: the run configuration's
        ``joint_name``, else ``'motor_joint'``; a message with a single joint gives that
        joint unless ``joint_name`` is given.

    Returns
    -------
    RunSeries
        One entry per distinct ``/joint_states`` header stamp (sorted; a repeated stamp
        keeps the last message). ``meta`` holds the custom data (``observer_type``,
        ``run_config``, ``parameters``, ...), ``reference_period_s``, ``topic_counts``,
        ``storage``, ``recovered`` and ``missing`` (notes on what the bag lacked).

    Raises
    ------
    BagError
        If the path is not a readable bag, nothing could be recovered from it, it has no
        ``/joint_states`` or the joint is not in it.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path} does not exist')
    raw = _load(path)
    return _build_series(path, raw, joint_name)


# -- loading (indexed or recovered) ------------------------------------------------------

def read_messages(path) -> dict:
    """
    The decoded messages of the data topics of a bag (recovered if it was killed), in
    recording order: {topic: [message, ...]}.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path} does not exist')
    return dict(_load(path).messages)


class _Loaded:
    """What a storage gave: decoded data-topic messages and the bag's bookkeeping."""

    def __init__(self, storage: str):
        self.storage = storage
        self.msgtypes: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.messages: dict[str, list] = {}
        self.custom: dict[str, str] = {}
        self.recovered = False
        self.notes: list[str] = []


def _load(path: Path) -> _Loaded:
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix in SUFFIXES and p.is_file())
        meta_yaml = path / 'metadata.yaml'
        sidecar = path / topics.SIDECAR
        if meta_yaml.exists():
            try:
                loaded = _read_indexed(path, SUFFIXES.get(files[0].suffix, '?') if files
                                       else '?')
            except BagError as err:
                if not files:
                    raise
                loaded = _recover(files, f'the bag could not be read as a complete bag '
                                  f'({err})')
        elif files:
            loaded = _recover(files, 'the recording was not closed (no metadata.yaml: the '
                              'recorder was probably killed)')
        else:
            raise BagError(f'{path} is not a rosbag2 bag (no metadata.yaml and no .mcap or '
                           '.db3 file in it)')
        # the sidecar has what was known when recording started; metadata.yaml, written at
        # close, has the final values
        loaded.custom = _sidecar_custom(sidecar)
        if meta_yaml.exists():
            loaded.custom.update(_yaml_custom(meta_yaml))
        return loaded
    if path.suffix not in SUFFIXES:
        raise BagError(f'{path} is not a bag (expected a rosbag2 directory, a .mcap or a '
                       '.db3 file)')
    journal = path.with_name(path.name + '-journal')
    loaded = None
    if path.suffix == '.mcap' or not journal.exists() and _db3_closed(path):
        try:
            loaded = _read_indexed(path, SUFFIXES[path.suffix])
        except BagError as err:
            reason = f'{path.name} could not be read as a complete bag ({err})'
    else:
        reason = f'{path.name} was not closed (the recorder was probably killed)'
    if loaded is None:
        loaded = _recover([path], reason)
    custom = _sidecar_custom(path.parent / topics.SIDECAR)
    meta_yaml = path.parent / 'metadata.yaml'
    if meta_yaml.exists():
        custom.update(_yaml_custom(meta_yaml, path.name))
    loaded.custom = custom
    return loaded


def _db3_closed(path: Path) -> bool:
    """True if a db3 was closed by its writer (rosbag2 writes the metadata row at close)."""
    try:
        db = sqlite3.connect(f'file:{path}?immutable=1', uri=True)
        try:
            tables = {r[0] for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
            if 'metadata' not in tables:
                return True  # an older layout: nothing to tell a killed writer by
            return db.execute('SELECT count(*) FROM metadata').fetchone()[0] > 0
        finally:
            db.close()
    except sqlite3.Error:
        return True  # let the reader give its own error


def _read_indexed(target: Path, storage: str) -> _Loaded:
    """Read a complete bag (directory or storage file) with AnyReader."""
    loaded = _Loaded(storage)
    try:
        with AnyReader([target], default_typestore=jazzy_typestore()) as reader:
            for conn in reader.connections:
                loaded.counts[conn.topic] = loaded.counts.get(conn.topic, 0) + conn.msgcount
                loaded.msgtypes.setdefault(conn.topic, conn.msgtype)
            wanted = [c for c in reader.connections
                      if c.topic in DATA_TOPICS and c.msgtype == topics.MSG_TYPES[c.topic]]
            loaded.messages = {c.topic: [] for c in wanted}
            if wanted:
                for conn, _t, data in reader.messages(connections=wanted):
                    loaded.messages[conn.topic].append(reader.deserialize(data, conn.msgtype))
    except (AnyReaderError, ReaderError, SerdeError, OSError, KeyError, ValueError,
            struct.error) as err:
        text = str(err) or type(err).__name__
        raise BagError(f'{target}: {text}') from err
    return loaded


def _recover(files: list[Path], reason: str) -> _Loaded:
    """Recover the messages that reached the storage files of a killed recording."""
    loaded = _Loaded(SUFFIXES[files[0].suffix])
    loaded.recovered = True
    raw_msgs = []
    for f in files:
        conns, msgs = recover_mcap(f) if f.suffix == '.mcap' else recover_sqlite3(f)
        for topic, msgtype in conns.values():
            loaded.msgtypes.setdefault(topic, msgtype)
        raw_msgs.extend(msgs)
    if not raw_msgs:
        names = ', '.join(f.name for f in files)
        raise BagError(f'{reason}, and no message could be recovered from {names}')
    raw_msgs.sort(key=lambda m: m[1])  # log time; sort is stable
    store = jazzy_typestore()
    loaded.messages = {t: [] for t in DATA_TOPICS
                       if loaded.msgtypes.get(t) == topics.MSG_TYPES[t]}
    dropped = 0
    for topic, _t, data in raw_msgs:
        loaded.counts[topic] = loaded.counts.get(topic, 0) + 1
        if topic in loaded.messages:
            try:
                loaded.messages[topic].append(store.deserialize_cdr(data, topics.MSG_TYPES[topic]))
            except (SerdeError, struct.error, IndexError, ValueError, UnicodeDecodeError):
                dropped += 1
    note = (f'{reason}: recovered {len(raw_msgs)} messages from '
            f'{", ".join(f.name for f in files)}; the last moments of the run may be missing')
    if dropped:
        note += f' ({dropped} undecodable messages dropped)'
    loaded.notes.append(note)
    return loaded


def _mcap_str(buf, off: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', buf, off)
    return bytes(buf[off + 4:off + 4 + n]).decode(), off + 4 + n


def _decompress(data: bytes, compression: str) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        try:
            from compression import zstd  # python >= 3.14
        except ImportError:
            from backports import zstd
        return zstd.decompress(data)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unknown chunk compression {compression!r}')


def recover_mcap(path) -> tuple[dict, list]:
    """
    Parse the records of an MCAP file in order until its end or the first truncated record.

    Returns
    -------
    connections : dict
        Channel id -> (topic, message type).
    messages : list of (topic, log_time_ns, bytes)

    Raises
    ------
    BagError
        If the file is not MCAP (it may be empty: nothing was flushed yet).
    """
    path = Path(path)
    try:
        data = memoryview(path.read_bytes())
    except OSError as err:
        raise BagError(f'cannot read {path}: {err}') from err
    if len(data) == 0:
        raise BagError(f'{path} is empty (the recorder stopped before anything was written)')
    if bytes(data[:8]) != MCAP_MAGIC:
        raise BagError(f'{path} is not an MCAP file')
    schemas: dict[int, str] = {}
    conns: dict[int, tuple[str, str]] = {}
    msgs: list[tuple[str, int, bytes]] = []

    def parse(buf, pos: int, end: int, top: bool) -> None:
        while pos + 9 <= end:
            op = buf[pos]
            (length,) = struct.unpack_from('<Q', buf, pos + 1)
            body = pos + 9
            if body + length > end:
                break                                      # truncated by the kill
            if op == 0x03:                                 # Schema
                (sid,) = struct.unpack_from('<H', buf, body)
                schemas[sid], _ = _mcap_str(buf, body + 2)
            elif op == 0x04:                               # Channel
                cid, sid = struct.unpack_from('<HH', buf, body)
                topic, _ = _mcap_str(buf, body + 4)
                conns[cid] = (topic, schemas.get(sid, ''))
            elif op == 0x05:                               # Message
                cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', buf, body)
                if cid in conns:
                    msgs.append((conns[cid][0], log_time, bytes(buf[body + 22:body + length])))
            elif op == 0x06 and top:                       # Chunk (written whole)
                comp, o = _mcap_str(buf, body + 28)
                (csize,) = struct.unpack_from('<Q', buf, o)
                try:
                    inner = _decompress(bytes(buf[o + 8:o + 8 + csize]), comp)
                except Exception:  # noqa: BLE001  a damaged chunk ends the recovery
                    break
                parse(memoryview(inner), 0, len(inner), False)
            elif op == 0x02:                               # Footer: the file is complete
                break
            pos = body + length

    try:
        parse(data, 8, len(data), True)
    except (struct.error, UnicodeDecodeError):
        pass  # a damaged record: keep what was parsed before it
    return conns, msgs


def recover_sqlite3(path) -> tuple[dict, list]:
    """
    Read the committed messages of a db3 left by a killed writer.

    A temporary copy (with its ``-journal``) is opened, so SQLite rolls back the
    interrupted transaction and the original stays untouched.

    Returns
    -------
    connections : dict
        Topic id -> (topic, message type).
    messages : list of (topic, timestamp_ns, bytes)
    """
    path = Path(path)
    with tempfile.TemporaryDirectory() as tmp:
        dst = Path(tmp) / path.name
        try:
            shutil.copy2(path, dst)
            journal = path.with_name(path.name + '-journal')
            if journal.exists():
                shutil.copy2(journal, dst.with_name(dst.name + '-journal'))
        except OSError as err:
            raise BagError(f'cannot read {path}: {err}') from err
        if dst.stat().st_size == 0:
            raise BagError(f'{path} is empty (the recorder stopped before anything was '
                           'written)')
        try:
            db = sqlite3.connect(dst)
        except sqlite3.Error as err:
            raise BagError(f'{path} is not a SQLite database: {err}') from err
        try:
            tables = {r[0] for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
            if not {'topics', 'messages'} <= tables:
                raise BagError(f'{path} is not a rosbag2 database (no topics/messages tables)')
            conns = {cid: (name, typ) for cid, name, typ in db.execute(
                'SELECT id, name, type FROM topics ORDER BY id')}
            msgs = [(conns[cid][0], ts, bytes(blob)) for cid, ts, blob in db.execute(
                'SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id')
                if cid in conns]
        except sqlite3.DatabaseError as err:
            raise BagError(f'{path} is not a readable rosbag2 database: {err}') from err
        finally:
            db.close()
    return conns, msgs


def _yaml_custom(meta_yaml: Path, storage_name: str | None = None) -> dict:
    """custom_data of a metadata.yaml ({} if unreadable or, given a name, not its bag)."""
    try:
        info = YAML(typ='safe').load(meta_yaml.read_text())['rosbag2_bagfile_information']
        if storage_name is not None:
            names = [Path(p).name for p in info.get('relative_file_paths', [])]
            if storage_name not in names:
                return {}
        return {str(k): str(v) for k, v in (info.get('custom_data') or {}).items()}
    except (OSError, YAMLError, KeyError, TypeError, AttributeError):
        return {}


def _sidecar_custom(sidecar: Path) -> dict:
    """Custom data of the recorder's sidecar JSON ({} if absent or unreadable)."""
    try:
        custom = json.loads(sidecar.read_text()).get('custom') or {}
        return {str(k): str(v) for k, v in custom.items()}
    except (OSError, ValueError, AttributeError):
        return {}


# -- building the series ---------------------------------------------------------------


def _by_stamp(msgs, value):
    """
    Sorted unique stamps and value(msg) of the last message with each stamp.

    Messages for which ``value`` returns None are skipped.
    """
    last = {}
    for msg in msgs:
        v = value(msg)
        if v is not None:
            last[header_stamp(msg)] = v
    stamps = np.array(sorted(last), dtype=np.int64)
    return stamps, [last[s] for s in stamps.tolist()]


def _parse_custom(custom: dict, notes: list) -> dict:
    meta = {'custom': dict(custom)}
    if topics.META_OBSERVER_TYPE in custom:
        meta['observer_type'] = custom[topics.META_OBSERVER_TYPE]
    for key, name in ((topics.META_RUN_CONFIG, 'run_config'),
                      (topics.META_PARAMETERS, 'parameters'),
                      (topics.META_OBSERVER_CHANGES, 'observer_changes')):
        if key in custom:
            try:
                meta[name] = json.loads(custom[key])
            except ValueError:
                notes.append(f'custom data {key} is not valid JSON; ignored')
    run_config = meta.get('run_config')
    if isinstance(run_config, dict):
        for key in ('scenario', 'lockstep'):
            if key in run_config:
                meta[key] = run_config[key]
    return meta


def _config_joint_name(meta: dict) -> str | None:
    """joint_name from the run configuration's parameters (flat or {node: params})."""
    for source in (meta.get('run_config'), meta):
        params = source.get('parameters') if isinstance(source, dict) else None
        if not isinstance(params, dict):
            continue
        if isinstance(params.get('joint_name'), str):
            return params['joint_name']
        for node in ('plant', 'observer', 'controller', *params):
            p = params.get(node)
            if isinstance(p, dict) and isinstance(p.get('joint_name'), str):
                return p['joint_name']
    return None


def _build_series(path: Path, loaded: _Loaded, joint_name: str | None) -> RunSeries:
    notes = list(loaded.notes)
    meta = _parse_custom(loaded.custom, notes)
    for topic in DATA_TOPICS:
        got = loaded.msgtypes.get(topic)
        if got is not None and got != topics.MSG_TYPES[topic]:
            if topic == topics.JOINT_STATES:
                raise BagError(f'{path}: {topic} is {got}, expected '
                               f'{topics.MSG_TYPES[topic]}')
            notes.append(f'{topic} is {got}, not {topics.MSG_TYPES[topic]}: ignored')
    states = loaded.messages.get(topics.JOINT_STATES)
    if not states:
        present = ', '.join(sorted(loaded.counts)) or 'no topics'
        why = 'has no /joint_states' if states is None else 'has no /joint_states messages'
        raise BagError(f'{path} {why} (the timeline of a run); it has: {present}')

    # the joint
    wanted = joint_name or _config_joint_name(meta) or DEFAULT_JOINT
    explicit = joint_name is not None
    index_of: dict[tuple, int] = {}

    def joint_index(msg) -> int:
        names = tuple(msg.name)
        if names not in index_of:
            if wanted in names:
                index_of[names] = names.index(wanted)
            elif not explicit and (len(names) == 1 or not names and len(msg.position) == 1):
                index_of[names] = 0
            else:
                raise BagError(f'{path}: /joint_states has no joint {wanted!r} (joints: '
                               f'{", ".join(names) or "unnamed"}); give joint_name')
        return index_of[names]

    def state_value(msg):
        i = joint_index(msg)
        if i >= len(msg.position):
            return None
        vel = float(msg.velocity[i]) if i < len(msg.velocity) else float('nan')
        eff = float(msg.effort[i]) if i < len(msg.effort) else float('nan')
        return float(msg.position[i]), vel, eff

    t_ns, rows = _by_stamp(states, state_value)
    if t_ns.size == 0:
        raise BagError(f'{path}: no /joint_states message has a position for the joint')
    first_names = tuple(states[0].name)
    meta['joint_name'] = first_names[0] if first_names and wanted not in first_names \
        else wanted
    meta['duplicate_states'] = len(states) - int(t_ns.size)
    rows = np.array(rows, dtype=float)
    position, velocity, effort = rows[:, 0], rows[:, 1], rows[:, 2]
    n = int(t_ns.size)
    if np.isnan(velocity).any():
        notes.append(f'/joint_states: {int(np.isnan(velocity).sum())} of {n} samples have no '
                     'velocity')

    def exact_topic(topic, value, field):
        msgs = loaded.messages.get(topic)
        if not msgs:
            notes.append(f'no {topic} in the bag: {field} not available')
            return None
        stamps, values = _by_stamp(msgs, value)
        if stamps.size == 0:
            notes.append(f'{topic} has no usable messages: {field} not available')
            return None
        out, _idx, exact = hold_at(t_ns, stamps, values)
        missed = n - int(exact.sum())
        if missed:
            notes.append(f'{field}: {missed} of {n} samples have no {topic} with their stamp '
                         '(held the previous value)')
        return out

    # u: the command answering each state (it carries the state's stamp)
    def command_value(msg):
        if not len(msg.effort):
            return None
        names = tuple(msg.name)
        i = names.index(meta['joint_name']) if meta['joint_name'] in names else 0
        return float(msg.effort[i]) if i < len(msg.effort) else None

    if loaded.messages.get(topics.JOINT_COMMANDS):
        u = exact_topic(topics.JOINT_COMMANDS, command_value, 'u')
    elif not np.isnan(effort).all() and n > 1:
        # JointState.effort of sample k+1 is the input applied over (t_k, t_k+1]
        u = np.append(effort[1:], effort[-1])
        u = np.where(np.isnan(u), 0.0, u)
        notes.append('no /joint_commands in the bag: u is the applied input (/joint_states '
                     'effort of the next sample)')
    else:
        u = None
        notes.append('no /joint_commands and no /joint_states effort: u not available')

    def accel_z(msg):
        return float(msg.accel.angular.z)

    d = exact_topic(topics.TRUE_DISTURBANCE, accel_z, 'd')
    d_hat = exact_topic(topics.DISTURBANCE_ESTIMATE, accel_z, 'd_hat')
    x1d = _reference(t_ns, loaded.messages.get(topics.REFERENCE), notes)

    # reference period
    period = None
    if topics.META_PERIOD in loaded.custom:
        try:
            period = float(loaded.custom[topics.META_PERIOD])
            if not period > 0.0 or not np.isfinite(period):
                raise ValueError(period)
        except ValueError:
            notes.append(f'custom data {topics.META_PERIOD} = '
                         f'{loaded.custom[topics.META_PERIOD]!r} is not a period [s]; ignored')
            period = None
    if period is None and x1d is not None:
        period = estimate_period((t_ns - t_ns[0]) / NS_PER_S, x1d)
        if period is not None:
            notes.append(f'reference period not in the bag metadata: {period:.6g} s estimated '
                         'from the recorded reference')
    meta['reference_period_s'] = period
    _observer_change_notes(meta, t_ns, notes)

    meta.update({'source': str(path), 'storage': loaded.storage,
                 'recovered': loaded.recovered, 'topic_counts': dict(loaded.counts),
                 'missing': notes})
    if 'observer_type' in meta:
        label = meta['observer_type']
    else:
        label = path.name if path.is_dir() else path.stem
    return RunSeries(label=label, t_ns=t_ns, position=position, velocity=velocity, u=u,
                     x1d=x1d, d=d, d_hat=d_hat, meta=meta)


def _reference(t_ns, msgs, notes):
    """x1d at the sample stamps: exact stamp, else the latest earlier point by Taylor."""
    if not msgs:
        notes.append(f'no {topics.REFERENCE} in the bag: x1d not available')
        return None

    def point(msg):
        if not msg.points or not len(msg.points[0].positions):
            return None
        p = msg.points[0]
        vel = float(p.velocities[0]) if len(p.velocities) else 0.0
        acc = float(p.accelerations[0]) if len(p.accelerations) else 0.0
        return float(p.positions[0]), vel, acc

    stamps, values = _by_stamp(msgs, point)
    if stamps.size == 0:
        notes.append(f'{topics.REFERENCE} has no usable points: x1d not available')
        return None
    x1d, exact = at_stamps(t_ns, stamps, values)
    missed = int(t_ns.size - exact.sum())
    if missed:
        notes.append(f'x1d: {missed} of {t_ns.size} samples have no {topics.REFERENCE} with '
                     'their stamp (the latest reference advanced by Taylor)')
    return x1d


def _observer_change_notes(meta: dict, t_ns, notes: list) -> None:
    changes = meta.get('observer_changes')
    if not isinstance(changes, list):
        return
    current = meta.get('observer_type')
    for entry in changes:
        try:
            when, kind = int(entry[0]), str(entry[1])
        except (TypeError, ValueError, IndexError):
            continue
        if kind != current:
            notes.append(f'observer_type changed to {kind} at t = '
                         f'{(when - int(t_ns[0])) / NS_PER_S:.6g} s: the metrics mix observers')
            current = kind
