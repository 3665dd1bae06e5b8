"""The input rule every consumer applies: finite, in range, fresh, and a timeout.

A sample of an input stream (an IMU sample, an attitude, a setpoint, an RC frame, an actuator
command) is *used* only if

1. its values are valid (finite and within the stream's range: the consumer decides and passes
   ``valid``),
2. its stamp is newer than the last stamp used on the stream, and
3. its stamp is not in the future: at most ``ahead_ns`` after the consumer's clock
   (default one period and a half: in real time a period's sample may arrive before the
   consumer has seen that period's ``/clock`` tick, and the half period absorbs rounding of
   the period to nanoseconds).

A future stamp is rejected and counted, never adopted as "the newest", so one bad stamp cannot
make every later sample look old. An invalid sample is rejected and counted and changes nothing
(the stream's clock stays; a valid sample with the same stamp is still used). A sample whose
stamp equals the last one used is a *repeat* (the lockstep plant resending a period): the
consumer answers it as before and does not use it again.

Staleness: the stream is *stale* when no sample has been used for more than ``timeout_ns``
(by the consumer's clock), or none yet. The consumer then goes to its failsafe, says so, and
comes back only after a fresh valid sample. Episodes (entries into staleness) are counted.

Pure Python, no ROS: nodes feed it integer nanosecond stamps and their clock; the firmware has
the same rule in C (``firmware/src/core``) with its own tests.
"""

from __future__ import annotations

from dataclasses import dataclass

USE, REPEAT, OLD, FUTURE, INVALID = 'use', 'repeat', 'old', 'future', 'invalid'
VERDICTS = (USE, REPEAT, OLD, FUTURE, INVALID)
_WHY = {USE: 'used', REPEAT: 'a repeat of the last one used',
        OLD: 'not newer than the last one used', FUTURE: 'stamped in the future',
        INVALID: 'not finite or out of range'}


def why(verdict: str, invalid: str | None = None) -> str:
    """A verdict in words, for the consumer's log line; ``invalid``: its own words for INVALID."""
    return invalid if verdict is INVALID and invalid else _WHY[verdict]


@dataclass
class StreamCounts:
    """How many samples of a stream got each verdict, and how many stale episodes began."""

    used: int = 0
    repeat: int = 0
    old: int = 0
    future: int = 0
    invalid: int = 0
    stale_episodes: int = 0

    @property
    def rejected(self) -> int:
        """Samples not used and not repeats: old, future or invalid."""
        return self.old + self.future + self.invalid


class InputStream:
    """The rule for one input stream (module docstring).

    Args:
        name: the stream's name for messages (``'imu'``, ``'/trt/setpoint'``, ...).
        period_ns: nominal sample period [ns] (> 0).
        timeout_ns: no sample used for longer than this [ns] -> stale (> 0).
        ahead_ns: how far past the consumer's clock a stamp may be [ns]; default
            ``1.5 * period_ns``.
    """

    def __init__(self, name: str, period_ns: float, timeout_ns: float,
                 ahead_ns: int | None = None) -> None:
        period_ns, timeout_ns = int(period_ns), int(timeout_ns)
        if period_ns <= 0:
            raise ValueError(f'{name}: period must be > 0 ns, got {period_ns}')
        if timeout_ns <= 0:
            raise ValueError(f'{name}: timeout must be > 0 ns, got {timeout_ns}')
        self.name = name
        self.period_ns = period_ns
        self.timeout_ns = timeout_ns
        self.ahead_ns = int(ahead_ns) if ahead_ns is not None else (3 * period_ns) // 2
        if self.ahead_ns < 0:
            raise ValueError(f'{name}: ahead_ns must be >= 0, got {self.ahead_ns}')
        self.counts = StreamCounts()
        self.last_used_ns = None        # stamp of the last sample used (the stream's clock)
        self._stale = True              # (no sample yet: stale, but not an episode)

    def check(self, t_ns: int, now_ns: int, valid: bool = True) -> str:
        """The verdict for a sample stamped ``t_ns`` [ns] arriving at consumer time ``now_ns``.

        One of ``USE``, ``REPEAT``, ``OLD``, ``FUTURE``, ``INVALID``; counted. Only ``USE``
        changes the stream: ``t_ns`` becomes its clock.
        """
        c = self.counts
        if t_ns > now_ns + self.ahead_ns:
            c.future += 1
            return FUTURE
        last = self.last_used_ns
        if last is not None and t_ns <= last:
            if t_ns == last:
                c.repeat += 1
                return REPEAT
            c.old += 1
            return OLD
        if not valid:
            c.invalid += 1
            return INVALID
        c.used += 1
        self.last_used_ns = t_ns
        self._stale = False
        return USE

    def age_ns(self, now_ns: int) -> int:
        """Consumer time since the last used sample [ns]; None before the first."""
        return None if self.last_used_ns is None else now_ns - self.last_used_ns

    def stale(self, now_ns: int) -> bool:
        """True when nothing has been used for more than ``timeout_ns`` (or nothing yet).

        The first call that finds the stream stale after it was fresh counts an episode.
        """
        stale = self.last_used_ns is None or now_ns - self.last_used_ns > self.timeout_ns
        if stale and not self._stale:
            self.counts.stale_episodes += 1
        self._stale = stale
        return stale

    def reset(self) -> None:
        """Forget the stream's clock (counts are kept): the next valid sample is used."""
        self.last_used_ns = None
        self._stale = True
