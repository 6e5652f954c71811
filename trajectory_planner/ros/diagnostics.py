"""One-line diagnostics for every node: log and publish diagnostic_msgs/DiagnosticArray.

Usage in a node::

    self.diag = Diagnostics(self)                       # publisher on /diagnostics
    self.diag.reject('goal', 'goal.name: unknown joint name(s) [x]')   # ERROR + log warning
    self.diag.warn('limits', 'joint2: velocity limit', joint='joint2')
    self.diag.ok('status', 'tracking', rate_hz=999.7)    # no log unless log=True

Status names are ``'<node name>: <what>'`` (``'sim_arm: joint_command'``), ``hardware_id`` is the
node's fully qualified name unless given, and keyword values become KeyValue pairs (str()).
Identical reports (same what, level and message) are throttled to one per ``min_interval``
seconds, and the throttled reports of any one ``what`` to ``max_rate`` per second (messages that
differ only in a number would otherwise all go out; ``throttle=False`` reports are never dropped
and do not count); the next one that goes out carries ``suppressed`` = how many
were dropped, so a 1 kHz stream of bad input cannot flood ``/diagnostics`` or the log (rclpy
logging costs about 1 ms per call). A message longer than :data:`MAX_MESSAGE` characters is cut
there (the log line and the status alike), with its full length noted. Safe to call from any
thread.
"""

import threading
import time
from collections import deque

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}
MAX_MESSAGE = 1000   #: characters of a report's message (longer ones are cut, length noted)


def bounded(message):
    """``message`` as text of at most MAX_MESSAGE characters plus the note of its length."""
    text = str(message)
    if len(text) <= MAX_MESSAGE:
        return text
    return f'{text[:MAX_MESSAGE]}... ({len(text):,} characters)'


class Diagnostics:
    """Publishes DiagnosticArray on ``topic`` for ``node`` and mirrors reports in its log."""

    def __init__(self, node, hardware_id=None, min_interval=0.5, max_rate=20.0,
                 topic='/diagnostics'):
        self.node = node
        self.hardware_id = hardware_id if hardware_id is not None else \
            node.get_fully_qualified_name()
        self.min_interval = float(min_interval)
        self.max_rate = float(max_rate)
        self._recent = {}    # what -> deque of monotonic times of reports that went out
        self._dropped = {}   # what -> reports dropped by the rate cap since the last one out
        self.publisher = node.create_publisher(DiagnosticArray, topic, 10)
        self._lock = threading.Lock()
        self._last = {}      # (what, level, message) -> (monotonic time, suppressed count)
        self.counts = {OK: 0, WARN: 0, ERROR: 0, STALE: 0}   # reports asked for, by level

    def status(self, level, what, message, **values):
        """A DiagnosticStatus named ``'<node>: <what>'`` with ``values`` as KeyValue pairs."""
        st = DiagnosticStatus()
        st.level = level
        st.name = f'{self.node.get_name()}: {what}'
        st.message = str(message)
        st.hardware_id = self.hardware_id
        st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
        return st

    def report(self, level, what, message, log=None, throttle=True, **values):
        """Publish one status (and log it: WARN/ERROR by default); returns False if throttled."""
        now = time.monotonic()
        message = bounded(message)
        key = (what, level, message)
        with self._lock:
            self.counts[level] = self.counts.get(level, 0) + 1
            last = self._last.get(key)
            if throttle and last is not None and now - last[0] < self.min_interval:
                self._last[key] = (last[0], last[1] + 1)
                return False
            if throttle:    # the rate cap counts throttled reports only
                recent = self._recent.setdefault(what, deque())
                while recent and now - recent[0] > 1.0:
                    recent.popleft()
                if len(recent) >= self.max_rate:
                    self._dropped[what] = self._dropped.get(what, 0) + 1
                    return False
                recent.append(now)
            suppressed = (last[1] if last is not None else 0) + self._dropped.pop(what, 0)
            self._last[key] = (now, 0)
            if len(self._last) > 256:
                self._last = {k: v for k, v in self._last.items()
                              if now - v[0] < self.min_interval}
        if suppressed:
            values['suppressed'] = suppressed
        if log is None:
            log = level != OK
        if log:
            logger = self.node.get_logger()
            text = f'{what}: {message}' + (f' ({suppressed} similar suppressed)'
                                           if suppressed else '')
            if level == ERROR:
                logger.error(text)
            elif level == OK:
                logger.info(text)
            else:
                logger.warning(text)
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [self.status(level, what, message, **values)]
        try:
            self.publisher.publish(arr)
        except Exception as exc:  # noqa: BLE001 - context shut down while a thread reports
            self.node.get_logger().debug(f'diagnostics not published: {exc}')
        return True

    def ok(self, what, message, **values):
        """Report an OK status (not logged unless ``log=True``)."""
        return self.report(OK, what, message, **values)

    def warn(self, what, message, **values):
        """Report and log a WARN status."""
        return self.report(WARN, what, message, **values)

    def error(self, what, message, **values):
        """Report and log an ERROR status."""
        return self.report(ERROR, what, message, **values)

    def reject(self, what, reason, **values):
        """A rejected input on ``what`` (topic/service): ERROR status with the reason, logged."""
        return self.report(ERROR, what, f'rejected: {reason}', **values)
