"""Console-script entry points that end quietly on Ctrl-C, from the first line on.

A console script imports its node module before it calls ``main()``; with numpy, scipy, numba
and rclpy that takes seconds, and a Ctrl-C in that time printed a ``KeyboardInterrupt``
traceback from the middle of an import. The packages' ``console_scripts`` point at
:func:`quiet_main` wrappers instead (``plant = trt_sim.entry:plant``): this module imports
nothing heavy, and the wrapper imports the node module inside its own ``try``. A Ctrl-C
before the node spins ends the process with status 130 (128 + SIGINT) and no traceback; once
it spins, :func:`trt_common.node_params.run_node` ends it (status 0).
"""

import importlib
import sys


def quiet_main(target):
    """A ``main()`` that imports ``target`` (``'package.module:function'``) and calls it.

    Returns the function's exit status; a ``KeyboardInterrupt`` anywhere (the import included)
    gives 130 with nothing printed but a newline on a terminal.
    """
    module_name, _, func_name = target.partition(':')

    def main():
        try:
            return getattr(importlib.import_module(module_name), func_name)()
        except KeyboardInterrupt:
            if sys.stderr is not None and sys.stderr.isatty():
                print(file=sys.stderr)
            return 130

    main.__doc__ = f'Run ``{target}`` (quiet on Ctrl-C, :func:`trt_common.entry.quiet_main`).'
    main.__qualname__ = main.__name__ = func_name
    return main
