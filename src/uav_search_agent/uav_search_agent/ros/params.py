"""ROS parameters of the uav-search nodes: every one declared with a descriptor
(description, range, read-only) from the ROS-free defaults and docs.

All of them are start-up parameters: the nodes read them once, so they are
declared read_only and ``ros2 param set`` on any of them is refused with a
reason instead of being silently ignored.
"""
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from uav_search_agent.params_io import flatten, undocumented


def descriptor(name, default, doc):
    """The ParameterDescriptor of ``doc``: the range of a number; a list's, which
    ROS cannot hold, in its description."""
    text = doc.describe()
    if isinstance(default, list) and doc.lo is not None:
        text += f"; each in {doc.range_text()}"
    d = ParameterDescriptor(name=name, description=text, read_only=True)
    if doc.lo is None or isinstance(default, bool):
        return d
    if isinstance(default, int):
        d.integer_range = [IntegerRange(from_value=int(doc.lo), to_value=int(doc.hi), step=0)]
    elif isinstance(default, float):
        d.floating_point_range = [FloatingPointRange(from_value=float(doc.lo), to_value=float(doc.hi), step=0.0)]
    return d


def declare_all(node, defaults, docs, prefix=""):
    """Declare every field of the (nested) dataclass ``defaults`` as ``prefix`` +
    its dotted name but the derived ones (Doc.derived: the caller sets them);
    return {dotted name without prefix: value}. A name without a doc is a
    programming error (tests check it)."""
    flat = flatten(defaults)
    missing = undocumented([prefix + n for n in flat], docs)
    if missing:
        raise RuntimeError(f"parameters without a description: {', '.join(missing)}")
    out = {}
    for name, default in flat.items():
        full = prefix + name
        if docs[full].derived:
            continue
        out[name] = node.declare_parameter(full, default, descriptor(full, default, docs[full])).value
    return out
