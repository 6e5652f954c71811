"""rclpy QoS profiles <-> the rosbag2 QoS dicts of :mod:`trajectory_planner.bag`.

Also the two adaptations rosbag2 makes: the subscription a recorder requests from the
publishers' offers (reliable / transient local only when every publisher offers it), and the
profile a player offers from the recorded ones; and :data:`ACTION_SERVICES`, the history of the
FollowJointTrajectory services at both ends.
"""

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from trajectory_planner.bag import default_qos

#: The FollowJointTrajectory goal, result and cancel services' history, at the planner's client
#: and sim_arm's server: a request or response waits there until its executor takes it. rclpy's
#: service default (keep last 10) drops the oldest once a node lags 10 behind (a loaded
#: machine, goals at 20 Hz): a goal whose request or response is dropped is never answered,
#: never reported, and stays in the client's pending requests for good (make soak: the
#: planner's memory grew with every goal). Reliable and volatile, as rclpy's default.
ACTION_SERVICES = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)

_POLICIES = {
    'history': HistoryPolicy,
    'reliability': ReliabilityPolicy,
    'durability': DurabilityPolicy,
    'liveliness': LivelinessPolicy,
}
_NS_INFINITE = 2 ** 63 - 1


def _duration_to_dict(duration):
    ns = int(duration.nanoseconds)
    sec, nsec = divmod(ns, 10 ** 9)
    return {'sec': sec, 'nsec': nsec}


def _dict_to_duration(value):
    ns = value['sec'] * 10 ** 9 + value['nsec']
    return Duration(nanoseconds=min(ns, _NS_INFINITE))


def profile_to_dict(profile):
    """A rosbag2 QoS dict (history 'keep_last', durations {sec, nsec}) of an rclpy QoSProfile."""
    out = {}
    for key, enum in _POLICIES.items():
        value = enum(getattr(profile, key))
        out[key] = value.name.lower()
    out['depth'] = int(profile.depth)
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        out[key] = _duration_to_dict(getattr(profile, key))
    out['avoid_ros_namespace_conventions'] = bool(profile.avoid_ros_namespace_conventions)
    return default_qos(**out)


def dict_to_profile(qos, default_depth=10):
    """An rclpy QoSProfile from a rosbag2 QoS dict.

    History 'unknown' or 'system_default' (what the graph reports for remote publishers) and a
    keep_last depth of 0 become keep_last ``default_depth``.
    """
    qos = default_qos(**qos)
    history = HistoryPolicy[qos['history'].upper()]
    depth = qos['depth']
    if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL) or (
            history == HistoryPolicy.KEEP_LAST and depth == 0):
        history, depth = HistoryPolicy.KEEP_LAST, default_depth
    return QoSProfile(
        history=history, depth=max(depth, 1),
        reliability=_enum(ReliabilityPolicy, qos['reliability']),
        durability=_enum(DurabilityPolicy, qos['durability']),
        deadline=_dict_to_duration(qos['deadline']),
        lifespan=_dict_to_duration(qos['lifespan']),
        liveliness=_enum(LivelinessPolicy, qos['liveliness']),
        liveliness_lease_duration=_dict_to_duration(qos['liveliness_lease_duration']),
        avoid_ros_namespace_conventions=qos['avoid_ros_namespace_conventions'])


def _enum(enum, name):
    value = enum[name.upper()]
    if name == 'unknown':
        return enum.SYSTEM_DEFAULT
    return value


def request_for_offers(offers, depth=1000):
    """The subscription QoS that matches every offer (rosbag2's rule), keep_last ``depth``.

    Reliable only if all publishers offer reliable, transient local only if all offer it;
    deadline and liveliness left at their defaults (compatible with every offer).
    """
    offers = [default_qos(**o) for o in offers]
    reliable = bool(offers) and all(o['reliability'] == 'reliable' for o in offers)
    latched = bool(offers) and all(o['durability'] == 'transient_local' for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                    else DurabilityPolicy.VOLATILE))


def offer_for_recorded(recorded, default_depth=10):
    """The publisher QoS a player offers from the recorded offers (rosbag2's rule).

    All recorded offers alike in reliability, durability, deadline and liveliness: that
    profile (history from the recording when known, else keep_last ``default_depth``);
    otherwise, or with nothing recorded, the ROS default (reliable, volatile).
    """
    recorded = [default_qos(**o) for o in recorded]
    if not recorded:
        return dict_to_profile(default_qos(depth=default_depth), default_depth)
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    first = recorded[0]
    if all(all(o[k] == first[k] for k in keys) for o in recorded[1:]):
        return dict_to_profile(first, default_depth)
    return dict_to_profile(default_qos(depth=default_depth), default_depth)
