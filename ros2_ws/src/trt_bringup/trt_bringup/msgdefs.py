"""Message definitions for a bag's schemas: the rosbags typestore, ``.msg`` files, RIHS01 hashes.

Definitions come from a rosbags typestore (ROS 2 Jazzy types built in, ``tf2_msgs`` and
``nav_msgs`` among them); any other type (``trt_msgs/msg/*``) is registered on first use from
``share/<pkg>/msg/<Name>.msg`` found on ``AMENT_PREFIX_PATH`` (:func:`ensure_type`). A bag's
embedded definitions go back into a typestore with :func:`register_msgdef` (what a reader of a
bag with types this installation lacks needs). No rclpy.
"""

from __future__ import annotations

import os
import pathlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Sequence

    from rosbags.typesys.store import Typestore


def make_typestore() -> Typestore:
    """A rosbags typestore with the ROS 2 Jazzy types (std, geometry, sensor, rosgraph, ...)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _find_msg_file(msgtype: str, search_paths: Sequence[str] | None = None) -> pathlib.Path | None:
    """Path of ``pkg/msg/Name.msg`` under a ``share/`` of AMENT_PREFIX_PATH, or None."""
    pkg, _, name = msgtype.split('/')
    prefixes = search_paths if search_paths is not None else [
        p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes:
        candidate = pathlib.Path(prefix) / 'share' / pkg / 'msg' / f'{name}.msg'
        if candidate.is_file():
            return candidate
    return None


def ensure_type(typestore: Typestore, msgtype: str,
                search_paths: Sequence[str] | None = None) -> Typestore:
    """Register ``msgtype`` (``pkg/msg/Name``) and the types it uses into ``typestore``.

    Types already known are left alone; others are parsed from their installed ``.msg`` files
    (rosbags ``get_types_from_msg``). Raises ``ValueError`` if a definition cannot be found.
    """
    from rosbags.typesys import get_types_from_msg
    pending = [msgtype]
    seen = set()
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs or name in seen:
            continue
        seen.add(name)
        if name.count('/') != 2:
            raise ValueError(f'message type {name!r} is not of the form pkg/msg/Name')
        path = _find_msg_file(name, search_paths)
        if path is None:
            raise ValueError(f'no message definition for {name}: share/{name}.msg not found on '
                             'AMENT_PREFIX_PATH')
        types = get_types_from_msg(path.read_text(), name)
        typestore.register(types)
        for _consts, fields in types.values():
            for _fname, (_kind, desc) in fields:
                pending.extend(_referenced_types(desc))
    return typestore


def _referenced_types(desc: str | tuple) -> list:
    """Message type names referenced by a rosbags field description (nested arrays too)."""
    out = []
    stack = [desc]
    while stack:
        item = stack.pop()
        if isinstance(item, str) and item.count('/') == 2:
            out.append(item)
        elif isinstance(item, tuple):
            stack.extend(item)
    return out


def message_definition(typestore: Typestore, msgtype: str) -> tuple:
    """(``ros2msg`` definition text with dependencies, RIHS01 hash) of ``msgtype``."""
    ensure_type(typestore, msgtype)
    text, _md5 = typestore.generate_msgdef(msgtype, ros_version=2)
    return text, typestore.hash_rihs01(msgtype)


def register_msgdef(typestore: Typestore, msgtype: str, text: str) -> Typestore:
    """Register the types of an embedded ``ros2msg`` definition (with its dependency blocks).

    ``text`` is what a bag's schema holds: the main definition, then blocks separated by a line
    of 80 ``=`` and headed ``MSG: pkg/Name``. Types already in ``typestore`` are kept.
    """
    from rosbags.typesys import get_types_from_msg
    for block in text.split('=' * 80 + '\n'):
        name = msgtype
        if block.startswith('MSG: '):
            header, _, block = block.partition('\n')
            name = header[5:].strip()
            if name.count('/') == 1:
                pkg, typ = name.split('/')
                name = f'{pkg}/msg/{typ}'
        if name not in typestore.fielddefs:
            typestore.register(get_types_from_msg(block, name))
    return typestore
