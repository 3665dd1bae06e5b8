"""The test suite's DDS domain allocator: one sequence for every kind of ROS test."""
import graphtest
from domains import FIRST, LAST, DomainAllocator, base_domain, next_domain


def test_a_cycle_of_domains_is_unique_in_range_and_never_a_checkouts():
    """Test domains are 100..232: never 0 (the default) nor a checkout's (1..99, env.sh)."""
    for base in (0, 99, 100, 132, 133, 232):
        alloc = DomainAllocator(base)
        ids = [alloc() for _ in range(LAST - FIRST + 1)]
        assert len(set(ids)) == len(ids) == 133
        assert min(ids) == FIRST == 100 and max(ids) == LAST == 232
        assert ids[0] == FIRST + (base + 1) % 133
        assert alloc() == ids[0] and alloc.issued == 134  # then the cycle repeats


def test_the_base_is_a_test_domain_or_comes_from_the_process():
    assert base_domain({'ROS_DOMAIN_ID': '150'}, pid=7) == 50       # scripts/test's choice
    for checkout in ({'ROS_DOMAIN_ID': '37'}, {}, {'ROS_DOMAIN_ID': 'x'}):
        assert base_domain(checkout, pid=1234) == 34


def test_child_processes_and_in_process_contexts_share_one_sequence(ros_env):
    """ros_env (child processes), graphtest (in-process) and test_hil draw from one counter."""
    mine = int(ros_env['ROS_DOMAIN_ID'])
    assert graphtest.next_domain is next_domain
    after = next_domain()
    assert after == FIRST + (mine - FIRST + 1) % 133


HOLD = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
from domains import DomainAllocator
alloc = DomainAllocator(0, sys.argv[2])
print(' '.join(str(alloc()) for _ in range(int(sys.argv[3]))), flush=True)
time.sleep(60)
"""


def test_runs_at_the_same_time_never_share_a_domain(tmp_path):
    """A second run skips the domains a first, still running, holds; they free when it ends."""
    import pathlib
    import subprocess
    import sys

    here = str(pathlib.Path(__file__).parent)
    other = subprocess.Popen([sys.executable, '-c', HOLD, here, str(tmp_path), '50'],
                             stdout=subprocess.PIPE, text=True)
    try:
        theirs = {int(x) for x in other.stdout.readline().split()}
        assert len(theirs) == 50
        mine = DomainAllocator(0, tmp_path)          # the same base: the same sequence
        ids = [mine() for _ in range(LAST - FIRST + 1 - 50)]
        assert not theirs & set(ids) and len(set(ids)) == len(ids) and mine.shared == 0
        assert mine() in ids and mine.shared == 0    # a new cycle: its own ids again
    finally:
        other.kill()
        other.wait()
    later = DomainAllocator(0, tmp_path)
    assert [later() for _ in range(50)] == sorted(theirs)   # released with the process


def test_every_domain_held_elsewhere_is_shared_and_counted(tmp_path):
    import pathlib
    import subprocess
    import sys

    here = str(pathlib.Path(__file__).parent)
    other = subprocess.Popen([sys.executable, '-c', HOLD, here, str(tmp_path),
                              str(LAST - FIRST + 1)], stdout=subprocess.PIPE, text=True)
    try:
        assert len(other.stdout.readline().split()) == LAST - FIRST + 1
        alloc = DomainAllocator(5, tmp_path)
        assert alloc() == FIRST + 6 and alloc.shared == 1
    finally:
        other.kill()
        other.wait()
