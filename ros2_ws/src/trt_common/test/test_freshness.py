"""trt_common.freshness: the one input rule (finite and in range, fresh, a timeout)."""

import pytest

from trt_common.freshness import FUTURE, INVALID, OLD, REPEAT, USE, InputStream

P = 1_000_000         # ns


def test_verdicts_in_order_of_the_rule():
    s = InputStream('x', P, 10 * P)
    assert s.check(0, 0) is USE
    assert s.check(0, 0) is REPEAT                    # the same stamp again
    assert s.check(5 * P, 0) is FUTURE                # beyond the clock + 1.5 periods
    assert s.check(P, 0) is USE                       # one period ahead is fine
    assert s.check(P // 2, 2 * P) is OLD              # not newer than the last used
    assert s.check(2 * P, 2 * P, valid=False) is INVALID
    assert s.check(2 * P, 2 * P) is USE               # a valid one with that stamp: used
    c = s.counts
    assert (c.used, c.repeat, c.future, c.old, c.invalid) == (3, 1, 1, 1, 1)
    assert c.rejected == 3


def test_a_future_stamp_is_never_adopted():
    """One bad stamp cannot make every later sample old."""
    s = InputStream('x', P, 10 * P)
    assert s.check(10**12, 0) is FUTURE
    for k in range(1, 50):
        assert s.check(k * P, k * P) is USE
    assert s.last_used_ns == 49 * P


def test_invalid_samples_do_not_move_the_clock():
    s = InputStream('x', P, 10 * P)
    s.check(0, 0)
    for k in range(1, 5):
        assert s.check(k * P, k * P, valid=False) is INVALID
    assert s.last_used_ns == 0 and s.age_ns(4 * P) == 4 * P


def test_staleness_timeout_counts_episodes_and_needs_fresh_valid_input():
    s = InputStream('x', P, 3 * P)
    assert s.stale(0)                                 # nothing yet: stale, no episode
    s.check(0, 0)
    assert not s.stale(3 * P) and s.stale(4 * P) and s.stale(5 * P)
    s.check(5 * P, 5 * P, valid=False)                # invalid: still stale
    assert s.stale(5 * P)
    s.check(6 * P, 6 * P)
    assert not s.stale(6 * P)
    assert s.stale(10 * P)
    assert s.counts.stale_episodes == 2
    s.reset()
    assert s.last_used_ns is None and s.check(0, 0) is USE   # a new start: old stamps again


@pytest.mark.parametrize('kw', [dict(period_ns=0, timeout_ns=1), dict(period_ns=1, timeout_ns=0),
                                dict(period_ns=1, timeout_ns=1, ahead_ns=-1)])
def test_bad_settings_are_refused_naming_the_stream(kw):
    with pytest.raises(ValueError, match='imu'):
        InputStream('imu', **kw)


def test_every_verdict_has_words_and_a_consumer_may_say_what_invalid_means():
    from trt_common.freshness import FUTURE, INVALID, OLD, VERDICTS, why

    assert all(why(v) for v in VERDICTS)
    assert why(FUTURE) == 'stamped in the future'
    assert why(OLD) == 'not newer than the last one used'
    assert why(INVALID, 'too uncertain') == 'too uncertain'
    assert why(OLD, 'too uncertain') == 'not newer than the last one used'
