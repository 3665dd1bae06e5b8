"""rosbag2's ``metadata.yaml`` (version 9, as ``ros2 bag record`` in Jazzy writes it), no rclpy.

:func:`metadata_dict` is the content for a bag's :class:`BagState` (what the MCAP writer and
the repair both keep: schemas, channels, counts, time range); :func:`write_metadata_yaml`
writes it atomically (temp file + rename). QoS profiles are rosbag2's version 9 form (policy
names as lower-case words, durations as ``sec``/``nsec``, infinite as rosbag2 writes it):
:func:`qos_profile` builds one, :func:`qos_yaml` is the text MCAP channels carry in their
``offered_qos_profiles`` metadata.
"""

from __future__ import annotations

import json
import os

ROSBAG2_VERSION = 9
_MAX_TS = 2**63 - 1
#: rosbag2's infinite duration (``RMW_DURATION_INFINITE``) in metadata.yaml.
INFINITE = {'sec': 9223372036, 'nsec': 854775807}


class BagState:
    """Everything the summary and metadata.yaml need: schemas, channels, chunks, counts."""

    def __init__(self) -> None:
        self.schemas = {}       # name -> (id, encoding, text, rihs01)
        self.channels = {}      # topic -> (id, schema id, msgtype, [qos profile dicts])
        self.chunk_indexes = []  # ChunkIndex record bodies
        self.counts = {}        # channel id -> messages in chunks written to the file
        self.start = _MAX_TS
        self.end = 0

    def topic_counts(self) -> dict[str, int]:
        """Messages per topic name."""
        return {topic: self.counts.get(c[0], 0) for topic, c in self.channels.items()}


def _duration(ns: int) -> dict[str, int]:
    """``{'sec', 'nsec'}`` of a duration [ns]; 0 (the default) and beyond 2^31 s: infinite."""
    ns = int(ns)
    if ns <= 0 or ns >= 2**31 * 1_000_000_000:
        return dict(INFINITE)
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_profile(history: str = 'keep_last', depth: int = 0, reliability: str = 'reliable',
                durability: str = 'volatile', deadline_ns: int = 0, lifespan_ns: int = 0,
                liveliness: str = 'automatic', lease_ns: int = 0) -> dict:
    """One offered QoS profile in rosbag2's version 9 form (policy names lower case)."""
    return {'history': str(history), 'depth': int(depth), 'reliability': str(reliability),
            'durability': str(durability), 'deadline': _duration(deadline_ns),
            'lifespan': _duration(lifespan_ns), 'liveliness': str(liveliness),
            'liveliness_lease_duration': _duration(lease_ns),
            'avoid_ros_namespace_conventions': False}


def qos_yaml(profiles: list) -> str:
    """The ``offered_qos_profiles`` text of an MCAP channel (rosbag2: a YAML sequence)."""
    return dump_yaml(list(profiles)) if profiles else '[]'


def metadata_dict(state: BagState, mcap_name: str) -> dict:
    """rosbag2 ``metadata.yaml`` content (version 9) for ``state``.

    ``compression_format`` stays '' for MCAP chunk compression, as rosbag2 writes it for its
    storage presets (``zstd_fast``): the file itself is not rosbag2-compressed.
    """
    total = sum(state.counts.values())
    start = state.start if total else 0
    duration = max(0, state.end - state.start) if total else 0
    return {'rosbag2_bagfile_information': {
        'version': ROSBAG2_VERSION,
        'storage_identifier': 'mcap',
        'relative_file_paths': [mcap_name],
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': topic, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': list(qos),
                                'type_description_hash': state.schemas[msgtype][3]},
             'message_count': state.counts.get(cid, 0)}
            for topic, (cid, _sid, msgtype, qos) in state.channels.items()],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': mcap_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': total}],
        'custom_data': None,
        'ros_distro': 'jazzy',
    }}


def _yaml_lines(data: dict | list, indent: int, out: list) -> list[str]:
    """Block-style YAML lines of nested dicts/lists of str, int, float, bool and None."""
    pad = ' ' * indent
    items = data.items() if isinstance(data, dict) else enumerate(data)
    for key, value in items:
        head = pad + ('- ' if isinstance(data, list) else f'{key}: ')
        if isinstance(value, (dict, list)) and value:
            if isinstance(data, list) and isinstance(value, dict):
                first = len(out)
                _yaml_lines(value, indent + 2, out)
                out[first] = pad + '- ' + out[first][indent + 2:]
                continue
            out.append(head.rstrip())
            _yaml_lines(value, indent + 2, out)
        else:
            out.append(head + _yaml_scalar(value))
    return out


def _yaml_scalar(value: int | str | list | None) -> str:
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, (dict, list)):
        return '{}' if isinstance(value, dict) else '[]'
    return json.dumps(str(value))         # a JSON string is a YAML double-quoted scalar


def dump_yaml(data: dict | list) -> str:
    """YAML text of the metadata mapping (what ``yaml.safe_load`` reads back as ``data``).

    Written here rather than with PyYAML: its representer is pure Python even with libyaml
    (1.7 ms for one metadata.yaml on this machine, rewritten at every chunk inside the
    recorder's callback); this is about 40 times faster. tests/test_recorder_core.py checks it
    reads back equal.
    """
    return '\n'.join(_yaml_lines(data, 0, [])) + '\n'


def write_metadata_yaml(bag_dir: str | os.PathLike, state: BagState, mcap_name: str) -> None:
    """Atomically (temp file + rename) write ``bag_dir/metadata.yaml`` for ``state``."""
    text = dump_yaml(metadata_dict(state, mcap_name))
    tmp = bag_dir / 'metadata.yaml.tmp'
    tmp.write_text(text)
    os.replace(tmp, bag_dir / 'metadata.yaml')
