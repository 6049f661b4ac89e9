"""Certifying planner ("cover"): straight passes over the per-cone unexplored sets.

Beyond the paper (Sec. V plans h = 2 steps ahead): each UAV flies one straight
pass at a cardinal heading at a time, reached by a Dubins path and tracked by
pure pursuit (tracker.py). Its passes are first the lanes it holds (tasks.py:
the lanes of lanes.py, the geometry that sees every point from all 8 cones, are
tasks shared by a sequential auction in id order; it starts with its racetrack
share and takes over the lanes of a UAV gone silent), in the order of the
shortest Dubins tour from where it is, then those again (``refly_share``) if one
still holds value in its sets, else (f = 0) a rendezvous at the region's centre;
holding none, the passes with value left in its own sets. Along a
straight pass the seeker sees, through cone l, the ground at lateral offset e
in a fixed range of distances ahead [a_min, a_max](l, e) (the footprint
templates of raster.py), so the value of every pass of one heading (the
unexplored (cone, cell) pairs it clears) is a few shifted row sums of a raster
of Xbar_l. Passes may start and end outside the region: that is where the low
cones see its borders from.

Information used: the UAV's own sets (its observations fused with its
neighbours' estimates, eqs. 17-20), the claims in every neighbour's plan
(``hear``) and, with ``claim_plans``, the lower-id neighbours' plans
(start_state, inputs), rolled out as eq. (24) does. Its own
plan is its next ``plan_steps`` inputs. No ground truth, no central planner;
deterministic (ties: first heading E, N, W, S, then the lowest row).
"""
from dataclasses import dataclass
import math
from typing import NamedTuple

import numpy as np
import shapely

from uav_search_agent.model.dynamics import rollout
from uav_search_agent.planning import lanes
from uav_search_agent.planning.dubins import shortest
from uav_search_agent.planning.lanes import HEADINGS, NAMES
from uav_search_agent.planning.planner import Planner
from uav_search_agent.planning.tasks import TaskBook
from uav_search_agent.planning.raster import DeferredRaster, TemplateLibrary, UnexploredRaster
from uav_search_agent.planning.tracker import PathFollower, TrackingParams, ahead, route
from uav_search_agent.parameters import in_range


@dataclass(frozen=True)
class CoverParams:
    cell: float = 5.0                 # m, raster of the Xbar_l used to score passes
    recheck_steps: int = 10           # re-decide every so many steps
    refly_share: bool = True          # once the share is flown, fly it again (as the lawnmower)
    claim_plans: bool = False         # discount what lower-id neighbours' plans will see (see docs)
    end_margin: float = 10.0          # m added at both ends of a pass (raster rounding)
    lookahead_candidates: int = 12    # passes ranked with their best successor
    plan_steps: int = 64              # inputs in the shared plan (<= bounds.max_inputs, 64)
    straight_tolerance: float = 0.02  # rad and rad/s: a neighbour this straight is on a pass
    claim_lease: float = 5.0          # s in range without a plan from a UAV: its claims lapse (tasks.py)
    claim_timeout: float = 45.0       # s without news of a plan of a UAV: its claims are stale
    residue_value: int = 100          # (cone, cell) pairs: a lane clearing fewer is a residue, not work (tasks.py)

    def validate(self):
        return in_range(self, "cover.")


class CoverRaster(UnexploredRaster):
    """The UnexploredRaster (cell centres inside Xbar_l), plus, for every part of a
    changed piece, the cell of a point on that part: a sliver narrower than a cell
    still marks a cell, so the planner goes on until the exact set is empty."""

    def sync(self, tiled):
        ids = tiled.piece_ids()
        rows, cols = np.nonzero(ids != self._ids)
        super().sync(tiled)
        if not len(rows):
            return
        parts, owner = shapely.get_parts(tiled.pieces[rows, cols], return_index=True)
        if not len(parts):
            return
        keep = shapely.area(parts) > 0.0
        pts = shapely.get_coordinates(shapely.point_on_surface(parts[keep]))
        i = np.floor((pts[:, 0] - self.x0) / self.cell).astype(int).clip(0, self.nx - 1)
        j = np.floor((pts[:, 1] - self.y0) / self.cell).astype(int).clip(0, self.ny - 1)
        self.masks[rows[owner[keep]], j * self.nx + i] = True


def is_work(value, residue_value):
    """A lane that would clear ``value`` (cone, cell) pairs is work, not a residue (tasks.py)."""
    return value >= max(1, residue_value)


def work_first(held, residue_value):
    """The held unflown lanes (Pass) to tour now: those of work (is_work) if any, else all
    (a UAV that took over a lost UAV's lanes flew its residues in tour order before its
    one lane of work: UAVs 3 and 4 lost at 60 s, seed 16, 871.5 s)."""
    work = [c for c in held if is_work(c.value, residue_value)]
    return work or list(held)


def same_pass(a, b):
    """Are the Passes ``a`` and ``b`` one pass (heading, row, a lane's ends, task)?"""
    return (a.heading, a.row, a.ends, a.task) == (b.heading, b.row, b.ends, b.task)


def view(masks, k):
    """Raster (L, NY, NX) seen along heading k: rows = lateral (left positive), cols = along."""
    if k == 0:
        return masks
    if k == 1:
        return masks.transpose(0, 2, 1)[:, ::-1, :]
    if k == 2:
        return masks[:, ::-1, ::-1]
    return masks.transpose(0, 2, 1)[:, :, ::-1]


def view_to_grid(k, r, c, nx, ny):
    """Grid cell (i, j) of view cell (row r, col c) for heading k (any integers)."""
    return [(c, r), (nx - 1 - r, c), (nx - 1 - c, ny - 1 - r), (r, ny - 1 - c)][k]


def grid_to_view(k, i, j, nx, ny):
    return [(j, i), (nx - 1 - i, j), (ny - 1 - j, nx - 1 - i), (i, ny - 1 - j)][k]


def band(templates, k, altitude, min_cells):
    """[(cone, lateral e, a_min, a_max)] in cells for heading k: the (cone, lateral
    offset) pairs whose along-track extent is at least ``min_cells``."""
    di, dj, cone = templates.get(HEADINGS[k], altitude)
    along, lat = [(di, dj), (dj, -di), (-di, -dj), (-dj, di)][k]
    out = []
    for l in np.unique(cone):
        for e in np.unique(lat[cone == l]):
            a = along[(cone == l) & (lat == e)]
            if a.max() - a.min() >= min_cells:
                out.append((int(l), int(e), int(a.min()), int(a.max())))
    return out


class Pass(NamedTuple):
    """A candidate pass and its rating (CoverPlanner._rate)."""
    score: float            # value per second
    heading: int            # index into HEADINGS
    row: int                # row of the raster's view at that heading
    lateral: float          # its lateral coordinate (y for E/W, x for N/S), m
    approach: tuple         # pose (x, y, heading) ``lead_in`` before its start
    end: tuple              # (x, y)
    span: tuple             # (u0, u1), the view's columns it flies over
    value: int              # the unexplored (cone, cell) pairs it clears
    seconds: float          # Dubins approach, lead-in and pass
    ends: tuple             # a lane's (approach, end) (flown whole), or None
    task: int = None        # a lane's task id (tasks.py), or None


class LaneTask(NamedTuple):
    """A lane as a task: where it lies in the raster's views, and its ends."""
    heading: int            # index into HEADINGS
    row: int                # row of the raster's view at that heading
    lateral: float          # lateral coordinate, m
    ends: tuple             # (approach pose, end): lanes.lane_ends


class Queued(NamedTuple):
    """A predicted input: u from ``state``, whose nearest path point is ``index``."""
    input: float
    state: object
    index: int


class CoverPlanner(Planner):
    """Per UAV: the current pass (Dubins approach + straight pass), re-decided
    every ``recheck_steps`` steps while approaching, and when flown or empty."""

    def __init__(self, cones, seeker, dynamics, unexplored, geometry, params=CoverParams(),
                 tracking=TrackingParams(), index=0, count=1, library=None, fleet=None, area=None,
                 byzantine_tolerance=0):
        """fleet: the sorted UAV ids (fleet[index] is this UAV's; default 0..count-1);
        area: X_T (model/area.py) when it is not the region box, else None;
        byzantine_tolerance: f (``unexplored`` then are the planning sets, corroboration.py,
        and a lane with no value left in them is released: tasks.py, rule 1)."""
        self.params, self.tracking = params.validate(), tracking.validate()
        self.seeker, self.dynamics, self.geometry = seeker, dynamics, geometry
        self.region, self.index, self.count, self.area = unexplored.tiling.region, index, count, area
        self._deferred = DeferredRaster(CoverRaster, unexplored, params.cell, seeker)
        self.templates = (library or TemplateLibrary()).templates(seeker, cones, params.cell, 360)
        self._bands, self._lanes = {}, {}
        self.follower, self.goal, self.pass_index, self.steps = None, None, 0, 0      # goal: the Pass flown
        self.queue, self._queue_end, self.flown = [], None, set()
        self.fleet = tuple(fleet) if fleet is not None else tuple(range(count))
        self.release_spent = byzantine_tolerance > 0
        self.book = TaskBook(self.fleet[index], math.ceil(params.claim_lease / dynamics.period - 1e-9),
                             math.ceil(params.claim_timeout / dynamics.period - 1e-9))

    @property
    def raster(self):
        """The CoverRaster (None until the first state planned from)."""
        return self._deferred.raster

    def bands(self, altitude):
        key = round(float(altitude), 6)
        if key not in self._bands:
            min_cells = self.dynamics.speed * self.dynamics.period / self.params.cell
            self._bands[key] = [band(self.templates, k, altitude, min_cells) for k in range(4)]
        return self._bands[key]

    def lane_tasks(self, altitude):
        """(tasks, LaneGeometry): per task (lanes.py's lanes, in their order) its
        LaneTask; the book's prior claims are the racetrack shares (lanes.balanced_share)."""
        key = round(float(altitude), 6)
        if key not in self._lanes:
            found, geom = lanes.lanes(self.region, self.geometry, self.seeker, self.dynamics, altitude,
                                      self.tracking.margin, self.area)
            tasks = [self._task(lane, geom) for lane in found]
            self._lanes[key] = (tasks, geom)
            self.book.prior({u: [found.index(lane) for lane in lanes.balanced_share(found, n, len(self.fleet))]
                             for n, u in enumerate(self.fleet)})
        return self._lanes[key]

    def _task(self, lane, geom):
        r = self.raster
        k = NAMES.index(lane.heading)
        i = j = int(math.floor((lane.offset - (r.y0 if k in (0, 2) else r.x0)) / r.cell))
        ends = lanes.lane_ends(self.region, lane, geom, self.tracking.lead_in, self.area)
        return LaneTask(k, grid_to_view(k, i, j, r.nx, r.ny)[0], lane.offset, (ends.approach, ends.end))

    # --- tasks (tasks.py) ------------------------------------------------------------
    def hear(self, sender, step, claims):
        """The tasks.Claims in ``sender``'s plan of ``step``."""
        self.book.hear(sender, step, claims)

    def in_range(self, step, neighbours):
        """Step ``step`` begins with the UAVs ``neighbours`` in range."""
        self.book.tick(step, neighbours)

    def claims(self):
        """The tasks.Claims sent with the plan: the task ids held (none before the first plan), and the news."""
        return self.book.news()

    def _allocate(self, pose, passes, altitude):
        """Re-allocate the tasks (tasks.allocate) from ``pose``, with the value of each
        lane from ``passes`` (per heading, _passes of the current masks)."""
        tasks, _ = self.lane_tasks(altitude)
        value = [int(passes[t.heading][0][t.row]) for t in tasks]
        self.book.allocate({n for n, v in enumerate(value) if v > 0},
                           lambda n: value[n] > 0 and (tasks[n].heading, tasks[n].row) not in self.flown,
                           lambda n: shortest(pose, tasks[n].ends[0], self.tracking.turn_radius).length,
                           None if self.goal is None else self.goal.task, self.release_spent,
                           {n for n, v in enumerate(value) if is_work(v, self.params.residue_value)})

    def plan(self, state, unexplored, neighbour_plans=(), horizon=2):
        """The inputs of the next ``plan_steps`` steps along the current pass (the
        first is applied; neighbours roll the rest out to see where this UAV goes)."""
        self.steps += 1
        done = self.follower is None or self.follower.finished
        if done or self.steps % self.params.recheck_steps == 0:
            self._deferred.at(state.z).sync(unexplored)
            self._decide(state, neighbour_plans, done)
        if self.follower is None:
            return tuple(0.0 for _ in range(horizon))
        return self._queued(state)

    def _queued(self, state):
        """Predicted inputs from ``state`` on: kept from step to step (the world
        applies the first input with the same dynamics, so the prediction holds)."""
        q = self.queue
        if len(q) > 1 and q[0].state != state and q[1].state == state:
            q.pop(0)
        if not q or q[0].state != state:
            q.clear()
            s, idx = state, self.follower.index
        else:
            s, idx = self._queue_end
        while len(q) < self.params.plan_steps:
            u, nxt, idx = self.follower.advance(s, idx)
            q.append(Queued(u, s, idx))
            s = nxt
        self._queue_end = (s, idx)
        self.follower.index = q[0].index
        return tuple(e.input for e in q)

    # --- deciding ------------------------------------------------------------------
    def _decide(self, state, neighbour_plans, done):
        """Fly a pass once on it; while approaching, keep a lane of the share, and
        another pass while it keeps half of the value it was chosen for. With
        ``claim_plans``, what the lower-id neighbours will see along their plans
        (rolled out as eq. 24 does, then straight on if they end on a pass) is not
        counted."""
        masks = self._grid().copy()
        if self.params.claim_plans:
            for start, inputs in neighbour_plans:
                self._claim_plan(masks, start, inputs)
        pose = (state.x, state.y, state.heading)
        passes = [self._passes(masks, k, state.z) for k in range(len(HEADINGS))]
        self._allocate(pose, passes, state.z)
        if not done and self.goal is not None:
            if self.follower.index >= self.pass_index:      # on the pass: fly it to its end
                return
            k, row, task = self.goal.heading, self.goal.row, self.goal.task
            if task is None or task in self.book.mine or self.release_spent:    # f >= 1: the mop-up, loiter too
                if (k, row) in self.flown or passes[k][0][row] * 2 >= self.goal.value > 0 or \
                        self.release_spent and not self.goal.value:
                    return
        best = self._best(pose, passes, state.z)
        if best is None:
            self.follower, self.goal = None, None
            return
        if not done and self.goal is not None and same_pass(best, self.goal):
            return      # routed afresh from here at every re-decision, the tracker's lag could orbit its approach
        self._follow((state.x, state.y, state.heading), best)

    def _follow(self, pose, choice):
        """Fly the Pass ``choice`` from ``pose``."""
        path = route(pose, [(choice.approach, choice.end)], self.tracking)
        self.pass_index = path.starts[0]
        self.follower = PathFollower(path.points, self.dynamics, self.tracking)
        self.goal = choice
        self.queue = []

    # --- scoring -------------------------------------------------------------------
    def _grid(self):
        r = self.raster
        return r.masks.reshape(len(r.masks), r.ny, r.nx)

    def _cell_of(self, x, y):
        r = self.raster
        return int(math.floor((x - r.x0) / r.cell)), int(math.floor((y - r.y0) / r.cell))

    def _heading_index(self, s):
        tol = self.params.straight_tolerance
        if abs(s.yaw_rate) > tol:
            return None
        for k, h in enumerate(HEADINGS):
            if abs(math.remainder(s.heading - h, 2 * math.pi)) <= tol:
                return k
        return None

    def _claim_ahead(self, masks, start, k):
        """Remove what a UAV flying straight at heading k from ``start`` sees ahead."""
        r = self.raster
        vr, vc = grid_to_view(k, *self._cell_of(start.x, start.y), r.nx, r.ny)
        v = view(masks, k)
        for l, e, amin, _ in self.bands(start.z)[k]:
            if 0 <= vr + e < v.shape[1]:
                v[l, vr + e, max(0, vc + amin):] = False

    def _claim_plan(self, masks, start, inputs):
        """Remove what a neighbour's footprint sees along its rolled-out plan, and
        ahead of its last state if that is straight at a cardinal heading."""
        r = self.raster
        flat = masks.reshape(-1)
        ncell = r.nx * r.ny
        states = rollout(start, inputs, self.dynamics)
        for s in states:
            i, j = self._cell_of(s.x, s.y)
            di, dj, cone = self.templates.get(s.heading, s.z)
            ii, jj = i + di, j + dj
            ok = (ii >= 0) & (ii < r.nx) & (jj >= 0) & (jj < r.ny)
            flat[cone[ok] * ncell + jj[ok] * r.nx + ii[ok]] = False
        last = states[-1] if states else start
        k = self._heading_index(last)
        if k is not None:
            self._claim_ahead(masks, last, k)

    def _row_stats(self, v):
        count = v.sum(axis=2)
        first = np.where(count > 0, np.argmax(v, axis=2), 10 ** 6)
        last = np.where(count > 0, v.shape[2] - 1 - np.argmax(v[:, :, ::-1], axis=2), -10 ** 6)
        return count, first, last

    def _passes(self, masks, k, altitude):
        """Per UAV row c of view k: (value, u0, u1). A cell at col a is seen through
        (l, e) from UAV cols [a - a_max, a - a_min]; the UAV, sampling every V T
        (s cols), sees it if it flies straight over s cols of that window, so the
        pass u0 = min (a - a_min) - s .. u1 = max(max (a - a_max) + s, u0 + s) sees
        every unexplored cell its band meets (up to the raster's rounding)."""
        v = view(masks, k)
        count, first, last = self._row_stats(v)
        rows = v.shape[1]
        s = int(math.ceil(self.dynamics.speed * self.dynamics.period / self.params.cell))
        value = np.zeros(rows, dtype=np.int64)
        u0 = np.full(rows, 10 ** 6)
        u1 = np.full(rows, -10 ** 6)
        for l, e, amin, amax in self.bands(altitude)[k]:
            lo, hi = max(0, -e), min(rows, rows - e)        # rows c with c + e inside
            if lo >= hi:
                continue
            c, src = slice(lo, hi), slice(lo + e, hi + e)
            value[c] += count[l, src]
            u0[c] = np.minimum(u0[c], first[l, src] - amin - s)
            u1[c] = np.maximum(u1[c], last[l, src] - amax + s)
        return value, u0, np.maximum(u1, u0 + s)

    def _along(self, k, col):
        """World along-track coordinate (x for E/W, y for N/S) of view column ``col``."""
        r = self.raster
        i, j = view_to_grid(k, 0, col, r.nx, r.ny)
        return r.x0 + (i + 0.5) * r.cell if k in (0, 2) else r.y0 + (j + 0.5) * r.cell

    def _lateral(self, k, row):
        """World lateral coordinate (y for E/W, x for N/S) of view row ``row``."""
        r = self.raster
        i, j = view_to_grid(k, row, 0, r.nx, r.ny)
        return r.y0 + (j + 0.5) * r.cell if k in (0, 2) else r.x0 + (i + 0.5) * r.cell

    def _pass_pose(self, k, lat, col):
        a = self._along(k, col)
        return (a, lat) if k in (0, 2) else (lat, a)

    def _candidates(self, k, altitude):
        """[(row, lateral coordinate)]: the lanes, or every row (the mop-up) when none has value."""
        return [(row, self._lateral(k, row)) for row in range(view(self._grid(), k).shape[1])]

    def _rate(self, pose, k, row, lat, value, u0, u1, ends=None, task=None):
        """The Pass of view row ``row`` at heading k, flown from ``pose``: score =
        value per second of flight (Dubins approach, lead-in, pass). A lane is
        flown whole (``ends``: its approach pose and end, lanes.lane_ends);
        another row from u0 to u1, widened by ``end_margin``."""
        p, h = self.params, HEADINGS[k]
        if ends is None:
            m = int(math.ceil(p.end_margin / p.cell))
            a, b = self._pass_pose(k, lat, u0 - m), self._pass_pose(k, lat, u1 + m)
            approach = ahead(a, h, -self.tracking.lead_in)
            u0, u1 = u0 - m, u1 + m
        else:
            approach, b = ends
        flight = shortest(pose, approach, self.tracking.turn_radius).length + math.dist(approach[:2], b)
        t = flight / self.dynamics.speed
        return Pass(value / t, k, row, lat, approach, b, (u0, u1), value, t, ends, task)

    def _rerate(self, pose, choice):
        """The Pass ``choice`` rated again from ``pose`` (a row's span, already
        widened by ``end_margin``, is widened once more)."""
        return self._rate(pose, choice.heading, choice.row, choice.lateral, choice.value, *choice.span, choice.ends,
                          choice.task)

    def _exit_pose(self, choice):
        return ahead(choice.end, HEADINGS[choice.heading], self.tracking.lookahead)

    def _best(self, pose, passes, altitude):
        """The next pass: while this UAV holds lanes (tasks.py) it has not flown, the
        first of them in the order of the shortest Dubins tour (as the lawnmower
        orders its block), its lanes of work before its residues (work_first, f = 0); once
        all are flown, those again if one has value left in its sets (``refly_share``:
        flying them keeps the UAV where its neighbours fly, so their estimates reach it),
        and with none the rendezvous at the centre (f = 0), else the best of the lanes
        with value left, then of every row, by value per second of the pass and of
        the best pass after it (two-pass look-ahead)."""
        tasks, _ = self.lane_tasks(altitude)
        held = set(self.book.mine)
        mine, found = [], []
        for n in sorted(range(len(tasks)), key=lambda n: tasks[n].heading):     # by heading, E N W S
            t, (value, u0, u1) = tasks[n], passes[tasks[n].heading]
            own_lane = n in held and (t.heading, t.row) not in self.flown
            if value[t.row] > 0 or own_lane:
                c = self._rate(pose, t.heading, t.row, t.lateral, int(value[t.row]), int(u0[t.row]),
                               int(u1[t.row]), t.ends, n)
                (mine if own_lane else found).append(c)
        if not mine and held and self.params.refly_share and not self.release_spent and all(
                (tasks[n].heading, tasks[n].row) in self.flown for n in held):
            if not any(passes[tasks[n].heading][0][tasks[n].row] for n in held):
                return self._rendezvous(pose)
            self.flown.clear()
            return self._best(pose, passes, altitude)
        if mine:
            if not self.release_spent:          # f >= 1 releases its spent lanes instead (tasks.py, rule 1)
                mine = work_first(mine, self.params.residue_value)
            jobs = [lanes.Job(c.approach, self._exit_pose(c)) for c in mine]
            first = mine[lanes.best_order(pose, jobs, self.tracking.turn_radius)[0]]
            self.flown.add((first.heading, first.row))
            return first
        if not found:
            for k in range(len(HEADINGS)):
                value, u0, u1 = passes[k]
                found.extend(self._rate(pose, k, row, lat, int(value[row]), int(u0[row]), int(u1[row]))
                             for row, lat in self._candidates(k, altitude) if value[row] > 0)
        if found:
            return self._with_next(found)
        return self._loiter(pose, tasks) if self.release_spent else None

    def _rendezvous(self, pose):
        """A short pass of no value through the region's centre, at the heading reached
        soonest: a UAV whose lanes hold nothing more waits there, within d^c of most of the
        region, for the news of the last lanes (UAV 3 lost at 60 s, seeds 1-30: 317.6 s
        against 324.6 s reflying its share far from the others)."""
        r = self.raster
        x0, y0, x1, y1 = self.region
        i, j = self._cell_of((x0 + x1) / 2, (y0 + y1) / 2)
        views = [(k, *grid_to_view(k, i, j, r.nx, r.ny)) for k in range(len(HEADINGS))]
        return min((self._rate(pose, k, row, self._lateral(k, row), 0, col, col) for k, row, col in views),
                   key=lambda c: c.seconds)        # ties: the first heading, E N W S

    def _loiter(self, pose, tasks):
        """With f >= 1 and nothing left that its own flying clears: the nearest lane
        (Dubins), so that it stays where the others fly and their records reach it
        (the ground it cleared counts once f others' clears cover it too)."""
        radius = self.tracking.turn_radius
        n = min(range(len(tasks)), key=lambda n: (shortest(pose, tasks[n].ends[0], radius).length, n))
        t = tasks[n]
        return self._rate(pose, t.heading, t.row, t.lateral, 0, 0, 0, t.ends, n)

    def _with_next(self, found):
        """The candidate A maximising (v_A + v_B) / (t_A + t_B from A's end), over the
        best few by value per second; ties: enumeration order."""
        p = self.params
        top = sorted(range(len(found)), key=lambda n: -found[n].score)[:p.lookahead_candidates]
        best, best_score = None, -1.0
        for n in top:
            a = found[n]
            end = self._exit_pose(a)
            score = a.score
            for m in top:
                if m == n or (found[m].heading, found[m].row) == (a.heading, a.row):
                    continue
                b = self._rerate(end, found[m])
                score = max(score, (a.value + b.value) / (a.seconds + b.seconds))
            if score > best_score:
                best, best_score = a, score
        return best
