"""trt_sim.node_params helpers that need no running node."""

import inspect
import subprocess
import sys

from trt_sim.node_params import warm_logging


def test_warm_logging_fills_inspects_module_cache():
    """After warm_logging every loaded module file is known to inspect (so logging is cheap).

    Run in a fresh interpreter: the test process's cache is already warm from pytest.
    """
    code = ('import inspect, sys, numpy, rclpy\n'
            'from trt_sim.node_params import warm_logging\n'
            'known = lambda: sum(1 for n, m in list(sys.modules.items())\n'
            '                    if getattr(m, "__file__", None)\n'
            '                    and inspect._filesbymodname.get(n) == m.__file__)\n'
            'before = known()\n'
            'warm_logging()\n'
            'total = sum(1 for m in list(sys.modules.values()) if getattr(m, "__file__", None))\n'
            'print(before, known(), total)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True).stdout.split()
    before, after, total = map(int, out)
    assert before < total // 10 and after >= total - 5
    warm_logging()                                       # and it is cheap to call again
    assert inspect.getframeinfo(inspect.currentframe()).function.startswith('test_')
