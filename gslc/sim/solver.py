"""The batch XPBD cloth solver: one or many garments, one set of Warp arrays, one captured graph.

A frame is `substeps` × (integrate → `iterations` × one launch per constraint colour → attachments
→ self contact → body contact → velocity update), then the per-frame statistics; the whole frame
is captured once (`wp.ScopedCapture`: a CUDA graph on GPU, Warp's recorded replay on CPU) and
replayed with `wp.capture_launch`. What differs between phases (gravity, soft/stiff stitches,
attachments, friction, frozen garments) is per-garment data the graph reads, so one graph serves
every phase of every garment of a batch; the host only flips those switches between frames.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from . import kernels as K
from .body import Body
from .cloth import Cloth
from .result import EXPLOSION, NAN, STATIC_EQUILIBRIUM, TIMEOUT, SimConfig
from .untangle import Islands


def torn_edges(x: np.ndarray, edges: np.ndarray, rest: np.ndarray, cfg: SimConfig) -> int:
    """Edges stretched beyond `explosion_strain` × their rest length and by more than 1 cm (a tiny
    corner edge tripled in length is no tear); non-finite edges count as torn."""
    ln = np.linalg.norm(x[edges[:, 0]] - x[edges[:, 1]], axis=1)
    with np.errstate(invalid="ignore"):
        return int((~np.isfinite(ln) | ((ln > cfg.explosion_strain * rest) & (ln - rest > 1.0))).sum())


@dataclass
class GarmentState:
    n_vertices: int
    has_seams: bool
    has_attachments: bool
    phase: str = "closing"  # closing → held (attachments on) → free → done
    sewn_height: float | None = None  # median vertex height when sewing ended
    best_gap: float = float("inf")
    best_gap_frame: int = 0
    closing_frames: int = 0
    release_frame: int | None = None
    frames: int = 0
    static: bool = False
    failure: str | None = None
    detail: str = ""
    started: float | None = None  # wall clock when the garment entered its first solve
    time_s: float = 0.0  # wall clock from then to its finish
    # untangling: the crossing counts of its last analyses since sewing ended, and whether it has
    # given up on this garment (SimConfig.untangle_patience)
    crossing_counts: list = field(default_factory=list)
    untangle_done: bool = False


# per-vertex arrays that carry a garment's motion from one frame to the next: what a garment moved
# to a new batch takes with it (x_prev, x_frame and the candidate lists are rebuilt from x, the
# Lagrange multipliers and stitch vias every substep or frame)
PERSISTENT = ("x", "v", "near", "plane_p", "plane_n", "crevice", "last_x", "last_move", "plane_hold", "target_y",
              "untangle_dir", "untangling", "reach_left")
SWITCHES = ("h_gravity", "h_closing", "h_attach", "h_friction", "h_self_keep")


@dataclass
class Carried:
    """A garment taken out of a solve unfinished (BatchSolver.take), to go on in another."""
    state: GarmentState
    switches: dict
    arrays: dict


# The last fabric colours run in one launch when their constraints split into groups of at most
# MAX_GROUP that share vertices (kernels.solve_groups, a thread a group): they hold a few dozen
# constraints at the mesh's busiest vertices, and a launch costs ~2–6 µs on an H200 whatever its
# size (bench/sim_profile.py). The stitches are one launch of their own (stitch_groups).
MAX_GROUP = 4


def _groups(sub: np.ndarray):
    """Connected groups of the two-vertex constraints `sub`: (group of each constraint, vertices,
    group of each vertex)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    vertices, ends = np.unique(sub.reshape(-1), return_inverse=True)
    ends = ends.reshape(-1, 2)
    graph = csr_matrix((np.ones(len(sub)), (ends[:, 0], ends[:, 1])), shape=(len(vertices), len(vertices)))
    labels = connected_components(graph, directed=False)[1]
    return labels[ends[:, 0]], vertices, labels


def _csr(labels: np.ndarray, base: int = 0):
    """(start, members): members (base + index, grouped by label, in index order within a group)."""
    return (np.concatenate([[0], np.cumsum(np.bincount(labels))]).astype(np.int32),
            (base + np.argsort(labels, kind="stable")).astype(np.int32))


def grouped_tail(ij: np.ndarray, offsets, lo: int, hi: int, max_group: int):
    """(first, group_start, order): colours lo..first-1 launch one by one, colours first..hi-1
    together as groups (CSR: group_start over `order`, constraint indices, each group's in colour
    order); first == hi when fewer than two colours group."""
    first, labels = hi, None
    for cand in range(hi - 1, lo - 1, -1):
        group = _groups(ij[offsets[cand]:offsets[hi]])[0]
        if np.bincount(group).max() > max_group:
            break
        first, labels = cand, group
    if hi - first < 2:
        return hi, None, None
    return (first, *_csr(labels, offsets[first]))


def stitch_groups(ij: np.ndarray, a: int, b: int):
    """The stitches a..b-1 (all stitch colours) as groups sharing vertices, for kernels.solve_stitches:
    (group_start, order: constraint indices in colour order, vertex_start, vertices)."""
    labels, vertices, vertex_labels = _groups(ij[a:b])
    group_start, order = _csr(labels, a)
    vertex_start, members = _csr(vertex_labels)
    return group_start, order, vertex_start, vertices[members].astype(np.int32)


def _wp(a, dtype, device):
    return wp.array(np.ascontiguousarray(a), dtype=dtype, device=device)


class BatchSolver:
    def __init__(self, cloths: list[Cloth], body: Body, cfg: SimConfig, device: str = "cpu",
                 carried: list[Carried | None] | None = None):
        """`carried[g]`, where given, resumes garment g where BatchSolver.take left it."""
        self.cfg, self.device, self.cloths = cfg, device, cloths
        n = len(cloths)
        counts = np.array([c.n_vertices for c in cloths])
        starts = np.concatenate([[0], np.cumsum(counts)])
        self.starts = starts.tolist()  # Python ints: a Warp slice bound must be one (its pointer arithmetic)
        vgar = np.repeat(np.arange(n), counts)
        x = np.concatenate([c.positions for c in cloths])
        faces = np.concatenate([c.faces + starts[g] for g, c in enumerate(cloths)])
        face_starts = np.concatenate([[0], np.cumsum([len(c.faces) for c in cloths])])
        edges = np.concatenate([c.edges + starts[g] for g, c in enumerate(cloths)])
        seam = np.concatenate([c.seam_pairs + starts[g] for g, c in enumerate(cloths)]).reshape(-1, 2)
        # constraints of all garments, merged colour by colour (garments share no vertices): the
        # fabric colours, then the stitch colours, so that a sweep can push the seams out of the
        # body between the two
        self.n_fabric_colours = max(c.n_fabric_colours for c in cloths)
        n_stitch_colours = max(c.n_colours - c.n_fabric_colours for c in cloths)
        merged = [[(g, col) for g, c in enumerate(cloths) if col < c.n_fabric_colours]
                  for col in range(self.n_fabric_colours)]
        merged += [[(g, c.n_fabric_colours + col) for g, c in enumerate(cloths) if c.n_fabric_colours + col < c.n_colours]
                   for col in range(n_stitch_colours)]
        ij, rest, kind, colour_offsets = [], [], [], [0]
        for members in merged:
            size = 0
            for g, col in members:
                c = cloths[g]
                a, b = c.colour_offsets[col], c.colour_offsets[col + 1]
                ij.append(c.con_ij[a:b] + starts[g])
                rest.append(c.con_rest[a:b])
                kind.append(c.con_kind[a:b])
                size += b - a
            colour_offsets.append(colour_offsets[-1] + size)
        self.colour_offsets = colour_offsets
        con_ij = np.concatenate(ij) if ij else np.zeros((0, 2), np.int64)
        # a sweep's launches, (kernel, threads, leading arguments): the fabric colours one by one and
        # its grouped tail, then the stitches in one launch
        first, group_start, order = grouped_tail(con_ij, colour_offsets, 0, self.n_fabric_colours, MAX_GROUP)
        fabric = [(K.solve_distance, colour_offsets[c + 1] - colour_offsets[c], [colour_offsets[c]])
                  for c in range(first)]
        if group_start is not None:
            fabric.append((K.solve_groups, len(group_start) - 1, [_wp(group_start, int, device), _wp(order, int, device)]))
        stitches = []
        if colour_offsets[-1] > colour_offsets[self.n_fabric_colours]:
            arrays = stitch_groups(con_ij, colour_offsets[self.n_fabric_colours], colour_offsets[-1])
            stitches.append((K.solve_stitches, len(arrays[0]) - 1,
                             [_wp(a, int, device) for a in arrays] + [int(cfg.sewn_corners)]))
        self.sweep_plan = [fabric, stitches]
        partner_offsets = [np.array([0])]
        partners = []
        base = 0
        for g, c in enumerate(cloths):
            partner_offsets.append(c.partner_offsets[1:] + base)
            partners.append(c.partners + starts[g])
            base += len(c.partners)
        partner_offsets = np.concatenate(partner_offsets)
        partners = np.concatenate(partners) if base else np.zeros(1, dtype=np.int64)

        self.vgar_np = vgar
        d = device
        self.x = _wp(x, wp.vec3, d)
        self.x_prev = _wp(x, wp.vec3, d)
        self.x_frame = _wp(x, wp.vec3, d)
        self.v = wp.zeros(len(x), dtype=wp.vec3, device=d)
        self.dx = wp.zeros(len(x), dtype=wp.vec3, device=d)
        self.cand = wp.zeros((len(x), K.MAX_CANDIDATES), dtype=int, device=d)
        self.cand_dist = wp.zeros((len(x), K.MAX_CANDIDATES), dtype=float, device=d)
        self.n_cand = wp.zeros(len(x), dtype=int, device=d)
        self.near = wp.zeros(len(x), dtype=int, device=d)
        self.plane_p = wp.zeros(len(x), dtype=wp.vec3, device=d)
        self.plane_n = wp.zeros(len(x), dtype=wp.vec3, device=d)
        self.crevice = wp.zeros(len(x), dtype=int, device=d)  # frames left of exact contact (body_planes)
        self.last_x = _wp(x, wp.vec3, d)  # where each vertex was, and how it moved, at the last body_planes
        self.last_move = wp.zeros(len(x), dtype=wp.vec3, device=d)
        self.plane_hold = wp.zeros(len(x), dtype=int, device=d)  # frames left of a kept plane (body_planes)
        self.inv_mass = _wp(np.concatenate([c.inv_mass for c in cloths]), float, d)
        self.vgar = _wp(vgar, int, d)
        self.target_y = _wp(x[:, 1], float, d)
        self.attached = _wp(np.concatenate([c.attached for c in cloths]).astype(np.int32), int, d)
        self.con_ij = _wp(con_ij.astype(np.int32), wp.vec2i, d)
        self.con_rest = _wp(np.concatenate(rest) if rest else np.zeros(0), float, d)
        self.con_kind = _wp(np.concatenate(kind).astype(np.int32) if kind else np.zeros(0, np.int32), int, d)
        self.lam = wp.zeros(len(self.con_rest), dtype=float, device=d)
        self.via = wp.zeros(len(self.con_rest), dtype=wp.vec3, device=d)
        self.via_on = wp.zeros(len(self.con_rest), dtype=int, device=d)
        self.seam = _wp(seam.astype(np.int32), wp.vec2i, d)
        sewn = np.zeros(len(x), np.int32)
        sewn[seam.reshape(-1)] = 1
        self.sewn = _wp(sewn, int, d)
        # the vertices each kind of body_contact launch visits: all of them at a substep's end, only
        # the stitched ones (10-36 % of a garment) in the 60 launches a frame inside the sweeps,
        # where the others have nothing to do
        self.contact_vertices = {0: _wp(np.arange(len(x), dtype=np.int32), int, d),
                                 1: _wp(np.flatnonzero(sewn).astype(np.int32), int, d)}
        self.edges_np = edges
        self.edges = _wp(edges.astype(np.int32), wp.vec2i, d)
        self.edge_starts = np.concatenate([[0], np.cumsum([len(c.edges) for c in cloths])])
        self.edge_face = wp.zeros(len(edges), dtype=int, device=d)  # kernels.self_crossings
        self.wanted = wp.zeros(n, dtype=int, device=d)  # the garments self_crossings looks at
        self.untangle_dir = wp.zeros(len(x), dtype=wp.vec3, device=d)  # gslc.sim.untangle
        self.untangling = wp.zeros(len(x), dtype=int, device=d)
        self.reach_left = wp.full(len(x), cfg.untangle_reach, dtype=float, device=d)
        self.islands: dict[int, Islands] = {}  # per garment, set up at its first untangling
        self.tri = _wp(faces.reshape(-1).astype(np.int32), int, d)
        self.partner_offsets = _wp(partner_offsets.astype(np.int32), int, d)
        self.partners = _wp(partners.astype(np.int32), int, d)
        self.uv = _wp(np.concatenate([c.uv for c in cloths]), wp.vec2, d)
        self.panel = _wp(np.concatenate([c.panel + K.PANEL_ID_STRIDE * g for g, c in enumerate(cloths)]).astype(np.int32), int, d)
        self.overlaps = _wp(np.concatenate([c.placed_overlaps.reshape(-1) for c in cloths]).astype(np.int32), int, d)
        self.overlap_start = _wp(np.cumsum([0] + [c.placed_overlaps.size for c in cloths[:-1]]).astype(np.int32), int, d)
        self.n_panels = _wp(np.array([len(c.placed_overlaps) for c in cloths], dtype=np.int32), int, d)
        self.filter_distance = _wp([cfg.self_filter_edges * float(np.mean(c.edge_rest)) for c in cloths], float, d)
        # one BVH per garment over its own triangles (indices into the shared positions)
        self.cloth_meshes = [wp.Mesh(points=self.x, indices=_wp(faces[a:b].reshape(-1).astype(np.int32), int, d))
                             for a, b in zip(face_starts[:-1], face_starts[1:])]
        self.cloth_ids = wp.array([m.id for m in self.cloth_meshes], dtype=wp.uint64, device=d)
        self.face_starts = face_starts
        self.face_start = _wp(face_starts[:-1].astype(np.int32), int, d)
        body_points = _wp(body.vertices, wp.vec3, d)
        self.body = wp.Mesh(points=body_points, indices=_wp(body.faces.reshape(-1).astype(np.int32), int, d),
                            support_winding_number=True)  # for the inside test of the final measurements
        # while sewing, panels other than sleeves collide with the body less the ignored parts (arms)
        sewing_faces = body.faces_without(cfg.sewing_ignores)
        self.sewing_body = self.body
        if 0 < len(sewing_faces) < len(body.faces):
            self.sewing_body = wp.Mesh(points=body_points, indices=_wp(sewing_faces.reshape(-1).astype(np.int32), int, d))
        self.through_arms = _wp(np.concatenate([c.through_arms for c in cloths]).astype(np.int32), int, d)
        # "left the body's surroundings": 1 m beyond the body and the garment as placed
        self.box_lo = _wp([np.minimum(body.bounds[0], c.positions.min(axis=0)) - 100.0 for c in cloths], wp.vec3, d)
        self.box_hi = _wp([np.maximum(body.bounds[1], c.positions.max(axis=0)) + 100.0 for c in cloths], wp.vec3, d)
        # per-garment switches (host copies are the truth; uploaded when they change)
        self.h_active = np.ones(n, np.int32)
        self.h_gravity = np.zeros(n, np.float32)
        self.h_closing = np.ones(n, np.int32)
        self.h_attach = np.array([2 if (c.attached == 2).any() else 0 for c in cloths], np.int32)  # see hold_attached
        self.h_friction = np.full(n, cfg.closing_friction, np.float32)
        self.active = _wp(self.h_active, int, d)
        self.gravity_on = _wp(self.h_gravity, float, d)
        self.closing = _wp(self.h_closing, int, d)
        self.attach_on = _wp(self.h_attach, int, d)
        self.friction = _wp(self.h_friction, float, d)
        self.h_self_keep = np.full(n, 1.0 - cfg.self_friction, np.float32)
        self.self_keep = _wp(self.h_self_keep, float, d)
        self.react = wp.zeros(len(x), dtype=wp.vec3, device=d)  # layer_reaction's pushes (all 0 without)
        self.stats = wp.zeros((n, 4), dtype=float, device=d)
        self.states = [GarmentState(int(counts[g]), len(c.seam_pairs) > 0, bool(c.attached.any()))
                       for g, c in enumerate(cloths)]
        self.graph = None
        if carried and any(c is not None for c in carried):
            self._resume(carried)

    def _resume(self, carried: list[Carried | None]):
        # the cloth BVHs were built over the garments' starting positions, as in a garment's first
        # solve, and the refit at the next frame brings them to the carried ones: the same tree,
        # so the same contact candidates in the same order (a garment's drape does not depend on
        # which batches it went through). One download and upload per array for all garments.
        resumed = [(g, c) for g, c in enumerate(carried) if c is not None]
        for name in PERSISTENT:
            arr = getattr(self, name)
            values = arr.numpy()
            for g, carry in resumed:
                values[self.starts[g]:self.starts[g + 1]] = carry.arrays[name]
            arr.assign(values)
        self.x_prev.assign(self.x)
        self.x_frame.assign(self.x)
        for g, carry in resumed:
            for name, value in carry.switches.items():
                getattr(self, name)[g] = value
            self.states[g] = carry.state
        self._upload()

    def take(self, garments: list[int]) -> list[Carried]:
        """These garments' states, to go on in another solve (one download per array)."""
        values = {name: getattr(self, name).numpy() for name in PERSISTENT}
        return [Carried(self.states[g], {name: getattr(self, name)[g].item() for name in SWITCHES},
                        {name: v[self.starts[g]:self.starts[g + 1]].copy() for name, v in values.items()})
                for g in garments]

    # ------------------------------------------------------------ one frame
    def _launch_frame(self):
        cfg, d = self.cfg, self.device
        n = len(self.vgar_np)
        dt = cfg.dt
        max_step = cfg.closing_speed * dt / cfg.iterations
        damping = math.exp(-cfg.damping * dt)
        gravity = wp.vec3(0.0, -cfg.gravity, 0.0)
        distances = K.Distances()
        for name in ("x", "inv_mass", "vgar", "active", "closing", "lam", "via", "via_on"):
            setattr(distances, name, getattr(self, name))
        distances.ij, distances.rest, distances.kind = self.con_ij, self.con_rest, self.con_kind
        distances.stretch_compliance, distances.compress_compliance = cfg.stretch_compliance, cfg.compress_compliance
        distances.bend_compliance, distances.stitch_compliance = cfg.bend_compliance, 0.0
        distances.max_step, distances.dt = max_step, dt
        # broad phases, once per frame, with room for a frame's motion
        wp.launch(K.body_planes, n, [self.x, self.vgar, self.active, self.body.id,
                                     cfg.body_query_radius + cfg.frame_margin, self.near, self.plane_p,
                                     self.plane_n, self.crevice, math.cos(math.radians(cfg.crevice_turn_deg)),
                                     cfg.crevice_frames, self.last_x, self.last_move,
                                     cfg.reversal_cm if cfg.reversal_cm > 0 else math.inf, self.plane_hold,
                                     cfg.frame_margin], device=d)
        if cfg.self_collision:
            wp.launch(K.collect_self_candidates, n,
                      [self.x, self.cloth_ids, self.face_start, self.tri, self.vgar, self.active,
                       self.partner_offsets, self.partners, self.uv, self.panel, self.filter_distance,
                       cfg.self_thickness + cfg.frame_margin, self.closing, self.overlaps, self.overlap_start,
                       self.n_panels, self.cand, self.cand_dist, self.n_cand], device=d)
        if cfg.stitch_via_reach > 0 and len(self.con_rest):
            wp.launch(K.stitch_vias, len(self.con_rest),
                      [self.con_ij, self.con_kind, self.x, self.inv_mass, self.vgar, self.active, self.closing,
                       self.body.id, self.sewing_body.id, self.through_arms, cfg.stitch_via_reach,
                       cfg.body_thickness, cfg.stitch_tolerance, self.via, self.via_on], device=d)
        for _ in range(cfg.substeps):
            wp.launch(K.integrate, n, [self.x, self.x_prev, self.v, self.inv_mass, self.vgar, self.active,
                                       self.gravity_on, gravity, dt], device=d)
            self.lam.zero_()
            for _ in range(cfg.iterations):
                # a sweep: the fabric, the stitched vertices pushed out of the body (once sewn),
                # then the stitches, so that the seams close over the body, not inside it
                for block, launches in enumerate(self.sweep_plan):
                    if block == 1 and launches and cfg.sweep_contact:
                        self._launch_body_contact(sweep=1)
                    for kernel, threads, head in launches:
                        wp.launch(kernel, threads, head + [distances], device=d)
            wp.launch(K.hold_attached, n, [self.x, self.target_y, self.attached, self.vgar, self.active,
                                           self.attach_on], device=d)
            if cfg.self_collision:
                if cfg.layer_reaction:
                    self.react.zero_()
                wp.launch(K.self_contact, n, [self.x, self.x_prev, self.tri, self.cand, self.n_cand,
                                              cfg.self_thickness, self.untangling, int(cfg.layer_reaction),
                                              self.dx, self.react], device=d)
                wp.launch(K.apply_dx, n, [self.x, self.x_prev, self.dx, self.react, self.vgar, self.self_keep,
                                          self.near, self.plane_n], device=d)
            if cfg.untangle_frames > 0:
                wp.launch(K.untangle_step, n, [self.x, self.x_prev, self.untangle_dir, self.untangling,
                                               self.reach_left, cfg.untangle_speed * dt, self.near, self.plane_p,
                                               self.plane_n, cfg.body_thickness], device=d)
            self._launch_body_contact(sweep=0)
            wp.launch(K.update_velocity, n, [self.x, self.x_prev, self.v, self.vgar, self.active, self.closing,
                                             damping, math.exp(-cfg.closing_damping * dt), cfg.drag, cfg.max_speed, dt],
                      device=d)
        wp.launch(K.zero_stats, self.stats.shape, [self.stats], device=d)
        wp.launch(K.frame_stats, n, [self.x, self.x_frame, self.vgar, self.active, self.box_lo, self.box_hi,
                                     cfg.static_threshold, self.stats], device=d)
        if len(self.seam.shape) and self.seam.shape[0]:
            wp.launch(K.stitch_gaps, self.seam.shape[0], [self.seam, self.x, self.vgar, self.stats], device=d)

    def _launch_body_contact(self, sweep: int):
        cfg = self.cfg
        vertices = self.contact_vertices[sweep]
        wp.launch(K.body_contact, len(vertices),
                  [vertices, self.x, self.x_prev, self.vgar, self.active, self.closing, self.near, self.plane_p, self.plane_n,
                   self.crevice, self.friction, self.body.id, self.sewing_body.id, self.through_arms, self.sewn,
                   0 if cfg.body_planes else 1, sweep, cfg.body_thickness, cfg.body_query_radius], device=self.device)

    def refit(self, garments=None):
        """Refit the cloth BVHs of these garments (default: the active ones)."""
        for g in np.flatnonzero(self.h_active) if garments is None else garments:
            self.cloth_meshes[g].refit()

    def frame(self):
        self.refit()
        if self.graph is None:
            with wp.ScopedCapture(device=self.device, force_module_load=False) as cap:
                self._launch_frame()
            self.graph = cap.graph
        wp.capture_launch(self.graph)

    def _upload(self):
        self.active.assign(self.h_active)
        self.gravity_on.assign(self.h_gravity)
        self.closing.assign(self.h_closing)
        self.attach_on.assign(self.h_attach)
        self.friction.assign(self.h_friction)
        self.self_keep.assign(self.h_self_keep)

    # ------------------------------------------------------------ the protocol
    def run(self, max_frames: int | None = None, progress=None, until_active: int = 0) -> float:
        """Simulate until no more than `until_active` garments are still going (by default: until
        every garment is done); returns the wall-clock seconds. A garment stops at its own frame
        `max_frames` and at its own wall-clock limit (cfg.max_time since it entered its first solve)."""
        cfg = self.cfg
        max_frames = cfg.max_frames if max_frames is None else max_frames
        t0 = time.perf_counter()
        for s in self.states:
            s.started = t0 if s.started is None else s.started
        frame = 0
        while self.h_active.sum() > until_active:
            self.frame()
            frame += 1
            stats = self.stats.numpy()
            now = time.perf_counter()
            changed = False
            for g, s in enumerate(self.states):
                if self.h_active[g] == 0:
                    continue
                changed |= self._advance(g, s, s.frames + 1, stats[g])
                if self.h_active[g] and s.frames >= max_frames:
                    changed |= self._finish(g, s, None, "")  # not static: classify says static_equilibrium
                elif self.h_active[g] and now - s.started > cfg.max_time:
                    changed |= self._finish(g, s, TIMEOUT, f"wall-clock limit {cfg.max_time:.0f} s")
                if not self.h_active[g]:
                    s.time_s = now - s.started
            if changed:
                self._upload()
            if cfg.untangle_frames > 0 and cfg.self_collision:
                due = [g for g, s in enumerate(self.states)
                       if self.h_active[g] and s.frames % cfg.untangle_frames == 0 and not s.untangle_done]
                if due:
                    self.untangle(due)
            if progress is not None:
                progress(frame, int(self.h_active.sum()))
        wp.synchronize_device(self.device)
        return time.perf_counter() - t0

    def load(self):
        """Compile and load the kernels (cached on disk after the first time)."""
        wp.load_module(K.integrate.module, device=self.device)

    def _advance(self, g: int, s: GarmentState, frame: int, st: np.ndarray) -> bool:
        """Move garment g through its phases after a frame; True when a switch changed."""
        cfg = self.cfg
        moving, nonfinite, outside, gap = st
        s.frames = frame
        if nonfinite > 0:
            return self._finish(g, s, NAN, f"{int(nonfinite)} non-finite vertices at frame {frame}")
        if outside > 0.01 * s.n_vertices:
            return self._finish(g, s, STATIC_EQUILIBRIUM if self._strain_ok(g) else EXPLOSION,
                                f"{int(outside)} vertices left the body's surroundings by frame {frame}")
        still = moving < cfg.non_static_percent / 100.0 * s.n_vertices
        keep = np.float32(1.0 - (cfg.late_self_friction if frame >= cfg.late_frames else cfg.self_friction))
        switched = self.h_self_keep[g] != keep
        self.h_self_keep[g] = keep
        if s.phase == "closing":
            closed = gap <= cfg.stitch_tolerance
            if gap < s.best_gap - 0.05:
                s.best_gap, s.best_gap_frame = gap, frame
            stalled = frame - s.best_gap_frame >= 10  # soft stitches make no more headway: go stiff
            if frame >= cfg.zero_gravity_frames and (closed or stalled or frame >= cfg.max_closing_frames):
                s.closing_frames = frame
                s.phase = "held" if s.has_attachments else "free"
                a, b = self.starts[g], self.starts[g + 1]
                sewn_y = self.x[a:b].numpy()[:, 1]  # this garment's slice only: a batch is ~1M vertices
                s.sewn_height = float(np.median(sewn_y))
                if s.has_attachments:
                    # hold the labelled seams at the height the sewing left them: holding them at
                    # their flat-pattern height would keep a seam open between two labelled edges
                    # placed at different heights
                    self.target_y[a:b].assign(np.ascontiguousarray(sewn_y))
                self.h_closing[g], self.h_gravity[g] = 0, 1.0
                self.h_friction[g] = cfg.friction if gap <= cfg.open_seam_gap else cfg.open_seam_friction
                self.h_attach[g] = 1 if s.has_attachments else 0
                return True
            return switched
        gravity_frames = frame - s.closing_frames
        changed = switched
        if self.h_friction[g] != cfg.friction and gap <= cfg.open_seam_gap:
            self.h_friction[g], changed = cfg.friction, True  # every seam closed: full friction from now on
        if s.phase == "held":
            if frame >= cfg.attachment_frames or (still and gravity_frames >= 30):
                s.phase, s.release_frame = "free", frame
                self.h_attach[g] = 0
                return True
            return changed
        if still and gravity_frames >= 30 and (s.release_frame is None or frame - s.release_frame >= 10):
            s.static = True
            return self._finish(g, s, None, "")
        return changed

    def _finish(self, g, s, failure, detail) -> bool:
        s.failure, s.phase = failure, "done"
        if detail:
            s.detail = f"{s.detail}; {detail}" if s.detail else detail
        self.h_active[g] = 0
        return True

    def _strain_ok(self, g: int) -> bool:
        a, b = self.starts[g], self.starts[g + 1]
        c = self.cloths[g]
        return torn_edges(self.x[a:b].numpy(), c.edges, c.edge_rest, self.cfg) <= self.cfg.explosion_edges * len(c.edges)

    def _find_crossings(self, garments):
        """kernels.self_crossings over these garments' edges (BVHs refitted first) into edge_face:
        for each of their edges the triangle it crosses or -1."""
        self.refit(garments)
        wanted = np.zeros(len(self.cloths), np.int32)
        wanted[list(garments)] = 1
        self.wanted.assign(wanted)
        wp.launch(K.self_crossings, self.edges.shape[0],
                  [self.edges, self.x, self.vgar, self.wanted, self.cloth_ids, self.face_start,
                   self.tri, self.partner_offsets, self.partners, self.edge_face], device=self.device)

    def crossings(self, garments) -> np.ndarray:
        """For each edge of the batch, the triangle it crosses or -1 (-1 for the edges of garments
        not asked for too)."""
        self._find_crossings(garments)
        return self.edge_face.numpy()

    def untangle(self, garments):
        """Give the islands these garments' self-crossings cut off their direction back
        (gslc.sim.untangle); the other vertices of these garments stop untangling. Once sewn, a
        garment whose last `untangle_patience` analyses, all with something to untangle (at least
        `untangle_min_crossings` crossing edges), found no fewer than the one before them is left
        alone from then on: the analysis costs host time every few frames, and a garment it has not
        helped by then (large tiered skirts: thousands of crossing edges, never fewer) it does not
        help later; while sewing, when crossings form, it goes on. Only these garments' slices of
        the arrays travel between host and device."""
        cfg = self.cfg
        self._find_crossings(garments)
        for g in garments:
            a, b = self.starts[g], self.starts[g + 1]
            s = self.states[g]
            crossed = self.edge_face[int(self.edge_starts[g]):int(self.edge_starts[g + 1])].numpy()
            n_crossed = int((crossed >= 0).sum())
            if n_crossed < cfg.untangle_min_crossings:
                s.crossing_counts = []  # nothing to untangle: a window starts with the next crossings
            elif s.phase != "closing" and cfg.untangle_patience > 0:
                s.crossing_counts = (s.crossing_counts + [n_crossed])[-(cfg.untangle_patience + 1):]
                s.untangle_done = (len(s.crossing_counts) > cfg.untangle_patience
                                   and min(s.crossing_counts[1:]) >= s.crossing_counts[0])
            if n_crossed < cfg.untangle_min_crossings or s.untangle_done:
                direction = None
            else:
                c = self.cloths[g]
                if g not in self.islands:
                    self.islands[g] = Islands(c.n_vertices, c.edges, c.panel)
                local = np.where(crossed >= 0, crossed - self.face_starts[g], -1)
                direction = self.islands[g].directions(self.x[a:b].numpy(), local, c.faces).astype(np.float32)
                direction[self.reach_left[a:b].numpy() <= 0.0] = 0.0
            if direction is None:
                if not self.untangle_dir[a:b].numpy().any():
                    continue  # nothing moving, nothing to stop
                direction = np.zeros((b - a, 3), np.float32)
            self.untangle_dir[a:b].assign(direction)
            self.untangling[a:b].assign(direction.any(axis=1).astype(np.int32))

    # ------------------------------------------------------------ measurements
    def measure(self, garments: list[int] | None = None) -> list[dict]:
        """Final measurements of these garments (default: all)."""
        d = self.device
        n = len(self.cloths)
        measured = range(n) if garments is None else garments
        # (finished garments are not refitted by frames: crossings() refits them)
        crossed = self.crossings(measured) >= 0
        body_hits = wp.zeros(n, dtype=int, device=d)
        sd = wp.zeros(len(self.vgar_np), dtype=float, device=d)
        ne = self.edges.shape[0]
        wp.launch(K.count_body_crossings, ne, [self.edges, self.x, self.vgar, self.body.id, body_hits], device=d)
        radius = 50.0  # deeper than any limb is thick: a vertex deep inside still counts
        wp.launch(K.body_distance, len(self.vgar_np), [self.x, self.body.id, radius, sd], device=d)
        x = self.x.numpy().astype(np.float64)
        sd = sd.numpy()
        bh = body_hits.numpy()
        sh = np.bincount(self.vgar_np[self.edges_np[crossed, 0]], minlength=n)
        out = []
        for g in measured:
            c = self.cloths[g]
            a, b = self.starts[g], self.starts[g + 1]
            xg = x[a:b]
            ln = np.linalg.norm(xg[c.edges[:, 0]] - xg[c.edges[:, 1]], axis=1)
            ratio = ln / np.maximum(c.edge_rest, 1e-9)
            torn = torn_edges(xg, c.edges, c.edge_rest, self.cfg)
            gaps = np.linalg.norm(xg[c.seam_pairs[:, 0]] - xg[c.seam_pairs[:, 1]], axis=1) if len(c.seam_pairs) else np.zeros(1)
            sdg = sd[a:b]
            inside = sdg < 0
            finite = np.isfinite(xg).all()
            sewn_height = self.states[g].sewn_height
            drop = sewn_height - float(np.median(xg[:, 1])) if sewn_height is not None and finite else 0.0
            out.append(dict(
                vertices=xg, body_intersections=int(bh[g]), self_intersections=int(sh[g]),
                max_stitch_gap_cm=float(gaps.max()) if finite else float("inf"),
                mean_stitch_gap_cm=float(gaps.mean()) if finite else float("inf"),
                penetrating_vertices=int(inside.sum()),
                max_penetration_cm=float(-sdg.min()) if inside.any() else 0.0,
                min_body_distance_cm=float(sdg.min()) if finite else float("nan"),
                drop_cm=drop, max_strain=float(ratio.max() - 1.0) if finite else float("inf"), torn_edges=torn,
                n_edges=len(c.edges),
                mean_strain=float(np.abs(ratio - 1.0).mean()) if finite else float("inf"),
            ))
        return out
