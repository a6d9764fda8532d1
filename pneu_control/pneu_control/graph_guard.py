"""One twin per ROS domain: a node notices a second instance of its role and stops.

Two twins on one ``ROS_DOMAIN_ID`` share every topic: their controllers answer each
other's plants, their splitters overwrite each other's setpoints, their recorders
record both.  Nothing in DDS forbids it, so every twin node checks for it itself.

Two mechanisms, because each leaves a window the other closes:

- **Publisher counts** (:class:`GraphGuard`): each node names the twin topics that must
  have exactly one publisher (a plant: the two states, ``/clock`` in lock-step and the
  two valves; a controller: its valve and its state; a splitter: the two axis
  setpoints).  A second publisher on any of them is a rival.  The graph is checked every
  :data:`CHECK_PERIOD_S` for the life of the node; discovery is asynchronous, so the
  plant publishes its first state only once :attr:`GraphGuard.settled`, i.e.
  :data:`DISCOVERY_SETTLE_S` after start-up.  Counts alone leave a window: up to one
  check period after data started to cross, and discovery that takes longer than the
  settling time.
- **A run identity** (:func:`new_run_id`, :class:`RunTracker`): the plant writes a
  random id into ``header.frame_id`` of its states; a controller echoes the id of the
  state it answers into its command.  A plant refuses a command naming another run, and
  a controller that sees states of two runs interleave stops: data from another graph
  is caught at its first message, not at the next graph check.

Either way the node logs one line naming the ``ROS_DOMAIN_ID`` and the other node and
exits with :data:`CONFLICT_EXIT`; ``pneu launch`` reports it and exits 1.

The counting and the run bookkeeping are ROS-free (plain functions and classes);
only :class:`GraphGuard` and :func:`probe_domain` touch rclpy.
"""
from __future__ import annotations

import secrets
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from pneu_control.contract import AXES, axis_setpoint_topic, state_topic, valve_topic
from pneu_control.parameters import ParamSpec

# Exit status of a node that stopped because another twin shares its domain.
CONFLICT_EXIT = 3
# How often a node looks at the graph [s].
CHECK_PERIOD_S = 0.5
# A node that found a rival stays on the graph this long [s] before it stops, so that
# the rival's own checks find it too and both sides fail.
LINGER_S = 2 * CHECK_PERIOD_S
# Time after start-up the plant gives discovery before its first state [s].  Measured
# on the 2 shared cores (benchmarks/bench_graph.py part 5): a new participant counts
# an existing publisher after 0.12-0.3 s mostly, but up to 3 s now and then (Fast DDS's
# initial announcements missed, then its 3 s announcement period), idle or beside two
# busy loops.  No wait covers the worst case at an acceptable cost; none needs to: no
# data crosses between participants before they have discovered each other, and from
# then on the periodic check and the run id catch it.  1 s covers the usual case.
DISCOVERY_SETTLE_S = 1.0
# How long `pneu launch` looks for a twin already on a user-set domain before starting
# [s].  1 s missed a running real-time graph once in a CI rehearsal (the second graph
# then started, and both were voided by the guards); the probe returns as soon as it
# finds one, so only a free domain pays the whole wait.
PROBE_S = 3.0
PROBE_POLL_S = 0.05
RUN_ID_PREFIX = 'pneu_run:'
RUN_ID_HEX = 12      # hex digits: every id has the same length (bulk CDR decoding)


@dataclass(frozen=True)
class Endpoint:
    """A publisher as graph introspection reports it.

    :param node: fully qualified node name (``/plant``), or rmw's placeholder when
        the node is not yet known.
    """

    node: str


def rival_line(domain_id: int, who: str, topic: str, publishers: Sequence[Endpoint]) -> str | None:
    """The one-line conflict report for ``topic``, or None when it has at most one publisher.

    :param who: the reporting node (``plant``).
    """
    if len(publishers) <= 1:
        return None
    names = ', '.join(sorted(p.node for p in publishers))
    return (f'graph conflict on ROS_DOMAIN_ID {domain_id}: {topic} has {len(publishers)} '
            f'publishers (nodes {names}) where only one belongs; another twin (or another node '
            f'of role {who}) runs on this domain; stop it or give each twin its own '
            'ROS_DOMAIN_ID')


def new_run_id() -> str:
    """A fresh identity for one plant run (``pneu_run:`` + 12 hex digits, fixed length)."""
    return RUN_ID_PREFIX + secrets.token_hex(RUN_ID_HEX // 2)


def is_run_id(text: str) -> bool:
    return text.startswith(RUN_ID_PREFIX) and len(text) == len(RUN_ID_PREFIX) + RUN_ID_HEX


class RunTracker:
    """Which plant run a stream of messages comes from.

    The first run id seen is adopted.  Another id replaces it (a restarted plant),
    and the old one is retired; a retired id coming back means two plants publish at
    once.  Text that is not a run id (an empty ``frame_id``: a plant or a tool that
    claims no identity) is not judged.
    """

    def __init__(self) -> None:
        self.current: str | None = None
        self._retired: set[str] = set()

    def observe(self, text: str) -> tuple[bool, str | None]:
        """Note one message's id.

        :returns: (changed, conflict): ``changed`` when a new run was adopted,
            ``conflict`` a reason when two runs interleave (else None).
        """
        if text == self.current or not is_run_id(text):
            return False, None
        if text in self._retired:
            return False, f'states of plant runs {self.current} and {text} interleave'
        if self.current is not None:
            self._retired.add(self.current)
        self.current = text
        return True, None


class GraphGuard:
    """Checks that ``topics`` have one publisher each (this node's), now and every
    :data:`CHECK_PERIOD_S`; on a rival calls ``on_conflict(line)`` once.

    :param node: the rclpy node (its graph API and a steady-clock timer are used).
    :param role: how the node is named in the report (``plant``).
    :param topics: topics on which only one publisher belongs.
    :param on_conflict: called with the one-line report at once (default: log it as
        an error).  :attr:`failed` completes :data:`LINGER_S` later: the node should
        stop acting at once and exit when :attr:`failed` is done.
    """

    def __init__(self, node, role: str, topics: Iterable[str],
                 on_conflict: Callable[[str], None] | None = None) -> None:
        from rclpy.clock import Clock, ClockType
        from rclpy.task import Future
        self._node = node
        self.role = role
        self.topics = tuple(topics)
        self.failed = Future()      # completes with the report line
        self.conflict: str | None = None
        self._on_conflict = on_conflict
        self._started = time.monotonic()
        self._clean_since: float | None = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(CHECK_PERIOD_S, self.check, clock=self._steady)
        self._linger = None

    @property
    def domain_id(self) -> int:
        return int(self._node.context.get_domain_id())

    @property
    def settled(self) -> bool:
        """True once discovery has had its time and the last check found no rival."""
        return (self.conflict is None and self._clean_since is not None
                and time.monotonic() - self._started >= DISCOVERY_SETTLE_S)

    def check(self) -> str | None:
        """Look at the graph now; returns the conflict line, if any."""
        if self.conflict is not None:
            return self.conflict
        for topic in self.topics:
            if self._node.count_publishers(topic) <= 1:
                continue
            publishers = [Endpoint(_qualified(info.node_namespace, info.node_name))
                          for info in self._node.get_publishers_info_by_topic(topic)]
            line = rival_line(self.domain_id, self.role, topic, publishers)
            if line is not None:
                self.report(line)
                return line
        if self._clean_since is None:
            self._clean_since = time.monotonic()
        return None

    def report(self, line: str) -> None:
        """Declare a conflict (also for one found another way, e.g. by a run id)."""
        if self.conflict is not None:
            return
        self.conflict = line
        self._timer.cancel()
        if self._on_conflict is not None:
            self._on_conflict(line)
        else:
            self._node.get_logger().error(line)
        self._linger = self._node.create_timer(LINGER_S, self._fail, clock=self._steady)

    def _fail(self) -> None:
        self._linger.cancel()
        if not self.failed.done():
            self.failed.set_result(self.conflict)

    def run_conflict(self, what: str, topic: str) -> str:
        """The one-line report for a run-identity conflict.

        :param what: what was seen.
        :param topic: where; its publishers are named.
        """
        names = ', '.join(sorted(_qualified(i.node_namespace, i.node_name)
                                 for i in self._node.get_publishers_info_by_topic(topic)))
        return (f'graph conflict on ROS_DOMAIN_ID {self.domain_id}: {what} (publishers of '
                f'{topic}: {names or "none known yet"}); another twin runs on this domain; '
                'stop it or give each twin its own ROS_DOMAIN_ID')


CHECK_GRAPH = ParamSpec(
    'check_graph', bool, True, "stop (exit status 3) when another node publishes this node's "
    'twin topics on the ROS domain (a second twin); false only for tests that inject messages')


def attach_guard(node, role: str, topics: Iterable[str]) -> GraphGuard | None:
    """Declare the node's ``check_graph`` parameter (:data:`CHECK_GRAPH`) and, when true,
    start its guard.

    One call for a node to opt in (the splitter and the controllers use it); the
    node's ``main`` then goes through :func:`pneu_control.runtime.run_node`.
    """
    from pneu_control.node_parameters import declare
    check = declare(node, (CHECK_GRAPH,))['check_graph']
    return GraphGuard(node, role, topics) if check else None


# rmw's placeholders for an endpoint whose node's name has not come with discovery yet
# (a node's name comes on its own topic, after its endpoints may be known)
UNKNOWN_NODE_NAME = '_NODE_NAME_UNKNOWN_'
NOT_YET_NAMED = 'a node not named by discovery yet'


def _qualified(namespace: str, name: str) -> str:
    """``/namespace/name``, or :data:`NOT_YET_NAMED` for rmw's placeholder."""
    if name == UNKNOWN_NODE_NAME:
        return NOT_YET_NAMED
    return (namespace.rstrip('/') + '/' + name) if namespace else '/' + name


def twin_publisher_topics() -> tuple[str, ...]:
    """Topics only a twin's own nodes publish (a publisher there means a twin node)."""
    return tuple(f(axis) for f in (state_topic, valve_topic, axis_setpoint_topic) for axis in AXES)


def probe_domain(timeout_s: float = PROBE_S) -> list[tuple[str, str]]:
    """Twin nodes already on this process's ROS domain, looked for up to ``timeout_s``.

    Uses its own rclpy context (created and shut down here).  Discovery runs in DDS
    threads; the graph is read every :data:`PROBE_POLL_S` and the first twin found ends
    the wait.

    :returns: (topic, node) for every publisher on :func:`twin_publisher_topics`; empty
        when none was seen within ``timeout_s``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    context = Context()
    rclpy.init(context=context, args=[])
    try:
        node = Node('pneu_domain_probe', context=context, enable_rosout=False,
                    start_parameter_services=False)
        try:
            deadline = time.monotonic() + timeout_s
            while True:
                found = [(topic, _qualified(info.node_namespace, info.node_name))
                         for topic in twin_publisher_topics()
                         for info in node.get_publishers_info_by_topic(topic)]
                if found or time.monotonic() >= deadline:
                    return found
                time.sleep(PROBE_POLL_S)   # nothing to spin: discovery is DDS's own
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
