"""RelayNotice (docs/messages.md) both ways: the world builds it from its relay's
Notice (uav_search_world/relay.py), an agent reads which neighbours' estimates
and plans of a step will not come. Lockstep only: a real radio does not know."""
from uav_search_msgs.msg import RelayNotice

from uav_search_agent.protocol.message_bounds import check_uav_ids
from uav_search_agent.protocol.wire import bounded
from uav_search_agent.ros.messages import stamped

KINDS = ("estimate", "plan")        # the kinds in a notice, in its field order


def notice_msg(notice, stamp=None):
    """The RelayNotice of a relay.Notice (receiver, step, estimates, plans), unsigned."""
    m = RelayNotice(uav_id=int(notice.receiver), step=int(notice.step),
                    estimate_senders=[int(s) for s in notice.estimates], plan_senders=[int(s) for s in notice.plans])
    return stamped(m, stamp)


def not_coming_of(msg, bounds):
    """[(kind, sender)] of a verified RelayNotice; MessageError if a list is out of bounds."""
    lists = (msg.estimate_senders, msg.plan_senders)
    return [(kind, s) for kind, senders in zip(KINDS, lists)
            for s in bounded(check_uav_ids, list(senders), bounds, f"{kind} sender", prefix="notice rejected: ")]
