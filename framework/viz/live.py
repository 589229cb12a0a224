"""The live view as a simulation monitor: frames at a display rate, the run paced to the clock.

``simulate`` calls the monitor every control tick (10 kHz), so a tick that
sends nothing costs one comparison of simulated times. Frames go out at
``display_rate`` frames per wall-clock second:

* ``realtime_factor`` X > 0: one frame every X / display_rate simulated
  seconds, each sent no earlier than its simulated time divided by X after
  the first tick (the run sleeps to keep pace, and runs unpaced if the
  simulation is slower than that);
* X = 0: as fast as possible; the wall clock is read every
  :data:`CLOCK_CHECK` simulated seconds and a frame sent once
  1 / display_rate wall-clock seconds have passed.

The view also samples the run for an HTML replay, at simulated time. If
the viewer stops answering, a warning is printed once and the run goes on,
unpaced, without it (the replay is still recorded).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

import numpy as np
import zmq

from ..exceptions import InputError, ViewerError
from .replay import REPLAY_RATE, Recording
from .scene import RobotScene

#: Frames per wall-clock second sent to the browser [Hz].
DISPLAY_RATE = 30.0
#: With realtime_factor 0, the wall clock is read this often [s of simulated time].
CLOCK_CHECK = 1e-3
#: Slack on scheduled simulated times, so that a tick landing on a slot counts despite rounding [s].
EPSILON = 1e-9


class LiveView:
    """Monitor ``(t, q, q_desired)`` that shows a run in meshcat and/or records it.

    Args:
        scene: The live scene, or None to only record.
        realtime_factor: Simulated seconds per wall-clock second; 0 for as
            fast as possible.
        display_rate: Frames per wall-clock second [Hz].
        recording: Where to sample the run for a replay (None: no replay).
        clock: Wall clock [s] (for tests).
        sleep: Sleeps for a number of seconds (for tests).
    """

    def __init__(self, scene: RobotScene | None, *, realtime_factor: float = 1.0,
                 display_rate: float = DISPLAY_RATE, recording: Recording | None = None,
                 clock: Callable[[], float] = time.perf_counter, sleep: Callable[[float], None] = time.sleep):
        if not (realtime_factor >= 0 and np.isfinite(realtime_factor)):
            raise InputError(f"the realtime factor must be 0 (as fast as possible) or positive, got {realtime_factor}")
        if not display_rate > 0:
            raise InputError(f"the display rate must be positive, got {display_rate} Hz")
        self.scene = scene
        self.realtime_factor = realtime_factor
        self.display_rate = display_rate
        self.recording = recording
        self.clock, self.sleep = clock, sleep
        self.lost: ViewerError | None = None
        self.frames = 0  # frames sent
        self.send_time = 0.0  # wall-clock time spent sending [s]
        self.slept = 0.0  # wall-clock time spent pacing [s]
        self._next = -np.inf  # simulated time of the next thing to do [s]
        self._t0: float | None = None  # simulated time of the first tick [s]
        self._wall0: float | None = None  # wall-clock time of the first tick [s]
        self._next_frame = self._next_sample = 0.0
        self._slot = 0  # index of the last frame slot used (realtime_factor > 0)
        self._next_wall = 0.0
        self._first_frame_wall: float | None = None
        self._last_frame_wall: float | None = None
        self._last: tuple[float, np.ndarray, np.ndarray] | None = None
        self._last_sent: float | None = None
        self._last_sampled: float | None = None

    def __call__(self, t: float, q: np.ndarray, q_desired: np.ndarray) -> None:
        """The per-tick hook: a comparison, unless a frame or a sample is due."""
        self._last = (t, q, q_desired)
        if t < self._next:
            return
        self._due(t, q, q_desired)

    @property
    def live(self) -> bool:
        """True while frames are being sent."""
        return self.scene is not None and self.lost is None

    def _due(self, t: float, q: np.ndarray, q_desired: np.ndarray) -> None:
        if self._t0 is None:
            self._t0, self._wall0 = t, self.clock()
            self._next_frame = self._next_sample = t
        if self.recording is not None and t >= self._next_sample:
            self.recording.add(t, q, q_desired)
            self._last_sampled = t
            self._next_sample = self._t0 + len(self.recording) / REPLAY_RATE - EPSILON
        if self.live and t >= self._next_frame:
            if self.realtime_factor > 0:
                self._pace(t)
                self._send(t, q, q_desired)
                period = self.realtime_factor / self.display_rate  # [s of simulated time]
                self._slot = max(self._slot + 1, math.floor((t - self._t0) / period + EPSILON) + 1)
                self._next_frame = self._t0 + self._slot * period - EPSILON  # late frames are skipped, not burst
            else:
                now = self.clock()
                if now >= self._next_wall:
                    self._send(t, q, q_desired)
                    self._next_wall += 1.0 / self.display_rate
                    if self._next_wall <= now:  # sending fell behind: skip, do not burst
                        self._next_wall = now + 1.0 / self.display_rate
                self._next_frame = t + CLOCK_CHECK
        upcoming = self._next_frame if self.live else np.inf
        if self.recording is not None:
            upcoming = min(upcoming, self._next_sample)
        self._next = upcoming

    def _pace(self, t: float) -> None:
        assert self._t0 is not None and self._wall0 is not None  # set by the first tick, before any frame
        delay = self._wall0 + (t - self._t0) / self.realtime_factor - self.clock()
        if delay > 0:
            self.sleep(delay)
            self.slept += delay

    def _send(self, t: float, q: np.ndarray, q_desired: np.ndarray, timed: bool = True) -> None:
        assert self.scene is not None  # frames are sent only while live
        start = self.clock()
        try:
            self.scene.show(q, q_desired)
        except Exception as err:  # whatever the viewer does, the run goes on
            reason = str(err) if isinstance(err, (ViewerError, zmq.ZMQError)) else f"{type(err).__name__}: {err}"
            self.lost = err if isinstance(err, ViewerError) else ViewerError(reason)
            print(f"warning: viewer lost at t = {t:.3f} s ({reason}); the simulation goes on without it",
                  file=sys.stderr)
            return
        end = self.clock()
        self._last_sent = t
        if not timed:  # the closing frame, sent after the run: not part of the rate
            return
        self.send_time += end - start
        self.frames += 1
        if self._first_frame_wall is None:
            self._first_frame_wall = end
        self._last_frame_wall = end

    def finish(self) -> None:
        """Show and record the last tick seen (the end of the run), if it was not already."""
        if self._last is None:
            return
        t, q, q_desired = self._last
        if self.recording is not None and self._last_sampled != t:
            self.recording.add(t, q, q_desired)
            self._last_sampled = t
        if self.live and self._last_sent != t:
            self._send(t, q, q_desired, timed=False)

    @property
    def frame_rate(self) -> float:
        """Measured frames per wall-clock second, between the first and the last frame [Hz]."""
        if self.frames < 2 or self._last_frame_wall == self._first_frame_wall:
            return 0.0
        assert self._first_frame_wall is not None and self._last_frame_wall is not None  # frames >= 2
        return (self.frames - 1) / (self._last_frame_wall - self._first_frame_wall)

    def summary(self) -> str:
        """One line: frames sent, their rate, the time spent sending and pacing."""
        if self.scene is None:
            return f"recorded {len(self.recording or [])} replay frames"
        mean = 1e3 * self.send_time / self.frames if self.frames else 0.0
        text = (f"viewer: {self.frames} frames at {self.frame_rate:.1f} Hz, {mean:.2f} ms each to send, "
                f"{self.slept:.1f} s spent pacing")
        return text + (" (viewer lost)" if self.lost else "")
