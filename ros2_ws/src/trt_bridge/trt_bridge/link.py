"""Link logic to the flight controller, without ROS: port life cycle, statistics, parameters.

:class:`Link` drives a byte transport (anything with ``read(n)``, ``write(b)``, ``close()`` and
``in_waiting``; a pyserial ``serial.serial_for_url(url, timeout=0)`` fits) from a single thread:
the ROS node calls :meth:`Link.poll` from a timer and gets the decoded frames back.  All times
are seconds on the injected clock (``time.monotonic`` by default), so tests run on a fake clock.

- Heartbeat: we send a GCS HEARTBEAT every ``heartbeat_period_s``; the FC counts as
  ``connected`` while its own HEARTBEATs arrive less than ``heartbeat_timeout_s`` apart.
- Port loss: an ``OSError`` (pyserial's ``SerialException`` is one) from the transport closes
  it; :meth:`Link.poll` reopens it through the factory after 0.1, 0.2, 0.4 ... s (doubling,
  capped at 2 s; the delay resets once frames arrive again); each successful reopen counts one
  reconnect.
- Parameters: :meth:`Link.set_param` sends PARAM_SET and succeeds only when a PARAM_VALUE with
  the new value comes back; a different echoed value is a refusal (the FC keeps the old one).
"""
from __future__ import annotations

import collections
import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from trt_bridge import codec, framing


class Transport(Protocol):
    """The byte port a :class:`Link` drives (pyserial's ``Serial`` has this shape)."""

    in_waiting: int

    def read(self, n: int) -> bytes:
        """Return up to ``n`` bytes without blocking (open pyserial ports with timeout=0)."""

    def write(self, data: bytes) -> Any:
        """Queue ``data`` for sending."""

    def close(self) -> None:
        """Release the port."""


@dataclass(frozen=True)
class LinkConfig:
    """Parameters of :class:`Link` (times in s, rates in Hz where noted).

    ``heartbeat_period_s``: our GCS HEARTBEAT period (1 Hz, the MAVLink convention);
    ``heartbeat_timeout_s``: FC heartbeat age after which ``connected`` drops (0.5 s; it must
    exceed the FC's own heartbeat period); ``backoff_initial_s`` /
    ``backoff_max_s``: reopen delays (doubling); ``rate_window_s``: window of the per-second
    rates; ``read_max_bytes``: largest single read; ``sysid``/``compid``: ours (GCS 255/190);
    ``target_system``/``target_component``: the FC's (1/1); ``param_timeout_s``: wait per
    parameter attempt; ``param_retries``: attempts per PARAM_SET (and re-request rounds of a
    parameter list).
    """

    heartbeat_period_s: float = 1.0
    heartbeat_timeout_s: float = 0.5
    backoff_initial_s: float = 0.1
    backoff_max_s: float = 2.0
    rate_window_s: float = 1.0
    read_max_bytes: int = 4096
    sysid: int = codec.GCS_SYSID
    compid: int = codec.GCS_COMPID
    target_system: int = codec.FC_SYSID
    target_component: int = codec.FC_COMPID
    param_timeout_s: float = 0.5
    param_retries: int = 3


@dataclass(frozen=True)
class LinkStats:
    """Snapshot of the link for ``/trt/link_stats``.

    Rates over the last ``rate_window_s``: ``frames_per_s`` [1/s] (accepted frames),
    ``rx_bytes_per_s`` and ``tx_bytes_per_s`` [B/s].  Counters since start: ``frames_ok``,
    ``frames_v1``, ``crc_errors``, ``sequence_gaps`` (missed frames by sequence number),
    ``unknown_messages``, ``garbage_bytes``, ``truncated``, ``rx_bytes``, ``tx_bytes``,
    ``tx_frames``, ``reconnects`` (successful reopens after a loss), ``port_errors``
    (transport exceptions), ``open_failures``.  State: ``port_open``, ``connected`` (FC heartbeat
    fresher than the timeout), ``last_heartbeat`` [s, clock time] or None, ``stamp`` [s].
    """

    stamp: float
    frames_per_s: float
    rx_bytes_per_s: float
    tx_bytes_per_s: float
    frames_ok: int
    frames_v1: int
    crc_errors: int
    sequence_gaps: int
    unknown_messages: int
    garbage_bytes: int
    truncated: int
    rx_bytes: int
    tx_bytes: int
    tx_frames: int
    reconnects: int
    port_errors: int
    open_failures: int
    port_open: bool
    connected: bool
    last_heartbeat: float | None


@dataclass
class ParamSetRequest:
    """State of one PARAM_SET exchange: ``done`` once ``ok`` and ``echoed`` are final.

    ``value`` is the float32 requested; ``echoed`` the value the FC reported (None if it never
    answered); ``attempts`` PARAM_SETs sent so far.
    """

    name: str
    value: float
    deadline: float = 0.0
    attempts: int = 0
    done: bool = False
    ok: bool = False
    echoed: float | None = None


@dataclass
class _ParamList:
    """State of a PARAM_REQUEST_LIST download."""

    count: int | None = None
    seen: set = field(default_factory=set)
    deadline: float = 0.0
    rounds: int = 0
    done: bool = False


class _Window:
    """Sums of (time, amount) events over a sliding window [s]."""

    def __init__(self, window_s: float) -> None:
        self.window = window_s
        self.events: collections.deque = collections.deque()
        self.total = 0

    def add(self, t: float, n: int) -> None:
        if n:
            self.events.append((t, n))
            self.total += n

    def rate(self, now: float) -> float:
        """Amount per second in (now - window, now]."""
        ev = self.events
        while ev and ev[0][0] <= now - self.window:
            self.total -= ev.popleft()[1]
        return self.total / self.window


def _f32_equal(a: float, b: float) -> bool:
    """True if ``a`` and ``b`` are the same float32 (how a PARAM value travels); NaN never is."""
    return codec.float32(a) == codec.float32(b)


class Link:
    """MAVLink link to the FC over a reopenable transport; single-threaded, clock-injected.

    ``open_port`` is a factory returning an open :class:`Transport` (or raising ``OSError``).
    The constructor does no I/O; the first :meth:`poll` opens the port.
    """

    def __init__(self, open_port: Callable[[], Transport], config: LinkConfig | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config or LinkConfig()
        self._open_port = open_port
        self._clock = clock
        self._sleep = sleep
        self.decoder = framing.StreamDecoder()
        self._port: Transport | None = None
        self._ever_open = False
        self._next_open = -math.inf
        self._backoff = self.config.backoff_initial_s
        self.reconnects = 0
        self.port_errors = 0
        self.open_failures = 0
        self.open_attempts: list[float] = []  # clock times of each open attempt
        self._tx_seq = 0
        self._next_hb = -math.inf
        self.last_heartbeat: float | None = None
        self.fc_heartbeat: codec.Heartbeat | None = None
        self._frames = _Window(self.config.rate_window_s)
        self._rx = _Window(self.config.rate_window_s)
        self._tx = _Window(self.config.rate_window_s)
        self.rx_bytes = 0
        self.tx_bytes = 0
        self.tx_frames = 0
        self.params: dict[str, float] = {}
        self._param_sets: dict[str, ParamSetRequest] = {}
        self._param_list: _ParamList | None = None
        self._backlog: list[framing.Frame] = []

    # -- state -----------------------------------------------------------------------------

    @property
    def port_open(self) -> bool:
        """True while the transport is open."""
        return self._port is not None

    def now(self) -> float:
        """Current time on the link's clock [s]."""
        return self._clock()

    def connected(self, now: float | None = None) -> bool:
        """True if the FC's last HEARTBEAT is younger than ``heartbeat_timeout_s``."""
        now = self._clock() if now is None else now
        return (self._port is not None and self.last_heartbeat is not None
                and now - self.last_heartbeat < self.config.heartbeat_timeout_s)

    def stats(self, now: float | None = None) -> LinkStats:
        """Snapshot of rates and counters at ``now`` [s] (see :class:`LinkStats`)."""
        now = self._clock() if now is None else now
        d = self.decoder.stats
        return LinkStats(
            stamp=now, frames_per_s=self._frames.rate(now), rx_bytes_per_s=self._rx.rate(now),
            tx_bytes_per_s=self._tx.rate(now), frames_ok=d.frames_ok, frames_v1=d.frames_v1,
            crc_errors=d.crc_errors, sequence_gaps=d.sequence_gaps,
            unknown_messages=d.unknown_messages, garbage_bytes=d.garbage_bytes,
            truncated=d.truncated, rx_bytes=self.rx_bytes, tx_bytes=self.tx_bytes,
            tx_frames=self.tx_frames, reconnects=self.reconnects, port_errors=self.port_errors,
            open_failures=self.open_failures, port_open=self._port is not None,
            connected=self.connected(now), last_heartbeat=self.last_heartbeat)

    # -- port life cycle -------------------------------------------------------------------

    def _try_open(self, now: float) -> None:
        self.open_attempts.append(now)
        try:
            port = self._open_port()
        except (OSError, ValueError):
            self.open_failures += 1
            self._next_open = now + self._backoff
            self._backoff = min(2.0 * self._backoff, self.config.backoff_max_s)
            return
        self._port = port
        if self._ever_open:
            self.reconnects += 1
        self._ever_open = True
        self._next_hb = now  # greet the FC right away

    def _lost(self, now: float) -> None:
        """The transport failed: close it and schedule a reopen after the initial backoff."""
        self.port_errors += 1
        port, self._port = self._port, None
        if port is not None:
            with contextlib.suppress(Exception):  # a dead port may fail to close; dropped anyway
                port.close()
        self._next_open = now + self._backoff
        self._backoff = min(2.0 * self._backoff, self.config.backoff_max_s)

    def close(self) -> None:
        """Close the transport (a later :meth:`poll` reopens it)."""
        port, self._port = self._port, None
        if port is not None:
            with contextlib.suppress(Exception):  # closing is best effort
                port.close()

    # -- I/O -------------------------------------------------------------------------------

    def send(self, msg: codec.Message | codec.Unknown, now: float | None = None) -> bool:
        """Encode ``msg`` with our sysid/compid and the next sequence number and write it.

        Returns False (and schedules a reconnect) if the port is closed or the write fails.
        """
        now = self._clock() if now is None else now
        if self._port is None:
            return False
        data = framing.encode(msg, self._tx_seq, self.config.sysid, self.config.compid)
        try:
            self._port.write(data)
        except (OSError, ValueError):
            self._lost(now)
            return False
        self._tx_seq = (self._tx_seq + 1) & 0xFF
        self.tx_bytes += len(data)
        self.tx_frames += 1
        self._tx.add(now, len(data))
        return True

    def poll(self, now: float | None = None) -> list[framing.Frame]:
        """Do one round of link work at ``now`` [s]; return the frames received since last call.

        Opens or reopens the port when due, reads what is waiting, decodes it, tracks FC
        heartbeats and parameter answers, sends our heartbeat when due and advances parameter
        retries.  Never blocks (given a non-blocking transport) and never raises on port errors.
        """
        now = self._clock() if now is None else now
        if self._port is None and now >= self._next_open:
            self._try_open(now)
        frames, self._backlog = self._backlog, []
        if self._port is not None:
            try:
                n = self._port.in_waiting
                data = self._port.read(min(n, self.config.read_max_bytes)) if n else b''
            except (OSError, ValueError):
                self._lost(now)
                data = b''
            if data:
                self.rx_bytes += len(data)
                self._rx.add(now, len(data))
                new = self.decoder.feed(data)
                self._frames.add(now, len(new))
                if new:
                    self._backoff = self.config.backoff_initial_s  # the port works again
                for fr in new:
                    self._handle(fr, now)
                frames.extend(new)
        if (self._port is not None and now >= self._next_hb
                and self.send(codec.Heartbeat(), now)):  # MAV_TYPE_GCS, MAV_STATE_ACTIVE
            self._next_hb += self.config.heartbeat_period_s
            if self._next_hb <= now:  # late (or first): restart the schedule from now
                self._next_hb = now + self.config.heartbeat_period_s
        self._param_timers(now)
        return frames

    def _handle(self, fr: framing.Frame, now: float) -> None:
        msg = fr.msg
        if fr.sysid == self.config.sysid and fr.compid == self.config.compid:
            return  # our own frames (an echoing port such as loop://)
        if isinstance(msg, codec.Heartbeat):
            self.last_heartbeat = now
            self.fc_heartbeat = msg
        elif isinstance(msg, codec.ParamValue):
            self._on_param_value(msg, now)

    # -- parameters ------------------------------------------------------------------------

    def begin_set_param(self, name: str, value: float, now: float | None = None
                        ) -> ParamSetRequest:
        """Start setting FC parameter ``name`` to ``value`` (float32); poll to advance it.

        A newer request for the same name replaces an older one still pending.
        """
        now = self._clock() if now is None else now
        req = ParamSetRequest(name, codec.float32(float(value)))
        self._param_sets[name] = req
        self._send_set(req, now)
        return req

    def _send_set(self, req: ParamSetRequest, now: float) -> None:
        req.attempts += 1
        req.deadline = now + self.config.param_timeout_s
        self.send(codec.ParamSet(self.config.target_system, self.config.target_component,
                                 req.name, req.value, codec.MAV_PARAM_TYPE_REAL32), now)

    def begin_param_list(self, now: float | None = None) -> None:
        """Start downloading all FC parameters into :attr:`params`; poll to advance it."""
        now = self._clock() if now is None else now
        self._param_list = _ParamList(deadline=now + self.config.param_timeout_s)
        self.send(codec.ParamRequestList(self.config.target_system,
                                         self.config.target_component), now)

    @property
    def param_list_done(self) -> bool:
        """True once a parameter list download finished (complete or out of retries)."""
        return self._param_list is not None and self._param_list.done

    @property
    def param_list_complete(self) -> bool:
        """True once every index 0..param_count-1 has been received."""
        pl = self._param_list
        return pl is not None and pl.count is not None and len(pl.seen) >= pl.count

    def _on_param_value(self, pv: codec.ParamValue, now: float) -> None:
        self.params[pv.param_id] = pv.param_value
        pl = self._param_list
        listing = pl is not None and not pl.done
        if listing:
            pl.count = pv.param_count
            if pv.param_index < pv.param_count:
                pl.seen.add(pv.param_index)
            pl.deadline = now + self.config.param_timeout_s
            if len(pl.seen) >= pl.count:
                pl.done = True
        req = self._param_sets.get(pv.param_id)
        if req is not None and not req.done:
            req.echoed = pv.param_value
            if _f32_equal(pv.param_value, req.value):
                req.done, req.ok = True, True
            elif not listing:
                req.done = True  # refused: the FC kept (and echoed) another value
            if req.done:
                del self._param_sets[pv.param_id]

    def _param_timers(self, now: float) -> None:
        for name, req in list(self._param_sets.items()):
            if now >= req.deadline:
                if req.attempts < self.config.param_retries:
                    self._send_set(req, now)
                else:
                    req.done = True
                    del self._param_sets[name]
        pl = self._param_list
        if pl is not None and not pl.done and now >= pl.deadline:
            if pl.rounds >= self.config.param_retries:
                pl.done = True
                return
            pl.rounds += 1
            pl.deadline = now + self.config.param_timeout_s
            if pl.count is None:
                self.send(codec.ParamRequestList(self.config.target_system,
                                                 self.config.target_component), now)
            else:
                for i in sorted(set(range(pl.count)) - pl.seen):
                    self.send(codec.ParamRequestRead(self.config.target_system,
                                                     self.config.target_component, '', i), now)

    # -- blocking helpers ------------------------------------------------------------------

    def _keep(self, frames: list[framing.Frame]) -> None:
        """Hold ``frames`` for the next :meth:`poll` (poll replaces the backlog list)."""
        self._backlog.extend(frames)

    def run_until(self, predicate: Callable[[], bool], timeout: float,
                  step: float = 0.001) -> bool:
        """Poll until ``predicate()`` is true or ``timeout`` [s] passes; True if it became true.

        Frames received meanwhile are kept and returned by the next :meth:`poll`.
        """
        t0 = self._clock()
        while True:
            self._keep(self.poll())
            if predicate():
                return True
            if self._clock() - t0 >= timeout:
                return False
            self._sleep(step)

    def set_param(self, name: str, value: float, timeout: float = 2.0
                  ) -> tuple[bool, float | None]:
        """Set FC parameter ``name`` and wait up to ``timeout`` [s] for its PARAM_VALUE.

        Returns ``(ok, echoed)``: ok only if the FC echoed the new value (as float32); on a
        refusal ``echoed`` is the value the FC kept; ``(False, None)`` if it never answered.
        """
        self._keep(self.poll())
        req = self.begin_set_param(name, value)
        self.run_until(lambda: req.done, timeout)
        return req.ok, req.echoed

    def request_params(self, timeout: float = 5.0) -> dict[str, float]:
        """Download every FC parameter (waiting up to ``timeout`` [s]); return name -> value."""
        self._keep(self.poll())
        self.begin_param_list()
        self.run_until(lambda: self.param_list_done, timeout)
        return dict(self.params)
