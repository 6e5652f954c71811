"""``recorder`` node: raw subscriptions written to a rosbag2-compatible MCAP bag.

Topics are subscribed as soon as a publisher for them shows up in the graph (polled on a
timer), with a QoS that matches every publisher's offer (transient local when they all offer
it, so a latched ``planned_trajectory`` is recorded too); the offers themselves go into the bag
as ``offered_qos_profiles``. Messages are written as received (CDR bytes, log time = receive
time, publish time = source time). ``~/stop`` (std_srvs/Trigger), SIGINT and SIGTERM finish the
file; chunks are written out at least every ``flush_interval`` seconds, so after a SIGKILL the
bag still reads up to the last flush.

Loss accounting: ``received`` counts callbacks, ``written`` successful writes; on a topic that
only ever had one publisher, gaps in the DDS publication sequence numbers count messages
published but never received (rclpy does not say which publisher sent a message, so with
several publishers the gaps cannot be attributed and are not counted).
``lost = (received - written) + gaps``; ``before_match`` (not loss) is how many messages the
single publisher had sent before the recorder's subscription matched. The counts go into a
metadata record (``trajectory_planner.recorder``, refreshed on every flush) and the rosbag2
``custom_data``.

The disk: the recorder refuses to start with less than ``min_free_mb`` free. When the file
system refuses a write (disk full, I/O error) it reports ERROR on ``/diagnostics`` and in its
log with the reason, stops writing (the bag keeps every chunk written before; ``info`` shows it
TRUNCATED and ``info --recover`` finishes a copy), logs the counts, the failed message counted
lost, and exits with status 3.
"""

import importlib
import json
import os
import sys
import time

from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

from trajectory_planner.bag import RECORDER_METADATA, BagError, BagWriteError, BagWriter
from trajectory_planner.ros import runtime
from trajectory_planner.ros.diagnostics import Diagnostics
from trajectory_planner.ros.params import Param, declare
from trajectory_planner.ros.qos import profile_to_dict, request_for_offers

DEFAULT_TOPICS = ['joint_states', 'joint_command', 'planned_trajectory', 'goal', 'waypoints',
                  'ee_pose', 'jacobian', 'robot_markers', 'robot_description', '/tf',
                  '/tf_static', '/diagnostics']
_SKIP_ALL = {'/rosout', '/parameter_events'}
PARAMETERS = (
    Param('topics', DEFAULT_TOPICS, 'Topics to record (relative names resolve in the node '
          'namespace).', read_only=True),
    Param('all_topics', False, 'Record every topic in the graph (except /rosout, '
          '/parameter_events).', read_only=True),
    Param('output', '', 'Bag path: a directory (rosbag2 layout) or a .mcap file; empty = '
          'runs/recording_<UTC time>.', read_only=True),
    Param('compression', 'zstd', 'Chunk compression: zstd, lz4 or none.', read_only=True,
          constraints='one of zstd, lz4, none'),
    Param('chunk_size', 256 * 1024, 'Chunk size in bytes before a chunk is written out.',
          read_only=True, range=(1024, 64 * 1024 * 1024)),
    Param('flush_interval', 1.0, 'Write out the chunk in progress at least this often [s] '
          '(bounds what a SIGKILL loses).', read_only=True, range=(0.01, 60.0)),
    Param('discovery_period', 0.25, 'How often to look for new topics in the graph [s].',
          read_only=True, range=(0.01, 10.0)),
    Param('queue_depth', 1000, 'Subscription history depth (absorbs stalls while a chunk is '
          'written).', read_only=True, range=(1, 100000)),
    Param('exit_on_stop', True, 'Exit the process once ~/stop has finished the bag (1 s '
          'later, so that the response reaches the caller).',
          read_only=True),
    Param('min_free_mb', 16.0, 'Refuse to start with less free space than this on the bag\'s '
          'file system [MB].', read_only=True, range=(0.0, 1e6)),
)

#: Exit status of a recorder whose disk refused a write.
EXIT_DISK = 3


def import_message(type_name):
    """The rclpy message class of ``pkg/msg/Type``."""
    parts = type_name.split('/')
    if len(parts) != 3:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    module = importlib.import_module(f'{parts[0]}.{parts[1]}')
    return getattr(module, parts[2])


def string_list(node, name):
    """A string-array parameter as a list without empty entries (``[]`` from the command line
    leaves the parameter unset, which reads as empty)."""
    try:
        value = node.get_parameter(name).value
    except ParameterUninitializedException:
        return []
    return [str(v) for v in (value or []) if v]


def default_output():
    """``runs/recording_<UTC date_time>`` in the current directory (a rosbag2 directory)."""
    return os.path.join('runs', time.strftime('recording_%Y%m%d_%H%M%S', time.gmtime()))


class _SafeLogger:
    """The node's logger while its context is up; plain stderr lines after shutdown."""

    def __init__(self, node):
        self.node = node

    def _fallback(self, level, text):
        if self.node.context.ok():
            return False
        print(f'[{level}] [{self.node.get_name()}]: {text}', file=sys.stderr, flush=True)
        return True

    def info(self, text):
        """Log at INFO."""
        if not self._fallback('INFO', text):
            self.node.get_logger().info(text)

    def warning(self, text):
        """Log at WARN."""
        if not self._fallback('WARN', text):
            self.node.get_logger().warning(text)

    def error(self, text):
        """Log at ERROR."""
        if not self._fallback('ERROR', text):
            self.node.get_logger().error(text)


class _TopicState:
    __slots__ = ('name', 'type_name', 'received', 'written', 'gaps', 'last_seq', 'first_seq',
                 'publishers', 'max_publishers', 'sub')

    def __init__(self, name, type_name):
        self.name = name
        self.type_name = type_name
        self.received = 0
        self.written = 0
        self.gaps = 0
        self.last_seq = None
        self.first_seq = None
        self.publishers = 0
        self.max_publishers = 0
        self.sub = None


class Recorder(Node):
    """Record the configured topics to an MCAP bag (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        declare(self, PARAMETERS)

        gp = self.get_parameter
        compression = gp('compression').value
        output = gp('output').value or default_output()
        self.all_topics = bool(gp('all_topics').value)
        self.wanted = {self.resolve_topic_name(t) for t in string_list(self, 'topics')}
        self.queue_depth = int(gp('queue_depth').value)
        self.exit_on_stop = bool(gp('exit_on_stop').value)
        self.writer = BagWriter(output, compression=compression,
                                chunk_size=int(gp('chunk_size').value),
                                flush_interval=float(gp('flush_interval').value),
                                min_free_bytes=int(float(gp('min_free_mb').value) * 1e6))
        self.output = str(self.writer.path)
        self.diag = Diagnostics(self)
        self._me = (self.get_name(), self.get_namespace())
        self.topics = {}
        self.stopped = False
        self.stopped_at = None          # time.monotonic() of the first ~/stop
        self.failed = None          # why the disk refused a write, once it has
        self.failed_at = None       # time.monotonic() then
        self.exit_status = 0
        self._last_report = None
        self._discovery = self.create_timer(float(gp('discovery_period').value), self._discover)
        self._flusher = self.create_timer(float(gp('flush_interval').value), self._flush)
        self._stop_srv = self.create_service(Trigger, '~/stop', self._on_stop)
        self.get_logger().info(f'recording to {self.output} '
                               f'({"all topics" if self.all_topics else sorted(self.wanted)})')

    # -- graph discovery -----------------------------------------------------------------
    def _discover(self):
        if self.writer is None:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self.topics:
                continue
            if not (name in self.wanted or (self.all_topics and name not in _SKIP_ALL)):
                continue
            infos = [i for i in self.get_publishers_info_by_topic(name)
                     if (i.node_name, i.node_namespace) != self._me]
            if not infos:
                continue            # no one else publishes yet: wait for an offer to match
            type_name = types[0]
            try:
                msg_type = import_message(type_name)
            except (ImportError, AttributeError, BagError) as exc:
                self.get_logger().error(f'{name}: cannot record type {type_name}: {exc}')
                self.topics[name] = None
                continue
            offers = [profile_to_dict(i.qos_profile) for i in infos
                      if i.topic_type == type_name]
            type_hash = str(infos[0].topic_type_hash)
            if not type_hash.startswith('RIHS01_'):
                type_hash = ''
            try:
                self.writer.add_topic(name, type_name, offers, type_hash)
            except BagError as exc:
                self.get_logger().error(f'{name}: {exc}')
                self.topics[name] = None
                continue
            state = _TopicState(name, type_name)
            state.publishers = state.max_publishers = len(infos)
            qos = request_for_offers(offers, depth=self.queue_depth)
            state.sub = self.create_subscription(
                msg_type, name, lambda data, info, s=state: self._on_message(s, data, info),
                qos, raw=True)
            self.topics[name] = state
            self.get_logger().info(f'recording {name} [{type_name}] '
                                   f'{qos.reliability.name.lower()}/'
                                   f'{qos.durability.name.lower()}')
        for state in self.topics.values():
            if state is not None:
                state.publishers = self.count_publishers(state.name)
                state.max_publishers = max(state.max_publishers, state.publishers)

    # -- messages ------------------------------------------------------------------------
    def _on_message(self, state, data, info):
        writer = self.writer
        if writer is None:
            return
        state.received += 1
        seq = info.get('publication_sequence_number')
        if seq is not None:
            # Counted always (cheap); only reported for topics with a single publisher.
            last = state.last_seq
            if last is None:
                state.first_seq = seq
            elif seq > last + 1:
                state.gaps += seq - last - 1
            state.last_seq = seq
        recv = info.get('received_timestamp') or time.time_ns()
        try:
            writer.write(state.name, data, recv, info.get('source_timestamp') or recv,
                         seq or 0)
        except BagWriteError as exc:
            self._disk_failed(exc)
            return
        except (BagError, ValueError) as exc:
            self.get_logger().error(f'{state.name}: write failed: {exc}',
                                    throttle_duration_sec=1.0)
            return
        state.written += 1

    def stats(self, final=False):
        """Received/written/lost counts per topic and in total (a JSON-ready dict)."""
        topics = {}
        for name, s in sorted(self.topics.items()):
            if s is None:
                continue
            single = s.max_publishers <= 1
            gaps = s.gaps if single else 0
            topics[name] = {'type': s.type_name, 'received': s.received, 'written': s.written,
                            'sequence_gaps': gaps, 'gaps_checked': single,
                            'before_match': (s.first_seq - 1) if single and s.first_seq else 0,
                            'lost': (s.received - s.written) + gaps}
        total = {k: sum(t[k] for t in topics.values())
                 for k in ('received', 'written', 'sequence_gaps', 'before_match', 'lost')}
        missing = sorted(self.wanted - set(self.topics)) if not self.all_topics else []
        return dict(total, topics=topics, never_seen=missing, final=final)

    def _flush(self):
        if self.writer is None:
            return
        report = self.stats()
        key = (report['received'], report['written'], report['sequence_gaps'])
        try:
            if key != self._last_report:
                self.writer.add_metadata(RECORDER_METADATA, {'stats': json.dumps(report)})
                self._last_report = key
            else:
                self.writer.flush()
        except BagWriteError as exc:
            self._disk_failed(exc)

    def _disk_failed(self, exc):
        """The file system refused a write: report it, finish what can be finished, exit 3."""
        if self.failed is not None:
            return
        self.failed, self.failed_at = str(exc), time.monotonic()
        self.exit_status = EXIT_DISK
        self.diag.error('bag', self.failed, throttle=False, bag=self.output)
        # written = what the file holds: the messages of the chunk that failed count as lost
        durable = self.writer.durable_counts()
        for name, state in self.topics.items():
            if state is not None:
                state.written = durable.get(name, 0)
        self.finish()

    # -- finishing -----------------------------------------------------------------------
    def finish(self):
        """Close the bag (idempotent); log and return the final stats."""
        writer, self.writer = self.writer, None
        if writer is None:
            return None
        report = self.stats(final=True)
        logger = _SafeLogger(self)
        try:
            writer.add_metadata(RECORDER_METADATA, {'stats': json.dumps(report)})
            for key in ('received', 'written', 'lost'):
                writer.set_custom_data(f'recorder.{key}', report[key])
            writer.close()
        except BagWriteError as exc:
            try:
                writer.close()
            except BagWriteError:
                pass
            self.failed = self.failed or str(exc)
            self.exit_status = EXIT_DISK
            logger.error(f'bag {self.output} is truncated: {self.failed}')
        logger.info(f'bag {self.output}: {report["written"]} messages on '
                    f'{len(report["topics"])} topics, received {report["received"]}, '
                    f'lost {report["lost"]}')
        if report['lost']:
            for name, t in report['topics'].items():
                if t['lost']:
                    logger.warning(f'{name}: lost {t["lost"]} (sequence gaps {t["sequence_gaps"]}'
                                   f', write failures {t["received"] - t["written"]})')
        if report['never_seen']:
            logger.warning(f'never saw a publisher on {report["never_seen"]}')
        return report

    def destroy_node(self):
        """Finish the bag, then destroy the node."""
        self.finish()
        return super().destroy_node()

    def _on_stop(self, request, response):
        report = self.finish()
        if not self.stopped:
            self.stopped, self.stopped_at = True, time.monotonic()
        response.success = report is not None
        response.message = (json.dumps({'bag': self.output, 'written': report['written'],
                                        'lost': report['lost']})
                            if report else 'already stopped')
        return response


#: Seconds the node stays up after ~/stop (exit_on_stop) or a disk failure: Fast DDS sends the
#: response (or the ERROR on /diagnostics) from its own thread after the callback returns, and a
#: process that exits at once can take it along (seen on a loaded machine: the bag finished,
#: the caller got no answer).
STOP_GRACE = 1.0


def _finished(node):
    """True STOP_GRACE s after the bag was finished by ~/stop (exit_on_stop) or a disk failure."""
    ends = [t for t in (node.stopped_at if node.exit_on_stop else None, node.failed_at)
            if t is not None]
    return bool(ends) and time.monotonic() - min(ends) >= STOP_GRACE


def main(args=None):
    """Run the recorder until ~/stop, SIGINT or SIGTERM; the bag is finished in every case."""
    # SIGINT/SIGTERM only set a flag that the spin loop checks between callbacks: rclpy's
    # handlers raise KeyboardInterrupt wherever the main thread is, which could land in a
    # message callback between counting a message received and counting it written, and the
    # bag's final stats would then report a message lost that was not.
    return runtime.run_node(Recorder, 'recorder', args, executor=SingleThreadedExecutor,
                            until=_finished,
                            flag_signals=True, errors=(BagError,), freeze_gc=False)

if __name__ == '__main__':
    sys.exit(main())
