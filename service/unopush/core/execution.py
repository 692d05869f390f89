"""Per-tick execution of one push control (paper Alg. 2 "Execute" and Alg. 5), a pure state machine.

Phases of one control:

* ``reposition`` (normal execution only): leave the virtual circle's inside radially, travel along
  the circle of radius R to P = R(cos a, sin a), never through the object.
* ``approach``: move along the push direction from P (or from P' when smoothened) until the object
  moves (translation > onset_translation_m or rotation > onset_rotation_rad since the approach
  began); give up after ``max_approach_m`` (outcome ``touched=False``: not data).
* ``push``: push ``push_distance_m`` further along the line, measured from the pusher's position at
  the last observation before motion was seen (so observation latency does not shorten d).
* ``done``: the outcome (u, pose before/after, body-frame motion g) is returned once.

Smoothened execution (Alg. 5): if ``smoothed_start`` gives P' and P' is within ``max_hop_m`` of the
pusher, skip the reposition and push from P' along the new direction (then as above).

Hull hop (deviation, docs/algorithm.md): the pusher positions seen while pushing, in the body frame,
outline the object (``unopush.core.contact_hull``). Once their hull covers the sectors involved, a
control starts ``standoff_m`` before the point where its push line enters the hull, reached in the
``hop`` phase at travel speed on a short route around the hull grown by ``hull_margin_m`` (or
straight when that does not enter the hull): no reposition on the clearance circle, no long slow
approach, and no hop that cuts through the object. A reposition that still happens starts its
approach at that point too.

Each tick returns a table-frame path for the pusher: the route trimmed to about one tick of
travel plus ``lead_m``, so the pusher does not stop between ticks when the next path is late.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from unopush.core.contact_hull import ContactHull, line_entries, line_entry, swept_contact
from unopush.core.controls import (
    VIRTUAL_RADIUS_M,
    body_to_table_dir,
    body_to_table_point,
    circle_entry_s,
    push_direction,
    smoothed_start,
    start_point,
    table_to_body_point,
)
from unopush.core.onset_points import OnsetHit, OnsetPoints
from unopush.core.se2 import relative_xyt, wrap_angle
from unopush.core.workspace import EXECUTION_MARGIN_M, Workspace

# Alg. 5's smoothening threshold on ||u_prev - u|| (rad); the MPC's switch cost uses the same test
SMOOTHING_SIGMA_RAD = 0.3
# a hull hop that stays within HOP_SETTLE_M of its end for HOP_SETTLE_TICKS ticks without getting
# HOP_PROGRESS_M nearer has arrived (a perception run once hovered 1.05 mm off its end for 200 ticks)
HOP_SETTLE_M = 0.003
HOP_SETTLE_TICKS = 3
HOP_PROGRESS_M = 1e-4
# a hull hop whose pusher moved less than HOP_STILL_M (or came back within it of where it was two ticks
# before) in each of HOP_SETTLE_TICKS ticks skips its first route point (behind the pusher: the paths
# went back to it)
HOP_STILL_M = 0.0005
# the fast approach also runs on to the first motion onset seen before near the push line (within
# ONSET_LINE_M of it) when that lies ONSET_DEEPER_M deep in the contact hull: a non-convex object's
# concave faces sit inside the hull of its contacts (a random T-shape spent 283 of its 600 s
# approaching them at pushing speed, 18 ticks a push)
ONSET_LINE_M = 0.003
ONSET_DEEPER_M = 0.01
# ... or, with fast_approach_same_line, when a push along the same line (directions this close) met it
ONSET_SAME_LINE_RAD = 0.1
# a reposition pusher this close to the route's last leg (the arc's end in to a line start inside the
# reposition circle) goes straight on to that start
FINAL_LEG_TOL_M = 0.002


@dataclass(frozen=True)
class ExecutionConfig:
    """Execution settings (m, m/s, s, rad).

    push_distance_m: d, the push length after motion onset (total per control, not per tick;
    5 mm as in the set-up notes = two 20 Hz ticks at 50 mm/s; a control is then about 5 mm of motion).
    """

    virtual_radius_m: float = VIRTUAL_RADIUS_M
    push_distance_m: float = 0.005
    speed_mps: float = 0.05  # pushing speed
    travel_speed_mps: float = 0.1  # repositioning speed (no contact; the endpoint's limit)
    tick_s: float = 0.05  # 20 Hz
    onset_translation_m: float = 0.0003
    onset_rotation_rad: float = 0.003
    max_approach_m: float = 0.12  # travel along the push line without motion before giving up
    sigma: float = SMOOTHING_SIGMA_RAD  # Alg. 5 threshold on ||u_prev - u|| (rad); also the MPC's switch test
    max_hop_m: float = 0.02  # smoothen only if P' is this close to the pusher
    lead_m: float = 0.0005  # extra path beyond one tick of travel
    arrive_tol_m: float = 0.001  # "at P"
    done_tol_m: float = 0.0003  # push length tolerance
    arc_step_rad: float = 0.05  # spacing of the points of a reposition arc
    clearance_m: float = 0.03  # reposition radius = min(R, largest contact radius seen + this)
    workspace: Workspace | None = None  # where the pusher can go (the endpoint's); None: unbounded
    workspace_margin_m: float = EXECUTION_MARGIN_M  # keep pusher targets this far inside the workspace
    max_reposition_ticks: int = 200  # a reposition that never arrives ends the control as a miss
    # an approach and push that take this long (the pusher held at the workspace edge, its line blocked)
    # end the control: a miss before motion onset, a push after it (the 0.12 m approach takes 48 ticks)
    max_line_ticks: int = 200
    # hull hop (deviation): start pushes standoff_m before the contact hull, reached around the hull
    # grown by hull_margin_m; the hull must cover every hull_bin_rad sector involved, with at least
    # hull_min_points points; a hop during which the object moves more than hull_touch_m (a part the
    # hull missed) adds that contact and re-plans, hull_touches times, then falls back to a reposition
    hull_hop: bool = True
    standoff_m: float = 0.004
    hull_margin_m: float = 0.005
    hull_bin_rad: float = 0.2
    hull_min_points: int = 8
    hull_touch_m: float = 0.001
    hull_touches: int = 2
    # approach at travel speed until standoff_m outside the largest contact radius seen (deviation)
    fast_approach: bool = True
    # a concave face met before along the same push line (ONSET_SAME_LINE_RAD), ONSET_DEEPER_M or more past
    # the line's entry into the hull: the fast approach runs on to a slow tick and standoff_m before it
    # when that push's free approach was at least as long as this one's, and a pusher still in the face's
    # pocket backs off along the line to there instead of hopping out round the hull (_pocket_start);
    # False: the fast approach runs on only to onsets ONSET_DEEPER_M deep inside the hull. A convex object
    # that stays flat never meets the condition (its onsets lie at the hull's entry)
    fast_approach_same_line: bool = True
    # with a hull: try the paper's smoothened start (Alg. 5, slide along the surface in contact) before a
    # hull hop when the change of control allows it (deviation under test; False: hop first)
    smoothed_before_hop: bool = False
    # a hull hop may also start before an untouched part of the outline (its extension across a gap,
    # which bounds a convex object), instead of going out to the clearance circle (measured worse, off:
    # docs/algorithm.md, "Faster travel, and hops that start before untouched parts")
    hull_untouched_entries: bool = False
    # a reposition during which the object moves more than hull_touch_m learns that contact (clearance
    # circle and hull) and routes round it from there
    reposition_learns_touch: bool = True

    @cached_property
    def allowed_workspace(self) -> Workspace | None:
        """Where pusher targets may lie: the workspace inset by ``workspace_margin_m`` (None: anywhere).
        Computed once per config: the executor asks it for every point of a reposition arc."""
        return None if self.workspace is None else self.workspace.inset(self.workspace_margin_m)


@dataclass
class PushOutcome:
    """Result of one control: u (rad); poses (m, m, rad); g = to_xyt(X_before^-1 X_after)."""

    u: np.ndarray
    pose_before: np.ndarray
    pose_after: np.ndarray
    motion: np.ndarray
    touched: bool
    smoothed: bool = False  # started without a reposition (Alg. 5 or a hull hop)
    hopped: bool = False    # started by a hull hop


@dataclass
class ExecStep:
    """What the pusher should do until the next tick: follow ``path`` (K, 2) at ``speed_mps``."""

    path: np.ndarray
    speed_mps: float
    phase: str
    finished: PushOutcome | None = None


def _trim(start: np.ndarray, points: list[np.ndarray], length: float) -> np.ndarray:
    """The polyline start -> points cut after ``length`` metres (start excluded from the result)."""
    out, cur, left = [], start, length
    for p in points:
        seg = float(np.hypot(*(p - cur)))
        if seg >= left:
            out.append(cur + (p - cur) * (left / seg if seg > 0 else 0.0))
            return np.array(out)
        out.append(p)
        left -= seg
        cur = p
    return np.array(out) if out else start[None].copy()


def _inside(cfg: ExecutionConfig, p: np.ndarray) -> bool:
    allowed = cfg.allowed_workspace
    return True if allowed is None else allowed.contains(p[0], p[1])


def _clamp(cfg: ExecutionConfig, p: np.ndarray) -> np.ndarray:
    allowed = cfg.allowed_workspace
    return p if allowed is None else allowed.clamp(p)


def _enter_workspace(cfg: ExecutionConfig, start: np.ndarray, direction: np.ndarray, max_s: float) -> np.ndarray:
    """The first point of the ray ``start + s * direction`` (0 <= s <= max_s) inside the workspace:
    near its edges the approach begins further in along the push line instead of at an unreachable P.
    ``start`` itself when it is inside, or when the ray never enters (left to the miss/timeout logic)."""
    if _inside(cfg, start):
        return start
    entry = cfg.allowed_workspace.ray_entry(start, direction, max_s)
    return start if entry is None else entry


def _met_along(onset: OnsetHit, d: np.ndarray) -> bool:
    """Whether ``onset`` was met by a push in direction ``d`` (within ONSET_SAME_LINE_RAD) whose pusher
    came along without motion before it (that stretch of its line is known to be free)."""
    return bool(np.isfinite(onset.free_m)) and float(onset.direction @ d) >= math.cos(ONSET_SAME_LINE_RAD)


def _met_on_this_line(onset: OnsetHit, d: np.ndarray) -> bool:
    """Whether an onset ``onset.s`` ahead on a push line of direction ``d`` was met by a push along the
    same line (``_met_along``) whose pusher came at least as far without motion: this line's whole
    stretch to it is known to be free. Pushes from another side (the far side of the object) and
    shorter approaches (a part before their start may lie on this line) do not count."""
    return _met_along(onset, d) and onset.s <= onset.free_m + ONSET_LINE_M


class PushExecutor:
    """Runs one control at a time: ``start(...)`` then ``tick(...)`` every loop period."""

    def __init__(self, cfg: ExecutionConfig | None = None):
        self.cfg = cfg or ExecutionConfig()
        self.phase = "done"
        self.u: np.ndarray | None = None
        self.contact_radius_max = 0.0  # largest pusher-centre distance at motion onset seen (m)
        self.touch_radius_max = 0.0  # farthest reposition touch on or outside the clearance circle (m)
        c = self.cfg
        self.hull = ContactHull(c.hull_bin_rad, c.hull_min_points)  # body-frame pusher positions in contact
        self.hopped = False
        self._onset_point: np.ndarray | None = None  # the onset tick's pusher position, until the motion holds
        self._onset_undo = 0.0  # contact_radius_max before the onset
        self.onsets = OnsetPoints()  # body-frame pusher positions at every motion onset that held
        self.onset_flickers = 0  # onsets undone because the pose came back
        self._last_pusher: np.ndarray | None = None  # the pusher at the latest tick (table frame)
        self._prev_pusher: np.ndarray | None = None  # ... and at the tick before (a touch's swept segment)

    def abandon(self) -> None:
        """Drop the current control without an outcome (the caller moved the pusher elsewhere)."""
        self.phase = "done"
        self._onset_point = None

    def forget_contacts(self) -> None:
        """Reposition on the full virtual circle again (the contacts seen may have been wrong, e.g. a
        pusher working beside the object): the next normal execution starts at P = R(cos a, sin a)."""
        self.contact_radius_max = self.touch_radius_max = 0.0
        self.hull = ContactHull(self.cfg.hull_bin_rad, self.cfg.hull_min_points)
        self.onsets = OnsetPoints()

    def clear_radius(self) -> float:
        """Radius (m) of the circle the pusher travels on when repositioning: the virtual circle R,
        or less once contacts were seen (largest contact radius + ``clearance_m``)."""
        c = self.cfg
        if self.contact_radius_max <= 0.0:
            return c.virtual_radius_m
        return min(c.virtual_radius_m, self.contact_radius_max + c.clearance_m)

    def _line_s(self, r: float) -> float:
        """Where (m along the push line from P, the control's point on the virtual circle) the line first
        meets the circle of radius ``r``: 0 (P) when that is the virtual circle or the line misses it."""
        R = self.cfg.virtual_radius_m
        if r == R:
            return 0.0
        s = float(circle_entry_s(float(start_point(self.u, R) @ push_direction(self.u)), R * R - r * r))
        return 0.0 if math.isnan(s) else s

    def _line_start(self) -> np.ndarray:
        """Body-frame start of a normal execution: the point of the push line through P on the
        reposition circle (``reposition_radius()``). That is ``clear_radius()`` (P itself when that is
        R), or after a reposition touch beyond the clearance circle the wider circle: a start on the
        clearance circle could lie on the part touched there, and the approach to it dragged the object
        (a random T-shape, 20 mm in 200 ticks)."""
        R = self.cfg.virtual_radius_m
        return start_point(self.u, R) + push_direction(self.u) * self._line_s(self.reposition_radius())

    def _line_extra_m(self) -> float:
        """How much longer (m) the approach from ``_line_start`` is than from the clearance circle's
        start: the approach's limit ``max_approach_m`` counts from the latter."""
        return max(self._line_s(self.clear_radius()) - self._line_s(self.reposition_radius()), 0.0)

    def _hop_goal(self) -> np.ndarray:
        """Body-frame start of a hull hop's approach: ``standoff_m`` before the push line of ``self.u``
        enters the hull's outline if the hull covers that entry, else the normal line start on the
        clearance circle (``_line_start``)."""
        c = self.cfg
        d = push_direction(self.u)
        entry = self.hull.entry(start_point(self.u, c.virtual_radius_m), d, touched_only=not c.hull_untouched_entries)
        if entry is None or not self.hull.covered(math.atan2(entry[1], entry[0]), 0.0):
            self.hop_contact_s = None
            return self._line_start()
        self.hop_contact_s = c.standoff_m
        return entry - d * c.standoff_m

    def _hop_route(self, pose: np.ndarray, pusher: np.ndarray, goal_body: np.ndarray) -> list[np.ndarray] | None:
        """Body-frame route from the pusher to ``goal_body``: straight when the segment stays outside
        the hull over covered sectors, else round the hull (``ContactHull.route``, the clearance circle
        over sectors the hull does not cover); None when a point lies outside the workspace."""
        c = self.cfg
        a = table_to_body_point(pose, pusher)
        dphi = float(wrap_angle(math.atan2(goal_body[1], goal_body[0]) - math.atan2(a[1], a[0])))
        if self.hull.clear_segment(a, goal_body) and self.hull.covered(math.atan2(a[1], a[0]), dphi):
            body = [np.asarray(goal_body, float)]
        else:
            body = self.hull.route(a, goal_body, c.hull_margin_m, c.arc_step_rad)
        return body if all(_inside(c, body_to_table_point(pose, q)) for q in body) else None

    def _can_hop(self) -> bool:
        """Hull hops need the option, a usable hull and a contact radius (none after a reset of the
        contacts: the first control then goes round the virtual circle)."""
        if not (self.cfg.hull_hop and self.contact_radius_max > 0.0 and self.hull.usable()):
            return False
        self.hull.cap_m = self.clear_radius()  # the outline reaches at most the clearance circle
        return True

    def reachable(self, U: np.ndarray, pose) -> np.ndarray:
        """``(n,)`` False for controls ``U (n, 2)`` whose push needs the pusher outside the workspace at
        ``pose``: where their push line is expected to meet the object (the contact hull's entry, else
        the largest contact radius seen, else P) or ``standoff_m`` before that lies outside it. All True
        without a workspace. The MPC penalises the others (``MPCConfig.unreachable_cost_m``)."""
        c = self.cfg
        U = np.asarray(U, dtype=float).reshape(-1, 2)
        if c.allowed_workspace is None:
            return np.ones(len(U), bool)
        R = c.virtual_radius_m
        P, d = start_point(U, R), push_direction(U)
        if self._can_hop():
            s, hit = line_entries(self.hull.outline, P, d)
        else:  # |P + s d| = r_contact, first crossing (P itself when nothing was touched)
            r = self.contact_radius_max if self.contact_radius_max > 0 else R
            s = circle_entry_s((P * d).sum(1), R * R - r * r)
            hit = ~np.isnan(s)
        s = np.where(hit, s, 0.0)
        contact, start = P + d * s[:, None], P + d * np.maximum(s - c.standoff_m, 0.0)[:, None]
        pts = body_to_table_point(np.asarray(pose, float), np.concatenate([contact, start]))
        inside = c.allowed_workspace.contains_points(pts)
        return inside[:len(U)] & inside[len(U):]

    def reach_footprint(self) -> tuple[np.ndarray, Workspace] | None:
        """The contact hull's vertices (body frame, the pusher-centre positions seen in contact) and
        the allowed workspace, for the MPC's ``reach_cost_weight``; None without a workspace or
        before the hull is usable (too few contacts to say where the object is)."""
        allowed = self.cfg.allowed_workspace
        if allowed is None or not self.hull.usable():
            return None
        return self.hull.vertices, allowed

    @property
    def busy(self) -> bool:
        return self.phase != "done"

    def start(self, u, object_pose, pusher_xy, u_prev=None) -> bool:
        """Begin executing control ``u``; returns True if the execution is smoothened."""
        c = self.cfg
        self.u = np.asarray(u, dtype=float).copy()
        pose = np.asarray(object_pose, dtype=float)
        pusher = np.asarray(pusher_xy, dtype=float)
        self.pose_before = pose.copy()
        self.last_unmoved_s = 0.0
        self.smoothed = self.hopped = False
        if c.smoothed_before_hop and u_prev is not None and self._smoothed_start(pose, pusher, u_prev):
            return True
        pocket = self._pocket_start(pose, pusher) if c.fast_approach_same_line and self._can_hop() else None
        if pocket is not None:
            self.hop_contact_s = self._pocket_margin_m
            if self._continue_from(pose, pusher, pocket):
                return True
            goal, route = pocket, [pocket]  # straight back along the line, within its free stretch
        else:
            goal = self._hop_goal() if self._can_hop() else None
            if goal is not None and self.hop_contact_s is not None and self._continue_from(pose, pusher, goal):
                return True
            route = None if goal is None else self._hop_route(pose, pusher, goal)
        if route is not None:
            self.hop_goal, self.hop_route, self.hop_ticks, self.hop_touches = goal, route, 0, 0
            self.hop_nearest_m, self.hop_not_nearer = math.inf, 0
            self.hop_last_pusher, self.hop_before_pusher, self.hop_still = None, None, 0
            self.phase, self.smoothed, self.hopped = "hop", True, True
            return True
        if u_prev is not None and self._smoothed_start(pose, pusher, u_prev):
            return True
        self.phase = "reposition"
        self.reposition_ticks = 0
        return False

    def _smoothed_start(self, pose: np.ndarray, pusher: np.ndarray, u_prev) -> bool:
        """Alg. 5: begin the push line at P' (the pusher's distance, the new angle) when ``u`` is within
        sigma of ``u_prev`` and P' within ``max_hop_m`` of the pusher."""
        c = self.cfg
        r = float(np.hypot(*(pusher - pose[:2])))
        p_body = smoothed_start(u_prev, self.u, r, c.virtual_radius_m, c.sigma)
        if p_body is None:
            return False
        p_tab = body_to_table_point(pose, p_body)
        if np.hypot(*(p_tab - pusher)) > c.max_hop_m:
            return False
        self._begin_line(pose, p_tab)
        self.smoothed = True
        return True

    def _continue_from(self, pose: np.ndarray, pusher: np.ndarray, goal_body: np.ndarray) -> bool:
        """The pusher already lies on the new push line between the hop's goal and the expected
        contact (the same push again, or nearly): push on from where it is, no hop and no back-off."""
        c = self.cfg
        d = push_direction(self.u)
        rel = table_to_body_point(pose, pusher) - goal_body
        along = float(rel @ d)
        if abs(float(rel @ np.array([-d[1], d[0]]))) > c.arrive_tol_m or not -c.arrive_tol_m <= along <= c.standoff_m:
            return False
        self._begin_line(pose, pusher.copy(), max(c.standoff_m - along, 0.0))
        self.smoothed = self.hopped = True
        return True

    def _begin_line(self, pose: np.ndarray, line_start: np.ndarray, contact_s: float | None = None,
                    extra_m: float = 0.0) -> None:
        """Start the approach along the push line from ``line_start`` (table frame); ``contact_s`` (m)
        where along it the object is expected (a hull hop's standoff), None if unknown; ``extra_m`` (m)
        added to the approach's limit (a start before the clearance circle's, ``_line_extra_m``)."""
        self.line_start = np.asarray(line_start, dtype=float)
        self.approach_limit_m = self.cfg.max_approach_m + extra_m
        self.line_dir = body_to_table_dir(pose, push_direction(self.u))
        self.pose_before = pose.copy()
        self.last_unmoved_s = 0.0
        self.line_ticks = 0
        self.contact_s = contact_s
        self.phase = "approach"
        self._onset_point = None
        self.fast_s = self._fast_approach_s(pose)

    def _push_from(self) -> float:
        """Where (m along the line) the push distance d is counted from: the last position seen without
        motion (the onset is seen a tick late); after a hull hop the expected contact if that lies
        between it and the position where motion was seen (d is then about the object's motion)."""
        if self.contact_s is None:
            return self.last_unmoved_s
        return min(max(self.contact_s, self.last_unmoved_s), self.onset_s)

    def _fast_approach_s(self, pose: np.ndarray) -> float:
        """How far (m) the approach may go at travel speed: to ``standoff_m`` outside the largest contact
        radius seen (no part of the object touched so far lies beyond it), 0 without contacts or with
        ``fast_approach`` off; or, when the first earlier onset on this line lies ``ONSET_DEEPER_M`` deep
        in the contact hull (a concave face) or, with ``fast_approach_same_line``, was met along this line
        ``ONSET_DEEPER_M`` or more past its hull entry (``_concave_on_this_line``), to a slow tick and
        ``standoff_m`` before that onset."""
        c = self.cfg
        r = self.contact_radius_max + c.standoff_m
        if not c.fast_approach or self.contact_radius_max <= 0.0:
            return 0.0
        p = table_to_body_point(pose, self.line_start)
        d = push_direction(self.u)
        q = float(p @ p) - r * r
        s_in = math.nan if q <= 0.0 else float(circle_entry_s(float(p @ d), q))  # q <= 0: inside the circle
        fast = 0.0 if math.isnan(s_in) else max(s_in, 0.0)
        first = self.onsets.first_along(p, d, ONSET_LINE_M) if self.hull.usable() else None
        if first is None:
            return fast
        s_onset, onset = first.s, first.point
        depth = self.hull.depth(np.stack([p, onset]))
        if depth[0] > 0.0:
            return fast  # the line starts inside the hull (in contact)
        if depth[1] < ONSET_DEEPER_M and not (c.fast_approach_same_line and self._concave_on_this_line(first, p, d)):
            # the onset lies near the hull: a face, or the far side of a line that crosses the object
            return fast
        # stop a slow tick and the standoff before the onset (it is seen a tick late)
        return max(fast, s_onset - c.standoff_m - c.speed_mps * c.tick_s)

    def _concave_on_this_line(self, first: OnsetHit, p: np.ndarray, d: np.ndarray) -> bool:
        """The onset ahead on the line ``p + s d`` (body frame) was met by a push along this line
        (``_met_on_this_line``) ``ONSET_DEEPER_M`` or more past the line's entry into the contact hull:
        a concave face that lies close to the hull's edge, but far along the line inside it."""
        return _met_on_this_line(first, d) and self._deep_along(first, p, d)

    def _deep_along(self, first: OnsetHit, p: np.ndarray, d: np.ndarray) -> bool:
        """The onset lies ``ONSET_DEEPER_M`` or more along the line ``p + s d`` past its hull entry."""
        s_in = line_entry(self.hull.vertices, p, d)
        return s_in is not None and first.s - s_in >= ONSET_DEEPER_M

    @property
    def _pocket_margin_m(self) -> float:
        """How far (m) before a concave face's onset a push into its pocket starts: ``standoff_m`` and
        a slow tick (the onset is seen a tick late)."""
        return self.cfg.standoff_m + self.cfg.speed_mps * self.cfg.tick_s

    def _pocket_start(self, pose: np.ndarray, pusher: np.ndarray) -> np.ndarray | None:
        """Body-frame start of a push into a concave face, for a pusher that is still in its pocket:
        a slow tick and ``standoff_m`` before the first onset on the push line, when a push along this
        line met it ``ONSET_DEEPER_M`` or more past the line's hull entry and the pusher lies on the
        line within that push's free stretch or just past the onset (where it ended). The pusher then
        backs off along the line a few millimetres instead of hopping out of the pocket round the hull
        and coming back in (60 mm each way on a random T-shape). None otherwise."""
        c = self.cfg
        P, d = start_point(self.u, c.virtual_radius_m), push_direction(self.u)
        first = self.onsets.first_along(P, d, ONSET_LINE_M)
        if first is None or not _met_along(first, d) or not self._deep_along(first, P, d):
            return None
        back_m = self._pocket_margin_m
        if first.free_m < back_m:
            return None
        rel = table_to_body_point(pose, pusher) - P
        along, lateral = float(rel @ d), abs(float(rel @ np.array([-d[1], d[0]])))
        past_m = c.push_distance_m + 2 * c.speed_mps * c.tick_s  # a push's length, and the tick it is seen late
        if lateral > ONSET_LINE_M or not first.s - first.free_m <= along <= first.s + past_m:
            return None
        return P + d * (first.s - back_m)

    def _hop_tick(self, pose: np.ndarray, pusher: np.ndarray) -> ExecStep | None:
        """One tick of the hull hop along the route planned at its start (the object stands still):
        None once the pusher is at the line start (the approach begins in this tick) or the hop gave
        way to a reposition."""
        c = self.cfg
        self.hop_ticks += 1
        if self.hop_ticks > c.max_reposition_ticks:
            return self._finish(pose, pusher, touched=False)
        if self._moved_by(pose, c.hull_touch_m, 10 * c.onset_rotation_rad):
            # the route touched a part of the object the hull missed: learn it, re-plan from here
            self.hull.add(self._touch_point(pose, pusher))
            self.hop_touches += 1
            self.pose_before = pose.copy()
            self.hop_goal = self._hop_goal()
            route = self._hop_route(pose, pusher, self.hop_goal)
            if route is None or self.hop_touches > c.hull_touches:
                self.phase, self.reposition_ticks, self.smoothed, self.hopped = "reposition", 0, False, False
                return None
            self.hop_route = route
            self.hop_nearest_m, self.hop_not_nearer = math.inf, 0
        route = [body_to_table_point(pose, q) for q in self.hop_route]
        # drop the points reached or passed (the pusher nearer the next point than this one is)
        while len(route) > 1 and (np.hypot(*(route[0] - pusher)) <= c.arrive_tol_m
                                  or np.hypot(*(route[1] - pusher)) <= np.hypot(*(route[1] - route[0]))):
            route.pop(0)
            self.hop_route.pop(0)
        left = float(np.hypot(*(route[-1] - pusher)))
        if left <= c.arrive_tol_m or self._hop_settled(left):
            extra = self._line_extra_m() if self.hop_contact_s is None else 0.0  # the hop went to _line_start
            self._begin_line(pose, route[-1], self.hop_contact_s, extra)
            return None
        if self._hop_standing(pusher) and len(route) > 1 and self.hull.clear_segment(
                table_to_body_point(pose, pusher), self.hop_route[1]):
            # the first point lies behind the pusher, beside the route: each tick's path went back to it
            # and on, and ended where the tick began (200 ticks on a random T-shape); skip it
            route.pop(0)
            self.hop_route.pop(0)
            self.hop_still = 0
        return ExecStep(_trim(pusher, route, c.travel_speed_mps * c.tick_s + c.lead_m), c.travel_speed_mps, "hop")

    def _hop_standing(self, pusher: np.ndarray) -> bool:
        """In each of the last ``HOP_SETTLE_TICKS`` hop ticks the pusher moved less than ``HOP_STILL_M``,
        or came back within it of where it was two ticks before (a hop moves it about one tick of
        travel, 5 mm, every tick). The second: route points behind the pusher made each tick's path go
        back and on, and the pusher swung 2 mm to and fro for 200 ticks (a random L-shape)."""
        last, before = self.hop_last_pusher, self.hop_before_pusher
        self.hop_before_pusher, self.hop_last_pusher = last, np.asarray(pusher, float).copy()
        moved = math.inf if last is None else float(np.hypot(*(pusher - last)))
        back = math.inf if before is None else float(np.hypot(*(pusher - before)))
        self.hop_still = self.hop_still + 1 if min(moved, back) < HOP_STILL_M else 0
        return self.hop_still >= HOP_SETTLE_TICKS

    def _hop_settled(self, left_m: float) -> bool:
        """The pusher hovers just outside ``arrive_tol_m`` of the hop's end without getting nearer (the
        route's last points, a millimetre behind it, pull it back and forth; pose noise moves the end):
        within ``HOP_SETTLE_M`` for ``HOP_SETTLE_TICKS`` ticks without a new nearest distance counts as
        arrived. A hop that closes in gets nearer every tick, so this never fires there."""
        if left_m < self.hop_nearest_m - HOP_PROGRESS_M:
            self.hop_nearest_m, self.hop_not_nearer = left_m, 0
            return False
        self.hop_not_nearer += 1
        return left_m <= HOP_SETTLE_M and self.hop_not_nearer >= HOP_SETTLE_TICKS

    def _learn_touch(self, pose: np.ndarray, pusher: np.ndarray) -> None:
        """The reposition touched a part of the object beyond its clearance circle (an L-shape's arm):
        that contact widens the circle and joins the hull, so the route from here goes round it instead
        of dragging the object along (a random L-shape was dragged 0.13 m out of the workspace)."""
        b = self._touch_point(pose, pusher)
        r = float(np.hypot(*b))
        self.contact_radius_max = max(self.contact_radius_max, r)
        if r >= self.clear_radius() - self.cfg.arrive_tol_m:
            # the pusher is on or outside the clearance circle, which cannot grow past R: widen the arc
            self.touch_radius_max = max(self.touch_radius_max, r)
        self.hull.add(b)
        self.pose_before = pose.copy()

    def _touch_point(self, pose: np.ndarray, pusher: np.ndarray) -> np.ndarray:
        """Body-frame contact of a touch seen while travelling: on the tick's swept segment, from the
        previous tick's pusher position to this one (``swept_contact``). Both ends are taken in the body
        frame of this tick's pose: the touch moved the object by about a millimetre, the tick 5 mm."""
        b = table_to_body_point(pose, pusher)
        if self._prev_pusher is None:
            return b
        return swept_contact(table_to_body_point(pose, self._prev_pusher), b)

    def reposition_radius(self) -> float:
        """Radius (m) of a reposition's arc: the clearance circle, or ``clearance_m`` beyond the
        farthest reposition touch made on or outside it. The clearance circle stops at the virtual
        circle R; a part that reaches past it (a T-shape's corner, 0.126 m out with the pusher) was
        dragged round by an arc at the pusher's own radius, 1 degree a tick for 200 ticks, since the
        body-frame angle never advanced (a random T-shape ended 43 mm off)."""
        if self.touch_radius_max <= 0.0:
            return self.clear_radius()
        return max(self.clear_radius(), self.touch_radius_max + self.cfg.clearance_m)

    def _moved_by(self, pose: np.ndarray, translation_m: float, rotation_rad: float) -> bool:
        d = np.hypot(*(pose[:2] - self.pose_before[:2]))
        return bool(d > translation_m or abs(wrap_angle(pose[2] - self.pose_before[2])) > rotation_rad)

    def _moved(self, pose: np.ndarray) -> bool:
        c = self.cfg
        d = np.hypot(*(pose[:2] - self.pose_before[:2]))
        return bool(d > c.onset_translation_m or abs(wrap_angle(pose[2] - self.pose_before[2])) > c.onset_rotation_rad)

    def _undo_onset(self) -> None:
        """Back to the approach: the motion seen at the onset was gone a tick later (perception's pose
        of a still object can alternate between two values 0.004 rad apart, above
        ``onset_rotation_rad``; such an onset pushed 5 mm into the air and taught the hull a point
        beside the object). A pushed object does not return to where it was, so with exact poses
        this never fires."""
        self.phase = "approach"
        self.contact_radius_max = self._onset_undo
        self._onset_point = None
        self.onset_flickers += 1

    def _keep_onset(self) -> None:
        """The motion seen at the onset held: its pusher position joins the hull and the onsets."""
        self.hull.add(self._onset_point)
        self.onsets.add(self._onset_point, push_direction(self.u), self.onset_s)
        self._onset_point = None

    def _finish(self, pose, pusher, touched: bool) -> ExecStep:
        if self._onset_point is not None:
            self._keep_onset()
        self.phase = "done"
        out = PushOutcome(self.u.copy(), self.pose_before.copy(), pose.copy(),
                          relative_xyt(self.pose_before, pose), touched, self.smoothed, self.hopped)
        return ExecStep(pusher[None].copy(), 0.0, "done", out)

    def _reposition_route(self, pose: np.ndarray, pusher: np.ndarray, goal_body: np.ndarray) -> list[np.ndarray]:
        c = self.cfg
        R = self.reposition_radius()
        b = table_to_body_point(pose, pusher)
        phi = math.atan2(b[1], b[0])
        rb = math.hypot(*b)
        goal_phi = math.atan2(goal_body[1], goal_body[0])
        if self._on_final_leg(b, goal_body, R):
            return [body_to_table_point(pose, goal_body)]
        pts = []
        if rb < R - c.arrive_tol_m:
            pts.append(np.array([R * math.cos(phi), R * math.sin(phi)]))  # radially out to the circle
        else:
            R = rb  # already outside: keep the current radius
        dphi = float(wrap_angle(goal_phi - phi))
        arc = self._arc(pose, phi, dphi, R)
        if c.workspace is not None and abs(dphi) > 1e-9 and not all(_inside(c, q) for q in arc):
            # the shorter way leaves the workspace (its points would be skipped and the pusher would cut
            # through the object, dragging it: sim B/C/D run-aways at the table edge): go the other way
            # round if that one stays inside; else pull the outside points radially in toward the
            # object, not closer than the largest contact radius seen + 0.01 m
            other = self._arc(pose, phi, dphi - math.copysign(2 * math.pi, dphi), R)
            if all(_inside(c, q) for q in other):
                arc = other
            elif self.contact_radius_max > 0.0:
                arc = [self._pull_in(pose, q, self.contact_radius_max + 0.01) for q in arc]
        return [body_to_table_point(pose, p) for p in pts] + arc + [body_to_table_point(pose, goal_body)]

    def _on_final_leg(self, b: np.ndarray, goal_body: np.ndarray, R: float) -> bool:
        """Whether the body-frame pusher ``b`` lies on the route's last leg, from the arc's end on the
        circle of radius R in to a line start inside it (the circle widened after a far touch, or a start
        moved in along its line by the workspace edge). Without this test a pusher on that leg went
        radially out to R again every other tick and never arrived: T-shapes lost 200 ticks a time."""
        g = np.asarray(goal_body, float)
        rg = float(np.hypot(*g))
        if rg >= R - self.cfg.arrive_tol_m:
            return False
        end = g * (R / rg) if rg > 0 else g
        leg = end - g
        t = float(np.clip(np.dot(b - g, leg) / max(float(leg @ leg), 1e-12), 0.0, 1.0))
        return float(np.hypot(*(b - (g + t * leg)))) <= FINAL_LEG_TOL_M

    def _pull_in(self, pose: np.ndarray, q: np.ndarray, r_min: float) -> np.ndarray:
        """q moved radially toward the object centre until inside the workspace (not below r_min)."""
        if _inside(self.cfg, q):
            return q
        v = q - pose[:2]
        r = float(np.hypot(*v))
        if r <= r_min:
            return q
        for f in np.linspace(1.0, r_min / r, 12)[1:]:
            p = pose[:2] + v * f
            if _inside(self.cfg, p):
                return p
        return pose[:2] + v * (r_min / r)

    def _arc(self, pose: np.ndarray, phi: float, dphi: float, R: float) -> list[np.ndarray]:
        """Table-frame points along the circle of radius R from angle phi by dphi (body frame)."""
        n = int(abs(dphi) // self.cfg.arc_step_rad) + 1
        return [body_to_table_point(pose, np.array([R * math.cos(a), R * math.sin(a)]))
                for a in phi + dphi * np.arange(1, n + 1) / n]

    def tick(self, object_pose_xyt, pusher_xy) -> ExecStep:
        """Advance with the latest observation; returns the path for the next tick."""
        c = self.cfg
        pose = np.asarray(object_pose_xyt, dtype=float)
        pusher = np.asarray(pusher_xy, dtype=float)
        self._prev_pusher, self._last_pusher = self._last_pusher, pusher.copy()
        if self.phase == "done":
            return ExecStep(pusher[None].copy(), 0.0, "done", None)
        if self.phase == "hop":
            step = self._hop_tick(pose, pusher)
            if step is not None:
                return step
        if self.phase == "reposition":
            goal = self._line_start()
            P = _enter_workspace(c, body_to_table_point(pose, goal), body_to_table_dir(pose, push_direction(self.u)),
                                 c.max_approach_m)
            self.reposition_ticks += 1
            if self.reposition_ticks > c.max_reposition_ticks:
                return self._finish(pose, pusher, touched=False)
            if c.reposition_learns_touch and self._moved_by(pose, c.hull_touch_m, 10 * c.onset_rotation_rad):
                self._learn_touch(pose, pusher)
            if np.hypot(*(P - pusher)) > c.arrive_tol_m:
                route = self._reposition_route(pose, pusher, table_to_body_point(pose, P))
                # route points beyond the workspace edge are skipped (clamping them would send the pusher
                # back and forth along the edge); the start of the approach P is inside by construction
                route = [q for q in route[:-1] if _inside(c, q)] + [_clamp(c, route[-1])]
                path = _trim(pusher, route, c.travel_speed_mps * c.tick_s + c.lead_m)
                return ExecStep(path, c.travel_speed_mps, "reposition")
            self._begin_line(pose, P, extra_m=self._line_extra_m())
        s = float(np.dot(pusher - self.line_start, self.line_dir))
        self.line_ticks += 1
        if self.line_ticks > c.max_line_ticks:
            return self._finish(pose, pusher, touched=self.phase == "push")
        if self.phase == "approach" and self._moved(pose):
            self.phase = "push"
            self.onset_s = s
            self._onset_undo = self.contact_radius_max
            self.contact_radius_max = max(self.contact_radius_max, float(np.hypot(*(pusher - pose[:2]))))
            self._onset_point = table_to_body_point(pose, pusher)  # joins the hull once the motion holds
        elif self.phase == "push" and self._onset_point is not None:
            if not self._moved(pose):
                self._undo_onset()  # the pose came back: a flicker of the pose source, not a touch
            else:
                self._keep_onset()
        if self.phase == "push" and self._onset_point is None:  # in contact: the pusher centre lies on the outline
            self.hull.add(table_to_body_point(pose, pusher))
        speed = c.speed_mps
        if self.phase == "approach":
            self.last_unmoved_s = max(s, self.last_unmoved_s)
            if s >= self.approach_limit_m - c.done_tol_m:
                return self._finish(pose, pusher, touched=False)
            end_s = self.approach_limit_m
            if s < self.fast_s - c.done_tol_m:  # still clear of every contact seen: travel speed
                end_s, speed = self.fast_s, c.travel_speed_mps
        else:
            end_s = self._push_from() + c.push_distance_m
            if s >= end_s - c.done_tol_m:
                return self._finish(pose, pusher, touched=True)
            end_s += c.lead_m
        on_line = self.line_start + self.line_dir * max(s, 0.0)
        route = [] if np.hypot(*(on_line - pusher)) < 1e-4 else [on_line]
        route.append(self.line_start + self.line_dir * end_s)
        path = _trim(pusher, route, speed * c.tick_s + c.lead_m)
        return ExecStep(path, speed, self.phase)
