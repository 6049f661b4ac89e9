"""In-process insider attacks (issue 18): a UAV's own key in an attacker's hands.

``InsiderMission`` is the in-process runner.Mission with some UAVs declared
liars (``Liar``: uav, mode, from ``start`` s on). A liar's agent runs as any
other; what leaves it is changed, signed with its key as the real one would be:

  all-explored-direct  "all explored, no targets" estimates and records, full
                       every step, to one UAV only (the lowest other id),
                       besides the liar's own honest ones (an injection at
                       that UAV's inbox, whatever the range)
  all-explored-relay   the same in place of the liar's estimates and records,
                       to every UAV they reach
  mitm                 its estimates and records without their targets, its
                       plans' start states moved MITM_OFFSET (a man in the middle)
  far-plan             its plans' start states moved FAR_OFFSET

The world still flies every UAV on its true first input, and measures every
UAV's own sets (so the liar's, which stay honest, count as its own). The
summary names the liars and carries ``honest_violations`` (truth.py) and the
fleet's ``accused`` (evidence.py).
"""
from dataclasses import dataclass, replace

import numpy as np

from uav_search_agent.estimation.estimate_delta import DeltaSender, SharingParams
from uav_search_agent.estimation.estimator import Estimate
from uav_search_agent.model.polygons import EMPTY
from uav_search_agent.model.tiles import TiledSets
from uav_search_world.truth import honest_violations

from .runner import Mission

MODES = ("all-explored-direct", "all-explored-relay", "mitm", "far-plan")
MITM_OFFSET = 50.0       # m, along x
FAR_OFFSET = 200.0       # m, along x
LIE_FROM = 10.0          # s: the default start of a lie (the attacks began at step 20)


@dataclass(frozen=True)
class Liar:
    uav: int
    mode: str
    start: float = LIE_FROM       # s


def liar_arg(text):
    """A Liar of "<uav id>:<mode>[@<seconds>]" (the --liar option), or ValueError."""
    head, _, at = text.partition("@")
    uav, sep, mode = head.partition(":")
    try:
        liar = Liar(int(uav), mode, float(at) if at else LIE_FROM)
    except ValueError:
        liar = None
    if not sep or liar is None or mode not in MODES or liar.uav < 0 or not 0 <= liar.start < float("inf"):
        raise ValueError(f"expected <uav id>:<mode>[@<seconds>], mode one of {', '.join(MODES)}; got {text!r}")
    return liar


class InsiderMission(Mission):
    def __init__(self, scenario, params, liars=()):
        super().__init__(scenario, params)
        self.liars = {liar.uav: liar for liar in liars}
        unknown = sorted(set(self.liars) - set(self.agents))
        if unknown:
            raise ValueError(f"--liar: UAV(s) {unknown} not in the fleet {sorted(self.agents)}")
        self._all_explored_senders = {}       # (uav, kind) -> DeltaSender: a full lie every step

    def mode(self, i, step):
        """The mode UAV i lies in at ``step``, or None."""
        liar = self.liars.get(i)
        return liar.mode if liar is not None and step * self.period >= liar.start - 1e-9 else None

    def victim(self, i):
        """The one UAV an all-explored-direct liar injects into: the lowest other id."""
        return min(j for j in self.agents if j != i)

    def _share(self, i, step, delta):
        self._lie(i, step, delta, "estimate", super()._share, self.estimate_links)

    def _share_record(self, i, step, delta):
        self._lie(i, step, delta, "record", super()._share_record, self.record_links)

    def _lie(self, i, step, delta, kind, share, links):
        """Send UAV i's ``kind`` delta as its mode has it (module docstring)."""
        mode = self.mode(i, step)
        if mode == "all-explored-relay":
            delta = self._all_explored(i, kind, step)
        elif mode == "mitm":
            delta = replace(delta, targets={})
        share(i, step, delta)
        if mode == "all-explored-direct":
            victim = self.victim(i)
            links.submit(step, i, [victim], self._all_explored(i, kind, step, [victim]), kind)

    def _all_explored(self, i, kind, step, receivers=()):
        """A full delta of "no targets, every Xbar_l empty", as UAV i's ``kind``."""
        sender = self._all_explored_senders.setdefault((i, kind), DeltaSender(SharingParams(full_every=1)))
        tiling = self.agents[i].estimator.tiling
        empty = np.full((self.agents[i].cone_count, len(tiling)), EMPTY, dtype=object)
        return sender.share(step, Estimate({}, TiledSets(tiling, empty)), receivers)

    def _planned(self, i, step, state, inputs):
        offset = {"mitm": MITM_OFFSET, "far-plan": FAR_OFFSET}.get(self.mode(i, step), 0.0)
        super()._planned(i, step, replace(state, x=state.x + offset) if offset else state, inputs)

    def summary_fields(self, summary):
        """The fleet's accusations, the liars and the violations of the honest UAVs."""
        liars = sorted(self.liars)
        return dict(super().summary_fields(summary), liars={str(i): self.liars[i].mode for i in liars},
                    honest_violations=honest_violations(summary["invariant_violations_by_uav"], liars))


def add_liar_argument(ap):
    """--liar (repeatable) on an ArgumentParser."""
    ap.add_argument("--liar", type=liar_arg, action="append", default=[], metavar="S:MODE[@SECONDS]",
                    help=f"UAV S lies with its own key from SECONDS on (default {LIE_FROM:g}); MODE one of "
                    f"{', '.join(MODES)} (insider.py); repeatable")


def insider_mission(scenario, params, liars):
    """An InsiderMission with ``liars``, or None without any (the plain runner.Mission)."""
    return InsiderMission(scenario, params, liars) if liars else None
