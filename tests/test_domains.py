"""The test suite's DDS domain allocator: one sequence for every kind of ROS test."""
import graphtest
from domains import FIRST, LAST, DomainAllocator, next_domain


def test_a_cycle_of_domains_is_unique_in_range_and_never_the_default():
    for base in (0, 99, 100, 199, 231, 232):
        alloc = DomainAllocator(base)
        ids = [alloc() for _ in range(LAST - FIRST + 1)]
        assert len(set(ids)) == len(ids) == 232
        assert min(ids) == FIRST and max(ids) == LAST     # 0, the default domain, is never used
        assert ids[0] == FIRST + (base + 1) % 232
        assert alloc() == ids[0] and alloc.issued == 233  # then the cycle repeats


def test_child_processes_and_in_process_contexts_share_one_sequence(ros_env):
    """ros_env (child processes), graphtest (in-process) and test_hil draw from one counter."""
    mine = int(ros_env['ROS_DOMAIN_ID'])
    assert graphtest.next_domain is next_domain
    after = next_domain()
    assert after == FIRST + (mine - FIRST + 1) % 232
