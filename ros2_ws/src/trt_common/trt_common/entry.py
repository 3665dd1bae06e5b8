"""Console-script entry points that end quietly on Ctrl-C, from the first line on.

A console script imports its node module before it calls ``main()``; with numpy, scipy, numba
and rclpy that takes seconds, and a Ctrl-C in that time printed a ``KeyboardInterrupt``
traceback from the middle of an import (or, inside numba's compiler callbacks, an "Exception
ignored" traceback, the interrupt lost). The packages' ``console_scripts`` point at
:func:`quiet_main` wrappers instead (``plant = trt_sim.entry:plant``): this module imports
nothing heavy, and the wrapper imports the node module with SIGINT deferred: a first Ctrl-C is
remembered and the process ends with status 130 as soon as the import is done, with nothing
printed; a second one interrupts at once (quietly too). After the import the usual handling
is back (``trt fly`` stops on Ctrl-C; a node's :func:`trt_common.node_params.run_node` ends
it with status 0 once it spins).
"""

from __future__ import annotations

import importlib
import signal
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Callable
    from types import FrameType


class DeferredInterrupt:
    """Hold Ctrl-C over a block (a context manager): the first is remembered, a second raises.

    ``count``: the SIGINTs seen. Where SIGINT is ignored (a background job) nothing changes.
    Used for the imports here and for a node's start-up in ``run_node`` (numba loading its
    kernels: an interrupt inside its compiler's callbacks would be printed and lost).
    """

    def __init__(self) -> None:
        self.count = 0
        self._previous = None

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt

    def __enter__(self) -> DeferredInterrupt:
        previous = signal.getsignal(signal.SIGINT)
        if previous is signal.default_int_handler:
            self._previous = previous
            signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc: object) -> bool:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        return False


def quiet_main(target: str) -> Callable:
    """A ``main()`` that imports ``target`` (``'package.module:function'``) and calls it.

    Returns the function's exit status, or 130 for a Ctrl-C during the import or a
    ``KeyboardInterrupt`` from the function, with nothing printed but a newline on a terminal.
    A SIGINT that is ignored (a background job) stays ignored.
    """
    module_name, _, func_name = target.partition(':')

    def main() -> int:
        try:
            with DeferredInterrupt() as held:
                func = getattr(importlib.import_module(module_name), func_name)
            if held.count:
                return _interrupted()
            return func()
        except KeyboardInterrupt:
            return _interrupted()

    main.__doc__ = f'Run ``{target}`` (quiet on Ctrl-C, :func:`trt_common.entry.quiet_main`).'
    main.__qualname__ = main.__name__ = func_name
    return main


def _interrupted() -> int:
    if sys.stderr is not None and sys.stderr.isatty():
        print(file=sys.stderr)
    return 130
