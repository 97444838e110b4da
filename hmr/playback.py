"""The player's clock and controls (pure, thread-safe; no ROS): when each message of a bag is due,
and pause / resume / play next / burst / seek / rate / stop, as rosbag2's player has them.

Playback time runs at `rate` times the wall clock from an anchor (a bag time and the wall time it
was set at) and stands still while paused. A message is due when playback time reaches its log
time. Every control moves the anchor, so the time a user sees never jumps but where asked to: play
next releases one message at once and sets playback time to its stamp; seek sets it to the time
asked; a rate change keeps the current time and changes the slope."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

PLAY, SEEK, STOP = "play", "seek", "stop"


class PlaybackControl:
    def __init__(
        self,
        start_ns: int,
        *,
        rate: float = 1.0,
        paused: bool = False,
        bounds_ns: tuple[int, int] | None = None,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        check_rate(rate)
        self._now = now
        self._cv = threading.Condition()
        self._rate = float(rate)
        self._paused = paused
        self._anchor_bag = int(start_ns)
        self._anchor_wall = now()
        self._steps = 0  # play-next grants not yet used
        self._taken = 0  # grants used (messages released while paused)
        self._seek: int | None = None
        self._stopped = False
        self._finished = False  # no message left to play
        self.bounds_ns = bounds_ns  # (first, last) log time of the bag: where seek may go

    # --- what a user does (services, keys) -----------------------------------------------------
    def pause(self) -> None:
        with self._cv:
            if not self._paused:
                self._anchor_bag, self._anchor_wall = self._time_locked(), self._now()
                self._paused = True
            self._cv.notify_all()

    def resume(self) -> None:
        with self._cv:
            self._resume_locked()
            self._cv.notify_all()

    def _resume_locked(self) -> None:
        if self._paused:
            self._anchor_wall = self._now()
            self._paused = False
        self._steps = 0  # (a play-next grant not used while paused is void once playing)

    def toggle(self) -> bool:
        """Pause if playing, resume if paused (one decision, under the lock); whether it is paused now."""
        with self._cv:
            if self._paused:
                self._resume_locked()
            else:
                self._anchor_bag, self._anchor_wall = self._time_locked(), self._now()
                self._paused = True
            self._cv.notify_all()
            return self._paused

    def is_paused(self) -> bool:
        with self._cv:
            return self._paused

    def play_next(self) -> bool:
        """While paused: release the next message now. False if not paused, or none is left."""
        with self._cv:
            if not self._paused or self._finished:
                return False
            self._steps += 1
            self._cv.notify_all()
            return True

    def burst(self, n: int, timeout_s: float | None = None) -> int:
        """While paused: release the next n messages (0: every one left) as fast as the player
        publishes them, and wait until the last is released; how many were (rosbag2's Burst: 0 if
        not paused). Ends early on a stop, a seek or the bag's end (a loop's too)."""
        with self._cv:
            if not self._paused or self._finished or n < 0:
                return 0
            taken0 = self._taken
            self._steps += n if n > 0 else 2**62
            self._cv.notify_all()
            self._cv.wait_for(
                lambda: (
                    self._steps == 0 or self._stopped or self._finished or self._seek is not None or not self._paused
                ),
                timeout_s,
            )
            self._steps = 0
            return self._taken - taken0

    def seek(self, t_ns: int) -> bool:
        """Go on from bag time t_ns (False, and nothing changes, outside the bag's bounds)."""
        with self._cv:
            if self.bounds_ns is not None and not self.bounds_ns[0] <= t_ns <= self.bounds_ns[1]:
                return False
            self._seek = int(t_ns)
            self._steps = 0  # (a grant was for the message before the seek)
            self._anchor_bag, self._anchor_wall = int(t_ns), self._now()
            self._cv.notify_all()
            return True

    def set_rate(self, rate: float) -> bool:
        try:
            check_rate(rate)
        except ValueError:
            return False
        with self._cv:
            self._anchor_bag, self._anchor_wall = self._time_locked(), self._now()
            self._rate = float(rate)
            self._cv.notify_all()
            return True

    def get_rate(self) -> float:
        with self._cv:
            return self._rate

    def finished(self) -> None:
        """The player has played its last message."""
        with self._cv:
            self._finished = True
            self._cv.notify_all()

    def stop(self) -> None:
        with self._cv:
            self._stopped = True
            self._cv.notify_all()

    # --- what the player's loop asks ------------------------------------------------------------
    def time_ns(self) -> int:
        """Playback time now (bag time: what --clock publishes)."""
        with self._cv:
            return self._time_locked()

    def _time_locked(self) -> int:
        if self._paused:
            return self._anchor_bag
        return self._anchor_bag + int((self._now() - self._anchor_wall) * self._rate * 1e9)

    def wait_due(self, log_ns: int, max_wait_s: float = 0.1) -> str:
        """Block until the message at log_ns is due: PLAY (publish it), SEEK (a seek was asked: take
        it with take_seek and start over from there) or STOP."""
        with self._cv:
            while True:
                if self._stopped:
                    return STOP
                if self._seek is not None:
                    return SEEK
                if self._paused:
                    if self._steps > 0:
                        self._steps -= 1
                        self._taken += 1
                        self._anchor_bag = max(self._anchor_bag, log_ns)
                        self._cv.notify_all()  # (a burst waits for its last grant to be taken)
                        return PLAY
                    self._cv.wait(max_wait_s)
                    continue
                left = (log_ns - self._time_locked()) / 1e9 / self._rate
                if left <= 0:
                    return PLAY
                self._cv.wait(min(left, max_wait_s))

    def take_seek(self) -> int:
        """The seek asked; playback time is set to it now (whatever moved the anchor since)."""
        with self._cv:
            t, self._seek = self._seek, None
            assert t is not None
            self._anchor_bag, self._anchor_wall = t, self._now()
            return t

    def restart(self, start_ns: int, again: bool = False) -> None:
        """Playback starts (over): playback time to start_ns - unless a seek is pending, which wins
        (wait_due answers SEEK, and take_seek sets the time). again: a loop starting the bag over
        (a burst in progress ends there)."""
        with self._cv:
            if self._seek is None:
                self._anchor_bag, self._anchor_wall = int(start_ns), self._now()
            if again:  # (a burst ends with the bag: a loop starting over does not go on with it)
                self._steps = 0
                self._cv.notify_all()


MAX_RATE = 1e6  # (a bag's hour in 3.6 ms: faster than anything publishes; a bound keeps the clock's arithmetic finite)


def check_rate(rate: float) -> None:
    if not (isinstance(rate, int | float) and math.isfinite(rate) and 0.0 < rate <= MAX_RATE):
        raise ValueError(f"rate {rate!r}: must be a number > 0 and <= {MAX_RATE:g}")
