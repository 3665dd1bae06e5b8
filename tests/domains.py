"""One DDS domain allocator for the whole test process.

Every test that talks DDS (a ``ros_env`` child process, an in-process context, a HIL run) takes
its domain from :func:`next_domain`, so no two of them in one pytest run share a domain. A
process that outlives its test (or a killed one, whose participant stays in discovery for its
lease of about 20 s) can then not show its topics to a later test. Separate counters, offset
from one base, used to overlap: a HIL graph's plant topics once appeared in a recorder test.

Test runs going on at the same time on one machine (two checkouts, two terminals) claim each
domain with an exclusive ``flock`` on a file in :data:`LOCK_DIR`, held until the run's process
ends (the kernel drops it even on SIGKILL), and skip the domains another run holds: otherwise
one run's pilot fed setpoints into another run's graph on a shared domain.
"""
import fcntl
import itertools
import os
import pathlib
import tempfile

# Fast DDS accepts domain ids 0..232; 0 is the default every ROS shell uses, and
# scripts/env.sh gives each checkout one of 1..99 for the user's own nodes: the tests use the
# rest.
FIRST, LAST = 100, 232


class DomainAllocator:
    """Hands out domain ids in [FIRST, LAST], starting after ``base``, each once per cycle.

    A cycle is LAST - FIRST + 1 = 133 ids. A whole run takes about 165, so an id comes back
    only after 133 other tests have had theirs, minutes after its first user ended (a killed
    participant leaves discovery after its lease of about 20 s).
    """

    def __init__(self, base, lock_dir=None):
        self._base = int(base)
        self._counter = itertools.count(1)
        self.issued = 0
        self.shared = 0                   # ids handed out although another run held them
        self._lock_dir = None if lock_dir is None else pathlib.Path(lock_dir)
        self._held = {}                   # domain -> its open, locked file

    def __call__(self):
        """The next domain id not held by another run; repeats only after 133 calls.

        With every id held by other runs (or by this one's earlier cycle), the next in
        sequence is shared (counted in :attr:`shared`).
        """
        self.issued += 1
        first = None
        for _ in range(LAST - FIRST + 1):
            domain = FIRST + (self._base + next(self._counter)) % (LAST - FIRST + 1)
            first = domain if first is None else first
            if self._claim(domain):
                return domain
        self.shared += 1
        return first

    def _claim(self, domain):
        """Hold ``domain`` for this process; False if another process holds it."""
        if self._lock_dir is None or domain in self._held:
            return True
        self._lock_dir.mkdir(parents=True, exist_ok=True)
        f = open(self._lock_dir / f'{domain}.lock', 'w')  # noqa: SIM115 (held until exit)
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            return False
        self._held[domain] = f
        return True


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


#: Where runs on this machine claim their domains (one file per domain id).
LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'trt-test-dds-domains'

next_domain = DomainAllocator(base_domain(), LOCK_DIR)
