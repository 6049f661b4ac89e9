"""The survey as shared tasks: who holds which lane, as one UAV knows it.

Tasks are the lanes of lanes.py, numbered in the order ``lanes.lanes`` lists
them (every UAV computes the same list). A task's value is what it would still
clear in the UAV's own fused sets (CoverPlanner: the lane's row value), never a
flag. Each UAV broadcasts its claims (task ids) with every plan, and the latest
plan step it knows of each other UAV (heard, or relayed: the time stamps of the
consensus-based bundle algorithm, which carry news of a UAV across the fleet
when it is out of range). A claim lapses when its claimer goes silent
(lost-link): ``lease`` steps in range (the observation lists it as a neighbour)
without a plan from it. A claim without news of a plan of it for ``timeout``
steps is *stale*: its claimer may be lost, or busy out of range (the relay only
carries plans within range; a big fleet is out of range most of the time). At the start every UAV is taken to hold its
racetrack share (lanes.balanced_share) until it is heard or lapses.

Allocation (``allocate``): a sequential auction in id order (the paper's
id-ordered plan chain, Sec. V: lower ids plan first and their plans reach the
higher ids before they plan), a consensus-free greedy single-item auction in
the sense of Koenig et al., "The power of sequential single-item auctions for
agent coordination" (AAAI 2006), with the conflict rule of the consensus-based
bundle algorithm (Choi, Brunet, How 2009): a task claimed by two live UAVs is
the lower id's. UAV i, knowing the live claims of the others:
  1. drops the tasks a live lower id also claims, and with ``release_spent``
     (f >= 1: the values are in its planning sets, corroboration.py) its
     *spent* tasks, flown or without value left (not pending), and never takes
     them again: flying them again clears little or nothing for itself, while
     the others, for whom the lane has value until f + 1 UAVs have flown it,
     take it as free (its residue is the mop-up's, cover.py);
  2. takes its block of the F free tasks (valued, held by no live claim): they
     are dealt one at a time to the live UAV holding the fewest tasks of work
     (valued, and with ``worth`` not a mere residue: a lane flown or cleared by
     the others still holds a few pairs, but not a lane's flight of work)
     (ties: the lowest id), and each takes, in id order, a contiguous block of
     as many as it was dealt (``free_block``). Every UAV that sees the same
     claims deals the same, so all take their blocks at once without conflict
     (the first round's cheapest-first grab by every UAV at once made the lower
     ids win each conflict: one UAV got 9 lanes, another 5, after a loss): implicit
     coordination, every UAV running the same deterministic deal on what it knows;
  3. releases its costliest pending task of work (not the one it flies) when some
     live UAV holds at least 2 fewer (a UAV that joins, or one whose lanes are all
     flown): then it does not take it back; else, while it holds work and some live
     UAV holds none, its costliest pending residue (not the one it flies; f = 0): the
     deal gives it to a UAV without work, not back to it (UAV 3 lost at 60 s: UAV 1
     flew a residue of 19 pairs after its last lane while UAV 2 was idle);
  4. with nothing of its own left to fly and no free task, or with fewer left
     than the S stale tasks (of work; any valued when idle) while the live
     others outnumber the stale ones, takes a fair share ceil(S / live UAVs) of
     them, cheapest first: a lost UAV out of everyone's range is taken over
     while the others still fly their own, and in a scattered fleet (most
     others stale) a busy one out of range is not raced for its lanes.
Claims only route the fleet; the guarantee never depends on them.
"""
import math
from typing import NamedTuple

from uav_search_agent.protocol.claims import Claims


class Allocation(NamedTuple):
    """What ``allocate`` decided: the tasks held after it, and the changes."""
    mine: tuple             # task ids held, in the order acquired
    taken: tuple            # free tasks acquired now
    dropped: tuple          # lost to a lower id, or released


class TaskBook:
    """UAV ``uav_id``'s view of the claims: the last claims heard from each other
    UAV, the latest step it is known to have planned (heard, or relayed in the
    others' ``seen``), the steps it was in range since last heard, and its own."""

    def __init__(self, uav_id, lease_steps, timeout_steps):
        """``lease_steps``: steps in range without a plan after which a claimer's claims
        lapse; ``timeout_steps``: steps without news of a plan after which they lapse."""
        self.uav_id, self.lease, self.timeout = uav_id, lease_steps, timeout_steps
        self.mine, self.claims, self.fresh, self.quiet, self.last_step = None, {}, {}, {}, {}
        self.now = 0
        self.spent = set()          # with release_spent: tasks flown or without value (rule 1)

    def prior(self, initial):
        """The prior claims {uav: task ids} (the racetrack shares) of the UAVs not heard yet, as of now."""
        if self.mine is None:
            self.mine = tuple(initial.get(self.uav_id, ()))
        for j, c in initial.items():
            if j != self.uav_id and j not in self.claims:
                self.claims[j], self.quiet[j] = frozenset(c), 0
                self.fresh[j] = max(self.fresh.get(j, self.now), self.now)

    def hear(self, sender, step, claims):
        """The Claims in ``sender``'s plan of ``step``; those of an older plan than one heard are ignored."""
        if sender == self.uav_id:
            return
        for j, s in ((sender, step),) + tuple(claims.seen):       # news of a UAV not known is not kept
            if j != self.uav_id and (j == sender or j in self.claims) and s > self.fresh.get(j, -1):
                self.fresh[j] = s
        if step < self.last_step.get(sender, -1):
            return
        self.last_step[sender] = step
        self.claims[sender], self.quiet[sender] = frozenset(claims.tasks), 0

    def tick(self, step, in_range):
        """Step ``step`` of this UAV begins, with the UAVs ``in_range`` (its observation's neighbours)."""
        self.now = step
        for j in in_range:
            if j in self.quiet:
                self.quiet[j] += 1

    def live(self):
        """{uav: claims} of the others neither silent in range nor stale (module docstring)."""
        return {j: c for j, c in self.claims.items() if self.quiet[j] <= self.lease and not self._stale(j)}

    def stale(self):
        """{uav: claims} of the others not silent in range but without news for ``timeout`` steps."""
        return {j: c for j, c in self.claims.items() if self.quiet[j] <= self.lease and self._stale(j)}

    def _stale(self, j):
        return self.now - self.fresh.get(j, self.now) > self.timeout

    def news(self):
        """The Claims this UAV sends: its tasks, and what it knows of the others' latest plans."""
        return Claims(tuple(sorted(self.mine or ())), tuple(sorted(self.fresh.items())))

    def allocate(self, valued, pending, cost, keep=None, release_spent=False, worth=None):
        """Run ``allocate`` on this book and hold its result (``spent``: rule 1)."""
        if release_spent:
            self.spent.update(t for t in self.mine if t != keep and not pending(t))
            valued = valued - self.spent
        out = allocate(self.uav_id, self.mine, self.live(), valued, pending, cost, keep, self.stale(), release_spent,
                       worth)
        self.mine = out.mine
        return out


def free_block(free, loads, uav_id):
    """The free tasks UAV ``uav_id`` takes: ``free`` (sorted) is dealt one by one to
    the least loaded of the live UAVs (``loads``: {uav: valued tasks held}; ties:
    the lowest id), and UAV j takes the j-th contiguous block of the deal (UAVs in
    id order). Every UAV with the same view deals the same: they take disjoint
    blocks at once, and neighbouring lanes (one block) lie together."""
    counts = dict.fromkeys(loads, 0)
    for _ in free:
        j = min(loads, key=lambda u: (loads[u] + counts[u], u))
        counts[j] += 1
    start = sum(counts[j] for j in counts if j < uav_id)
    return free[start:start + counts[uav_id]]


def allocate(uav_id, mine, held, valued, pending, cost, keep=None, stale=None, release_spent=False, worth=None):
    """The Allocation of UAV ``uav_id`` (module docstring). ``mine``: its tasks;
    ``held``: {uav: task ids} of the live others; ``valued``: the tasks with value
    left in its sets; ``pending(t)``: its own task t is still to fly; ``cost(t)``:
    Dubins cost of task t from where it is (the costliest is released, rule 3; the
    tasks taken are flown in the shortest Dubins tour, cover.py); ``keep``: the task
    it flies (never released); ``stale``: {uav: task ids} of the others without news
    for the timeout, taken (cheapest first, a fair share) when it has nothing else
    to fly, or fewer left than them while the live others outnumber the stale (rule 4);
    ``release_spent``: also drop the tasks held that are not ``valued`` (rule 1);
    ``worth``: the valued tasks that count as work (a residue does not: the loads
    of rules 2 and 3, the stale tasks a busy UAV takes); default: all ``valued``."""
    lower = set().union(*(c for j, c in held.items() if j < uav_id))
    dropped = [t for t in mine if t in lower or release_spent and t not in valued]
    mine = [t for t in mine if t not in dropped]
    claimed = set(mine).union(*held.values())
    stale_tasks = set().union(*(stale or {}).values()) - claimed
    free = sorted(t for t in valued if t not in claimed and t not in stale_tasks)
    work = valued if worth is None else worth
    loads = {j: len(c & work) for j, c in held.items()}
    least = min(loads.values(), default=math.inf)
    loads[uav_id] = len(work.intersection(mine))
    todo = [t for t in mine if pending(t)]
    taken = free_block(free, loads, uav_id)
    idle = not todo and not taken
    left = sorted((valued if idle else work) & stale_tasks)
    if left and (idle or len(held) > len(stale) and len(todo) + len(taken) < len(left)):
        for _ in range(math.ceil(len(left) / (1 + len(held)))):
            taken.append(min(left, key=lambda t: (cost(t), t)))
            left.remove(taken[-1])
    mine += taken
    todo += taken
    due = [t for t in todo if t in work]
    spare = [t for t in due if t != keep]
    residues = [t for t in todo if t not in work and t != keep]
    if spare and least < len(due) - 1:
        release = spare
    elif not release_spent and least == 0 < len(due):
        release = residues
    else:
        release = ()
    if release:
        t = max(release, key=lambda t: (cost(t), t))
        mine.remove(t)
        dropped.append(t)
    return Allocation(tuple(mine), tuple(taken), tuple(dropped))
