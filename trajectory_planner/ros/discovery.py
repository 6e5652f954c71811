"""Waiting for a running graph before publishing to it (``trajectory-planner send``).

:func:`wait_for_graph` waits, bounded in time and saying what it waits for and what it found,
until the planner is ready (its ``planner: status`` reports fresh ``joint_states``), this
client receives ``joint_states`` too, no new node has shown up for SETTLE s (a recorder found
later than that is missed, and send says there is none), and every
subscriber of the topic about to be published is matched with the publisher: the ones already in
the graph, and a ``recorder`` that records the topic. The recorder subscribes to a topic only once
a publisher of it shows up (it polls the graph), so a message published as soon as the planner is
matched can reach the planner and never the bag. Whether a recorder records the topic comes from
its ``topics`` and ``all_topics`` parameters (asked over its ``get_parameters`` service; a
recorder that does not answer is waited for as if it recorded the topic).
"""

import time

RECORDER = 'recorder'
SETTLE = 1.0    # s without a new node in the graph before it counts as discovered (nodes
#                 of one graph show up over 0.1 to 3 s on a loaded machine)


def _full(namespace, name):
    return namespace.rstrip('/') + '/' + name


class _Recorder:
    """A recorder node found in the graph and whether it records the topic (None: not known
    yet; its parameters were asked for)."""

    def __init__(self, client, full_name):
        from rcl_interfaces.srv import GetParameters
        self.name = full_name
        self.records = None
        self._cli = client.node.create_client(GetParameters, f'{full_name}/get_parameters')
        self._future = None
        self._request = GetParameters.Request(names=['topics', 'all_topics'])
        self._client = client

    def poll(self, topic):
        """Ask (once the service is there) and read the answer; returns ``self.records``."""
        if self.records is not None:
            return self.records
        if self._future is None:
            if self._cli.service_is_ready():
                self._future = self._cli.call_async(self._request)
            return None
        if self._future.done():
            values = self._future.result().values if self._future.result() else []
            if len(values) == 2:
                ns = self.name.rsplit('/', 1)[0] or '/'
                wanted = {t if t.startswith('/') else _full(ns, t)
                          for t in values[0].string_array_value}
                self.records = bool(values[1].bool_value) or topic in wanted
            else:
                self.records = True
        return self.records

    def close(self):
        self._client.node.destroy_client(self._cli)


def wait_for_graph(client, publisher, topic, timeout, say=print, params_timeout=3.0,
                   required=()):
    """Wait until the planner is ready and every subscriber of ``topic`` (among them a recorder
    that records it) is matched with ``publisher``; ``say(line)`` reports progress: what it waits
    for, then each node found with the seconds it took. ``required``: node names (``recorder``
    or ``/ns/name``) that must be found and subscribed to ``topic`` (a recorder: if it records
    it) however long discovery takes, within ``timeout``.

    Returns (ok, problem): ok False when no planner was ready or a required node was not
    subscribed within ``timeout`` s (problem says what was missing); ok True with a problem text
    when the planner is ready but a subscriber (e.g. the recorder) did not match in time, so a
    message published now may not reach it.
    """
    node = client.node
    resolved = node.resolve_topic_name(topic)
    t0 = time.monotonic()
    found, recorders = {}, {}
    seen, last_new = set(), t0
    say(f'waiting for the planner (subscribed to {topic}, with joint_states), sim_arm and a '
        f'recorder ...')

    def event(key, text):
        if key not in found:
            found[key] = time.monotonic() - t0
            say(f'found {text} after {found[key]:.1f} s')

    def planner_ready():
        for _, st in reversed(client.statuses(what='status')):
            return any(kv.key == 'ready' and kv.value == 'true' for kv in st.values)
        return False

    try:
        while True:
            client.spin(0.05)
            elapsed = time.monotonic() - t0
            subs = {_full(i.node_namespace, i.node_name)
                    for i in node.get_subscriptions_info_by_topic(resolved)}
            names = {(ns, n) for n, ns in node.get_node_names_and_namespaces()}
            if any(n == client.planner for _, n in names):
                event('planner', client.planner)
            pubs = {i.node_name for i in node.get_publishers_info_by_topic(
                node.resolve_topic_name('joint_states'))
                if i.node_name not in (node.get_name(), '_NODE_NAME_UNKNOWN_')}
            if pubs:
                event('joint_states', f'{", ".join(sorted(pubs))} (joint_states)')
            if names - seen:
                for ns, n in sorted(names - seen):
                    if n not in (node.get_name(), client.planner, RECORDER) and n not in pubs:
                        event(_full(ns, n), f'node {_full(ns, n)}')
                seen |= names
                last_new = time.monotonic()
            for ns, n in names:
                if n == RECORDER and _full(ns, n) not in recorders:
                    event(_full(ns, n), f'recorder {_full(ns, n)}')
                    recorders[_full(ns, n)] = _Recorder(client, _full(ns, n))
            ready = planner_ready()
            if ready:
                event('ready', f'{client.planner} ready (fresh joint_states)')
            full = {_full(ns, n) for ns, n in names}
            missing = [r for r in required
                       if not any(f == r or f.rsplit('/', 1)[-1] == r for f in full)]
            missing += [f for f in full if f.rsplit('/', 1)[-1] in required and f not in subs
                        and f not in recorders]
            waiting = list(missing)
            for name, rec in recorders.items():
                records = rec.poll(resolved)
                if records is None and elapsed < params_timeout:
                    waiting.append(name)
                elif records is not False and name not in subs:
                    waiting.append(name)
                elif records and name in subs:
                    event(f'{name} sub', f'{name} subscribed to {topic}')
            matched = publisher.get_subscription_count()
            settled = time.monotonic() - last_new >= SETTLE and client.msgs['joint_states']
            if ready and settled and matched >= 1 and matched >= len(subs) and not waiting:
                if not recorders:
                    nodes = ', '.join(sorted(_full(ns, n) for ns, n in names
                                             if n != node.get_name()))
                    say(f'no recorder in the graph (nodes: {nodes}): this {topic} is not '
                        f'recorded')
                return True, None
            if elapsed >= timeout:
                if not ready:
                    missing = [w for w, k in (('planner', 'planner'),
                                              ('joint_states', 'joint_states'))
                               if k not in found]
                    return False, (f'no planner ready within {timeout:g} s'
                                   + (f' (not found: {", ".join(missing)})' if missing
                                      else ' (it reports no fresh joint_states)'))
                late = waiting or [f'{len(subs) - matched} subscriber(s) of {topic}']
                late_required = [w for w in late if w in missing or
                                 w.rsplit('/', 1)[-1] in required]
                if late_required:
                    return False, (f'{", ".join(late_required)} (--wait-for) not found or not '
                                   f'subscribed to {topic} within {timeout:g} s')
                return True, (f'{", ".join(late)} not subscribed to {topic} within '
                              f'{timeout:g} s: this {topic} may not reach it')
    finally:
        for rec in recorders.values():
            rec.close()
