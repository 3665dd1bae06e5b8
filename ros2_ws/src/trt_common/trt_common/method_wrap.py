"""Wrapping a method of one rclpy object: the hook rclpy does not have.

rclpy offers no hook on a publish or on a node making an endpoint, and the composed graph
needs both: the intra-process bus routes every publish (:mod:`trt_common.intra_process`),
``trt fly`` counts them (``trt_bringup.fly.PublishCounter``) and the fault injector changes
them (``trt_bringup.faults``). This module is the one place that does it, on the objects'
public methods only (never a private attribute): :meth:`Wraps.wrap` sets an instance
attribute that shadows the class's method, ``make(original)`` giving the replacement, and
:meth:`Wraps.restore` puts back what each object had, in reverse order, so wrappers stack
(the bus inside, a counter or the fault injector outside) and come off cleanly.

It rests on three facts of rclpy (Jazzy), which ``trt_common/test/test_method_wrap.py``
checks so that a change in rclpy fails a test instead of a flight: ``Publisher`` and ``Node``
instances have a ``__dict__`` (no ``__slots__``); ``Publisher.publish``,
``Node.create_publisher``, ``Node.create_subscription``, ``Node.destroy_publisher`` and
``Node.destroy_subscription`` are plain functions on the class, looked up on the instance;
and rclpy's executors and the node itself call none of them behind the instance (a wrapped
``publish`` sees every message the node sends).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

#: The rclpy methods the graph wraps (``test_method_wrap`` checks each is wrappable).
WRAPPED = {'Publisher': ('publish',),
           'Node': ('create_publisher', 'create_subscription', 'destroy_publisher',
                    'destroy_subscription')}


class Wraps:
    """Methods wrapped on objects, restorable (module docstring)."""

    def __init__(self) -> None:
        self._set = []           # (object, name, had an instance attribute, that attribute)

    def __len__(self) -> int:
        return len(self._set)

    def wrap(self, obj: Any, name: str, make: Callable[[Callable], Callable]) -> Callable:
        """Replace ``obj.name`` with ``make(the current obj.name)``; returns the replacement.

        ``AttributeError`` if ``obj`` has no such attribute or no ``__dict__``.
        """
        original = getattr(obj, name)
        if not hasattr(obj, '__dict__'):
            raise AttributeError(f'{type(obj).__name__} instances cannot take a wrapper')
        replacement = make(original)
        had = name in obj.__dict__
        self._set.append((obj, name, had, obj.__dict__.get(name)))
        setattr(obj, name, replacement)
        return replacement

    def restore(self) -> None:
        """Give every object back what it had before its wrappers, newest first. Idempotent."""
        while self._set:
            obj, name, had, previous = self._set.pop()
            if had:
                obj.__dict__[name] = previous
            else:
                obj.__dict__.pop(name, None)
