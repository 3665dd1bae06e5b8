"""One DDS domain allocator for the whole test process.

Every test that talks DDS (a ``ros_env`` child process, an in-process context, a HIL run) takes
its domain from :func:`next_domain`, so no two of them in one pytest run share a domain. A
process that outlives its test (or a killed one, whose participant stays in discovery for its
lease of about 20 s) can then not show its topics to a later test. Separate counters, offset
from one base, used to overlap: a HIL graph's plant topics once appeared in a recorder test.
"""
import itertools
import os

# Fast DDS accepts domain ids 0..232; 0 is the default every ROS shell uses, so never it.
FIRST, LAST = 1, 232


class DomainAllocator:
    """Hands out domain ids in [FIRST, LAST], starting after ``base``, each once per cycle."""

    def __init__(self, base):
        self._base = int(base)
        self._counter = itertools.count(1)
        self.issued = 0

    def __call__(self):
        """The next domain id; repeats only after LAST - FIRST + 1 = 232 calls."""
        self.issued += 1
        return FIRST + (self._base + next(self._counter)) % (LAST - FIRST + 1)


next_domain = DomainAllocator(os.environ.get('ROS_DOMAIN_ID', 100 + os.getpid() % 100))
