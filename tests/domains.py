"""One DDS domain allocator for the whole test process.

Every test that talks DDS (a ``ros_env`` child process, an in-process context, a HIL run) takes
its domain from :func:`next_domain`, so no two of them in one pytest run share a domain. A
process that outlives its test (or a killed one, whose participant stays in discovery for its
lease of about 20 s) can then not show its topics to a later test. Separate counters, offset
from one base, used to overlap: a HIL graph's plant topics once appeared in a recorder test.
"""
import itertools
import os

# Fast DDS accepts domain ids 0..232; 0 is the default every ROS shell uses, and
# scripts/env.sh gives each checkout one of 1..99 for the user's own nodes: the tests use the
# rest.
FIRST, LAST = 100, 232


class DomainAllocator:
    """Hands out domain ids in [FIRST, LAST], starting after ``base``, each once per cycle.

    A cycle is LAST - FIRST + 1 = 133 ids (a whole run uses about 90).
    """

    def __init__(self, base):
        self._base = int(base)
        self._counter = itertools.count(1)
        self.issued = 0

    def __call__(self):
        """The next domain id; repeats only after LAST - FIRST + 1 = 133 calls."""
        self.issued += 1
        return FIRST + (self._base + next(self._counter)) % (LAST - FIRST + 1)


def base_domain(environ=os.environ, pid=None):
    """Where the run's sequence starts (an offset from FIRST).

    From its ``ROS_DOMAIN_ID`` if that is a test domain (``scripts/test`` picks one of
    100..199), else from the process id (no domain set, or a checkout's own from
    ``scripts/env.sh``, which the tests must not use).
    """
    pid = os.getpid() if pid is None else pid
    value = environ.get('ROS_DOMAIN_ID', '')
    if value.isdigit() and FIRST <= int(value) <= LAST:
        return int(value) - FIRST
    return pid % 100


next_domain = DomainAllocator(base_domain())
