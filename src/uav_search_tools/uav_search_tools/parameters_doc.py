"""``parameters-doc``: docs/parameters.md, made from the parameters' defaults (the
dataclasses) and descriptions (the DOCS tables), so that it never disagrees
with the nodes. ``parameters-doc > docs/parameters.md`` rewrites it; a test
checks that it is up to date."""
import argparse
import sys

from uav_search_agent.agent import AgentParams
from uav_search_agent.protocol.message_bounds import MessageBounds
from uav_search_agent.parameters import AGENT_DOCS, BOUNDS_DOCS, AgentNodeParams
from uav_search_agent.params_io import flatten
from uav_search_world.link_faults import LinkFaultParams
from uav_search_world.parameters import DOCS as WORLD_DOCS, WorldNodeParams
from uav_search_world.scenario import ScenarioParams
from uav_search_world.world import WorldParams

from .parameters import RECORDER_DOCS, WATCH_DOCS, RecorderParams, WatchParams

HEAD = """# Parameters

Every default lives once, in a frozen dataclass; every description and range once, in the
node package's `parameters.py`, and every dataclass's `validate()` checks that same range (both
ends included; a list's range is each entry's), so that `ros2 param describe` offers exactly
the values a node accepts; this page is made from both (`./uavs parameters-doc >
docs/parameters.md`, and a test checks it is up to date). The one parameter file
`src/uav_search_tools/config/mission.yaml` writes every default down, grouped by node in one
shared `/**` block (so that `-p name:=value` on the command line still wins; the file says why),
and a test checks it against what the nodes declare. ROS parameters use dotted names
(`-p mpc.alpha1:=0.002`). Every parameter is a start-up parameter, declared read-only with a
descriptor: `ros2 param describe /uav1/agent mpc.alpha1` shows its description and range, and
`ros2 param set` is refused ("Trying to set a read-only parameter"). A bad value (wrong type,
NaN, out of range, an unknown name in a ROS-free caller) is refused at start: the node prints
`bad parameter: <name> ...` and exits with code 2. The agents check the world's UAV model
(`/world/mission`) against their own and refuse to fly on a mismatch, naming the parameters.
A parameter file that writes a name twice in one mapping is refused (`<file>:<line>: duplicate key`).
"""


def _value(v):
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return repr(v) if v == "" else str(v)


def table(title, defaults, docs):
    """The parameters among ``defaults``: the derived values are not parameters (see ``derived``)."""
    rows = [f"\n## {title}", "| name | default | range | meaning |", "|---|---|---|---|"]
    for name, v in defaults.items():
        d = docs[name]
        if not d.derived:
            unit = f" ({d.unit})" if d.unit else ""
            rows.append(f"| `{name}` | {_value(v)} | {d.range_text()} | {d.text}{unit} |")
    return "\n".join(rows)


def derived(docs):
    """The values made from a parameter, so that they cannot disagree with it."""
    rows = ["\n## Derived values (not parameters)", "| value | is | meaning |", "|---|---|---|"]
    rows += [f"| `{name}` | `{d.derived}` | {d.text} |" for name, d in docs.items() if d.derived]
    return "\n".join(rows)


def markdown():
    agent = {**flatten(AgentNodeParams()), **flatten(AgentParams())}
    model = {k: v for k, v in agent.items() if k.split(".")[0] in ("seeker", "dynamics", "estimator")}
    world = {**flatten(WorldNodeParams()), **{f"scenario.{k}": v for k, v in flatten(ScenarioParams()).items()},
             **{f"world.{k}": v for k, v in flatten(WorldParams()).items()},
             **{f"link.{k}": v for k, v in flatten(LinkFaultParams()).items()}}
    parts = [HEAD,
             table("The UAV model (world and agents)", model, AGENT_DOCS),
             table("Bounds on inbound messages (world and agents)",
                   {f"bounds.{k}": v for k, v in flatten(MessageBounds()).items()}, BOUNDS_DOCS),
             table("World node (`uav_search_world world`)", world, WORLD_DOCS),
             table("Agent node (`uav_search_agent agent`, one per UAV)",
                   {k: v for k, v in agent.items() if k not in model}, AGENT_DOCS),
             table("Recorder node (`uav_search_tools record`)", flatten(RecorderParams()), RECORDER_DOCS),
             table("Live monitor (`uav_search_tools watch`)", flatten(WatchParams()), WATCH_DOCS),
             derived(WORLD_DOCS)]
    return "\n".join(parts) + "\n"


def main(argv=None):
    argparse.ArgumentParser(prog="parameters-doc", description=__doc__).parse_args(argv)
    sys.stdout.write(markdown())
    return 0


if __name__ == "__main__":
    sys.exit(main())
