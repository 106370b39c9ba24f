"""Warp kernels of the XPBD cloth solver. Units: cm, s. Every kernel runs unchanged on `cpu` and
`cuda`. Vertices of several garments live in one set of arrays: `vgar[i]` is vertex i's garment
and per-garment switches (`active`, `gravity_on`, `closing`, `attach_on`, ...) are arrays, so one
captured graph serves every phase of every garment in a batch. Every garment sits on the one
body in the body's frame; each has its own cloth BVH (`cloth[g]`, over its triangles only), so
garments of a batch never touch each other. (Garments once sat side by side, 4 m apart in x, with
one BVH: at 50 m from the origin float32 rounds positions to 5e-4 cm, and that noise, pumped
through the constraint projections, kept them from ever counting as static.)"""
from __future__ import annotations

import warp as wp

wp.set_module_options({"enable_backward": False})  # no gradients needed: faster compilation

STRETCH = wp.constant(0)
BEND = wp.constant(1)
STITCH = wp.constant(2)


@wp.kernel
def integrate(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], v: wp.array[wp.vec3], inv_mass: wp.array[float],
              vgar: wp.array[int], active: wp.array[int], gravity_on: wp.array[float], gravity: wp.vec3, dt: float):
    i = wp.tid()
    g = vgar[i]
    x_prev[i] = x[i]
    if active[g] == 0 or inv_mass[i] == 0.0:
        return
    vi = v[i] + gravity * (gravity_on[g] * dt)
    v[i] = vi
    x[i] = x[i] + vi * dt


@wp.func
def at_most(v: wp.vec3, max_length: float):
    """v, shortened to `max_length` if it is longer."""
    length = wp.length(v)
    if length > max_length:
        return v * (max_length / length)
    return v


@wp.struct
class Distances:
    """What every distance-constraint kernel reads: the constraints (vertex pairs, rest lengths,
    kinds, Lagrange multipliers, stitch vias), the vertices, the garments' switches and the
    step's settings."""
    ij: wp.array[wp.vec2i]
    rest: wp.array[float]
    kind: wp.array[int]
    lam: wp.array[float]
    x: wp.array[wp.vec3]
    inv_mass: wp.array[float]
    vgar: wp.array[int]
    active: wp.array[int]
    closing: wp.array[int]
    stretch_compliance: float
    compress_compliance: float
    bend_compliance: float
    stitch_compliance: float
    via: wp.array[wp.vec3]
    via_on: wp.array[int]
    max_step: float
    dt: float


@wp.func
def project_distance(k: int, con: Distances):
    """XPBD distance constraint k. While a garment's stitches close, a stitch (or an edge stretched
    beyond twice its rest length: the seam triangles of a welded mesh) moves its pair by at most
    `max_step` cm per projection, so seams close at a bounded speed. Once closed, nothing is
    capped: a capped stitch would lose every sweep to the uncapped fabric constraints and let a
    heavy skirt slide off its waistband. A stitch whose midpoint lies inside the body (`via_on`,
    from stitch_vias) sends both vertices to `via`, the surface point above that midpoint, instead
    of straight at each other through the body."""
    x = con.x
    i = con.ij[k][0]
    j = con.ij[k][1]
    g = con.vgar[i]
    if con.active[g] == 0:
        return
    wi = con.inv_mass[i]
    wj = con.inv_mass[j]
    w = wi + wj
    if w == 0.0:
        return
    closing = con.closing[g] != 0
    if con.via_on[k] != 0:
        di = con.via[k] - x[i]
        dj = con.via[k] - x[j]
        if closing:
            di = at_most(di, con.max_step)
            dj = at_most(dj, con.max_step)
        x[i] = x[i] + di
        x[j] = x[j] + dj
        return
    d = x[i] - x[j]
    length = wp.length(d)
    if length < 1.0e-7:
        return
    c = length - con.rest[k]
    kd = con.kind[k]
    alpha = con.stretch_compliance
    if kd == STRETCH:
        if c < 0.0:
            alpha = con.compress_compliance
    elif kd == BEND:
        alpha = con.bend_compliance
    elif closing:
        alpha = con.stitch_compliance
    at = alpha / (con.dt * con.dt)
    dl = (-c - at * con.lam[k]) / (w + at)
    if closing and (kd == STITCH or c > con.rest[k]):
        cap = con.max_step / w
        dl = wp.clamp(dl, -cap, cap)
    con.lam[k] = con.lam[k] + dl
    n = d / length
    x[i] = x[i] + n * (wi * dl)
    x[j] = x[j] - n * (wj * dl)


@wp.kernel
def solve_distance(start: int, con: Distances):
    """The constraints of one colour (no two share a vertex), a thread each."""
    project_distance(start + wp.tid(), con)


@wp.kernel
def solve_groups(group_start: wp.array[int], order: wp.array[int], con: Distances):
    """Several colours in one launch (solver.grouped_tail): a thread per group of their constraints
    that share vertices, each group's constraints one after another in colour order. Groups share
    no vertex, so this is what a launch per colour computes, with fewer launches."""
    t = wp.tid()
    for q in range(group_start[t], group_start[t + 1]):
        project_distance(order[q], con)


@wp.kernel
def solve_stitches(group_start: wp.array[int], order: wp.array[int], vertex_start: wp.array[int],
                   vertices: wp.array[int], corners: int, con: Distances):
    """The stitches, a thread per group of them that share vertices (solver.stitch_groups), each
    group's in colour order. A group of several stitches is a corner where three or more panels
    meet, whose vertices are one point of the garment: with `corners`, once sewn (and with no
    stitch of it closing through a via) they move together to their mass-weighted centroid, the
    projection of all its stitches at once (SimConfig.sewn_corners). One after another, each
    stitch pulled its pair together and the last one pulled the others apart again: at the centre
    front of rand_BXU7T7QSKQ (two collar ends, two torso fronts) every sweep ended with two of its
    three stitches 8 and 4 mm open."""
    t = wp.tid()
    a = group_start[t]
    b = group_start[t + 1]
    g = con.vgar[con.ij[order[a]][0]]
    if con.active[g] == 0:
        return
    corner = corners != 0 and b - a > 1 and con.closing[g] == 0
    for q in range(a, b):
        if con.via_on[order[q]] != 0:
            corner = False
    if corner:
        # the centroid weighted by mass; a vertex of infinite mass (inv_mass 0) is where it is
        total = wp.vec3(0.0)
        mass = float(0.0)
        pinned = int(0)
        point = wp.vec3(0.0)
        for q in range(vertex_start[t], vertex_start[t + 1]):
            w = con.inv_mass[vertices[q]]
            if w > 0.0:
                total = total + con.x[vertices[q]] / w
                mass = mass + 1.0 / w
            elif pinned == 0:
                pinned = 1
                point = con.x[vertices[q]]
        if pinned == 0:
            point = total / mass  # mass > 0: a group has vertices, and none of them is pinned
        for q in range(vertex_start[t], vertex_start[t + 1]):
            if con.inv_mass[vertices[q]] > 0.0:
                con.x[vertices[q]] = point
        return
    for q in range(a, b):
        project_distance(order[q], con)


@wp.kernel
def hold_attached(x: wp.array[wp.vec3], target_y: wp.array[float], attached: wp.array[int], vgar: wp.array[int],
                  active: wp.array[int], attach_on: wp.array[int]):
    """Attachment constraint: labelled vertices (waistbands, collars) keep their height and move
    freely in the horizontal plane, so the seam can still wrap around the body. `attach_on[g]` 2
    (while sewing) holds the vertices with `attached` 2, 1 (after sewing) those with 1 or 2.
    While sewing they only keep from sinking below their height: a collar's corners placed lower
    than the shoulder top, held there exactly, could not follow their shoulder seam over the
    shoulder, and the seam stalled 14 cm open on the chest and the back (rand_32U5CXUHGK)."""
    i = wp.tid()
    g = vgar[i]
    if attached[i] == 0 or active[g] == 0 or attach_on[g] == 0 or attached[i] < attach_on[g]:
        return
    p = x[i]
    y = target_y[i]
    if attach_on[g] == 2:
        y = wp.max(y, p[1])
    x[i] = wp.vec3(p[0], y, p[2])


@wp.func
def closest_bary(p: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """Barycentric coordinates of the point of triangle abc closest to p (Ericson, RTCD 5.1.5)."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = wp.dot(ab, ap)
    d2 = wp.dot(ac, ap)
    if d1 <= 0.0 and d2 <= 0.0:
        return wp.vec3(1.0, 0.0, 0.0)
    bp = p - b
    d3 = wp.dot(ab, bp)
    d4 = wp.dot(ac, bp)
    if d3 >= 0.0 and d4 <= d3:
        return wp.vec3(0.0, 1.0, 0.0)
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        t = d1 / (d1 - d3)
        return wp.vec3(1.0 - t, t, 0.0)
    cp = p - c
    d5 = wp.dot(ab, cp)
    d6 = wp.dot(ac, cp)
    if d6 >= 0.0 and d5 <= d6:
        return wp.vec3(0.0, 0.0, 1.0)
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        t = d2 / (d2 - d6)
        return wp.vec3(1.0 - t, 0.0, t)
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return wp.vec3(0.0, 1.0 - t, t)
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return wp.vec3(1.0 - v - w, v, w)


@wp.func
def is_partner(i: int, k: int, partner_offsets: wp.array[int], partners: wp.array[int]):
    for s in range(partner_offsets[i], partner_offsets[i + 1]):
        if partners[s] == k:
            return True
    return False


@wp.func
def excluded(i: int, a: int, b: int, c: int, partner_offsets: wp.array[int], partners: wp.array[int]):
    """Triangle abc does not collide with vertex i: it holds i or a vertex sewn to i."""
    if a == i or b == i or c == i:
        return True
    return (is_partner(i, a, partner_offsets, partners) or is_partner(i, b, partner_offsets, partners)
            or is_partner(i, c, partner_offsets, partners))


MAX_CANDIDATES = wp.constant(8)
# a batch's panel ids are garment-local + this × garment (BatchSolver.panel): distinct across
# garments for the same-panel filter, and local again for the per-garment overlap table
PANEL_ID_STRIDE = wp.constant(1000)


@wp.kernel
def collect_self_candidates(x: wp.array[wp.vec3], cloth: wp.array[wp.uint64], face_start: wp.array[int],
                            tri: wp.array[int], vgar: wp.array[int], active: wp.array[int],
                            partner_offsets: wp.array[int], partners: wp.array[int],
                            uv: wp.array[wp.vec2], panel: wp.array[int], filter_distance: wp.array[float], reach: float,
                            closing: wp.array[int], overlaps: wp.array[int], overlap_start: wp.array[int],
                            n_panels: wp.array[int],
                            cand: wp.array2d[int], cand_dist: wp.array2d[float], n_cand: wp.array[int]):
    """Broad phase, once per frame: for each vertex, the MAX_CANDIDATES nearest triangles of its
    garment (its BVH `cloth[g]`, whose faces start at `face_start[g]` in `tri`) within `reach`
    (thickness + the motion a frame may bring). The nearest, not the first the BVH yields: at 1 cm
    a layer 0.3 cm away has 10–14 triangles within reach, and whichever 8 came first could miss
    the one the vertex was about to pass through (dress_pencil: 309 crossing edges; with the
    nearest, 212). Left out: triangles of the vertex's seam neighbourhood, and triangles of its
    own panel with a corner within `filter_distance[g]` of it in the flat pattern (gathers and
    tight folds would otherwise fight their own neighbours forever); and while sewing, triangles
    of a panel placed on the vertex's own (`overlaps`, per garment a row-major panel × panel
    table from `overlap_start[g]`; cloth._placed_overlaps): which side of it the vertex is on
    is noise until the stitches have moved them apart.
    Sewing included: with no self contact while the stitches closed, a blouse's halves and its
    peplum passed through each other and stayed crossed (rand_3ZTDS7XSV1 at 1 cm: 505 crossing
    edges when sewn, 510 at the end; with it 242)."""
    i = wp.tid()
    n_cand[i] = 0
    g = vgar[i]
    if active[g] == 0:
        return
    p = x[i]
    pi = panel[i]
    ui = uv[i]
    first_panel = PANEL_ID_STRIDE * g
    row = overlap_start[g] + (pi - first_panel) * n_panels[g]
    sewing = closing[g] != 0
    ext = wp.vec3(reach)
    query = wp.mesh_query_aabb(cloth[g], p - ext, p + ext)
    local = int(0)
    n = int(0)
    while wp.mesh_query_next(query, local):
        f = face_start[g] + local
        a = tri[3 * f]
        b = tri[3 * f + 1]
        c = tri[3 * f + 2]
        if excluded(i, a, b, c, partner_offsets, partners):
            continue
        if panel[a] == pi and wp.length(uv[a] - ui) < filter_distance[g]:
            continue
        if sewing and overlaps[row + panel[a] - first_panel] != 0:
            continue
        bary = closest_bary(p, x[a], x[b], x[c])
        q = x[a] * bary[0] + x[b] * bary[1] + x[c] * bary[2]
        dist = wp.length(p - q)
        if dist > reach:
            continue
        slot = n
        if n < MAX_CANDIDATES:
            n += 1
        else:  # full: replace the farthest kept, if this one is nearer
            slot = int(0)
            for k in range(1, MAX_CANDIDATES):
                if cand_dist[i, k] > cand_dist[i, slot]:
                    slot = k
            if dist >= cand_dist[i, slot]:
                continue
        cand[i, slot] = f
        cand_dist[i, slot] = dist
    n_cand[i] = n


@wp.kernel
def self_contact(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], tri: wp.array[int], cand: wp.array2d[int],
                 n_cand: wp.array[int], radius: float, untangling: wp.array[int], reaction: int,
                 dx: wp.array[wp.vec3], react: wp.array[wp.vec3]):
    """Narrow phase, every substep: a vertex closer than `radius` to the inside of one of its
    candidate triangles is pushed out along the triangle normal (half the overlap: the triangle's
    own vertices take the other half in their turn), to the side it was on at the substep's start.
    With `reaction`, each push also moves the triangle's vertices the opposite way by their
    barycentric weights (accumulated in `react`, which apply_dx adds), so that a push conserves
    momentum as a contact force would.
    Only projections inside a triangle count, never onto an edge or corner. Vertices on an island
    being moved back through the cloth (`untangling`, gslc.sim.untangle) neither push nor are
    pushed: contact would hold them on the wrong side they are leaving."""
    i = wp.tid()
    dx[i] = wp.vec3(0.0)
    if untangling[i] != 0:
        return
    p = x[i]
    acc = wp.vec3(0.0)
    for k in range(n_cand[i]):
        f = cand[i, k]
        a = tri[3 * f]
        b = tri[3 * f + 1]
        c = tri[3 * f + 2]
        if untangling[a] != 0 or untangling[b] != 0 or untangling[c] != 0:
            continue
        pa = x[a]
        pb = x[b]
        pc = x[c]
        bary = closest_bary(p, pa, pb, pc)
        if bary[0] < 1.0e-3 or bary[1] < 1.0e-3 or bary[2] < 1.0e-3:
            continue
        q = pa * bary[0] + pb * bary[1] + pc * bary[2]
        dist = wp.length(p - q)
        if dist >= radius:
            continue
        nrm = wp.cross(pb - pa, pc - pa)
        ln = wp.length(nrm)
        if ln < 1.0e-9:
            continue
        nrm = nrm / ln
        # the side the vertex was on at the start of the substep: a vertex that has just passed
        # through is pushed back, not onward
        pq = x_prev[a] * bary[0] + x_prev[b] * bary[1] + x_prev[c] * bary[2]
        pn = wp.cross(x_prev[b] - x_prev[a], x_prev[c] - x_prev[a])
        side = wp.where(wp.dot(x_prev[i] - pq, pn) < 0.0, -1.0, 1.0)
        push = nrm * (side * 0.5 * (radius - dist))
        acc = acc + push
        if reaction != 0:
            wp.atomic_add(react, a, -bary[0] * push)
            wp.atomic_add(react, b, -bary[1] * push)
            wp.atomic_add(react, c, -bary[2] * push)
    dx[i] = acc


@wp.func
def push_without_kick(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], i: int, target: wp.vec3, n: wp.vec3,
                      keep_tangential: float):
    """Move vertex i to `target` (a contact push along unit normal n, friction included) without
    turning the push into velocity: the substep's displacement keeps the tangential part of the
    move to `target` and the outward normal part of the move before the push, and loses an inward
    one (an inelastic contact). Without this, separating two layers that came closer than the
    thickness would fling them apart, and a resting contact would never settle.
    `keep_tangential` < 1 damps the tangential velocity too (friction between cloth layers)."""
    un = wp.dot(x[i] - x_prev[i], n)
    w = target - x_prev[i]
    x[i] = target
    x_prev[i] = target - ((w - n * wp.dot(w, n)) * keep_tangential + n * wp.max(un, 0.0))


@wp.kernel
def apply_dx(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], dx: wp.array[wp.vec3], react: wp.array[wp.vec3],
             vgar: wp.array[int], keep_tangential: wp.array[float], near: wp.array[int],
             plane_n: wp.array[wp.vec3]):
    """Move each vertex by its layer push and its share of the reactions (self_contact). The body
    takes a reaction towards it: a layer lying on the body is not pushed into it (rand_XKACL0QM0G
    ended 0.29 cm inside at 3 cm with the whole reaction, 0.18 without)."""
    i = wp.tid()
    r = react[i]
    if near[i] != 0:
        r = r - plane_n[i] * wp.min(wp.dot(r, plane_n[i]), 0.0)
    d = dx[i] + r
    length = wp.length(d)
    if length > 0.0:
        push_without_kick(x, x_prev, i, x[i] + d, d / length, keep_tangential[vgar[i]])


@wp.func
def outward_normal(mesh: wp.uint64, face: int, u: float, v: float, sign: float, p: wp.vec3):
    """Unit normal of the body at its closest point to p, pointing from the body towards p
    (the face normal when p lies on the surface)."""
    d = p - wp.mesh_eval_position(mesh, face, u, v)
    dist = wp.length(d)
    n = wp.mesh_eval_face_normal(mesh, face)
    if dist > 1.0e-5:
        n = d / dist
        if sign < 0.0:
            n = -n
    return n


@wp.kernel
def body_planes(x: wp.array[wp.vec3], vgar: wp.array[int], active: wp.array[int],
                body: wp.uint64, reach: float, near: wp.array[int], plane_p: wp.array[wp.vec3],
                plane_n: wp.array[wp.vec3], crevice: wp.array[int], crevice_turn: float, crevice_frames: int,
                last_x: wp.array[wp.vec3], last_move: wp.array[wp.vec3], reversal: float,
                plane_hold: wp.array[int], hold_reach: float):
    """Broad phase, once per frame: the body's tangent plane under each vertex within `reach` of it
    (closest point on the body mesh, outward normal from the angle-weighted inside/outside test).
    The substeps collide against these planes: over the centimetre a vertex moves in a frame the
    body is nearly flat, and the BVH query is paid once per frame instead of once per substep.

    In a crevice (an armpit, a crotch) the closest point jumps between the facing surfaces from
    one frame to the next, and a vertex pushed out of one plane into the other surface cycles
    between them for ever (armpit cloth of rand_EU879KHOEO: the same 4 positions every 4 frames).
    So a vertex whose plane turned by more than `crevice_turn` (cosine) since the last frame asks
    the BVH every substep for the next `crevice_frames` frames (body_contact).

    The planes of a vertex pulled against the body from two sides can also differ by only a few
    degrees and still send it back and forth between two positions (a tight cuff under the
    forearm, rand_4RWBI2STH9: 0.44 cm every other frame, 6° between the planes). So a vertex near
    the body whose last frame's motion (more than `reversal` cm) went back the way the one before
    came (cosine below -0.5) keeps its plane for the next `crevice_frames` frames, as long as it
    stays within `hold_reach` of where the plane touches the body. (Not the exact contact: in
    mean_all's armpits, where arm and torso overlap, the exact query's side flips within a frame
    and threw held shoulder cloth 4.6 cm back and forth; successes took 150 → 460 frames.)"""
    i = wp.tid()
    g = vgar[i]
    was_near = near[i]
    near[i] = 0
    if crevice[i] > 0:
        crevice[i] = crevice[i] - 1
    if active[g] == 0:
        return
    moved = x[i] - last_x[i]
    came = last_move[i]
    last_x[i] = x[i]
    last_move[i] = moved
    p = x[i]
    if plane_hold[i] > 0:
        plane_hold[i] = plane_hold[i] - 1
        d = p - plane_p[i]
        h = wp.dot(d, plane_n[i])
        if was_near != 0 and h < reach and wp.length(d - plane_n[i] * h) < hold_reach:
            near[i] = 1
            return
        plane_hold[i] = 0
    q = wp.mesh_query_point_sign_normal(body, p, reach)
    if not q.result:
        return
    n = outward_normal(body, q.face, q.u, q.v, q.sign, p)
    if was_near != 0 and wp.dot(n, plane_n[i]) < crevice_turn:
        crevice[i] = crevice_frames
    lm = wp.length(moved)
    if was_near != 0 and lm > reversal and wp.dot(moved, came) < -0.5 * lm * wp.length(came):
        plane_hold[i] = crevice_frames
    near[i] = 1
    plane_p[i] = wp.mesh_eval_position(body, q.face, q.u, q.v)
    plane_n[i] = n


@wp.kernel
def stitch_vias(ij: wp.array[wp.vec2i], kind: wp.array[int], x: wp.array[wp.vec3], inv_mass: wp.array[float],
                vgar: wp.array[int], active: wp.array[int], closing: wp.array[int],
                body: wp.uint64, sewing_body: wp.uint64, through_arms: wp.array[int], reach: float,
                thickness: float, closed: float, via: wp.array[wp.vec3], via_on: wp.array[int]):
    """Once per frame, for each stitch: when the midpoint of its two vertices lies inside the body
    (within `reach` of the surface), the point `thickness` above the surface closest to it. A pair
    sewn around a limb (a sleeve's front and back edges on either side of the arm) then closes over
    the limb's surface, as GarmentCode's seams welded at the midpoint and dragged out of the body
    do, instead of stalling on both sides of it. Pairs of panels that pass through the arms while
    sewing ask the body less the arms then.

    Once the garment is sewn, a closed pair (gap under `closed`) whose midpoint is less than
    `thickness` inside is left to the body contact: a target there flipped on (pair pulled 0.3 cm
    out) and off (fabric pulled it back in) every frame, and a shirt's armpit seam swung 0.35 cm
    back and forth for 2,400 frames (shirt_mean). An open pair keeps its target: without one, a
    cuff seam 3.8 cm open under the forearm stalled, both vertices on the skin (rand_4RWBI2STH9)."""
    k = wp.tid()
    via_on[k] = 0
    if kind[k] != STITCH:
        return
    i = ij[k][0]
    j = ij[k][1]
    g = vgar[i]
    if active[g] == 0 or inv_mass[i] == 0.0 or inv_mass[j] == 0.0:
        return
    m = (x[i] + x[j]) * 0.5
    mesh = body
    if closing[g] != 0 and through_arms[i] != 0 and through_arms[j] != 0:
        mesh = sewing_body
    q = wp.mesh_query_point_sign_normal(mesh, m, reach)
    if not q.result or q.sign >= 0.0:
        return
    c = wp.mesh_eval_position(mesh, q.face, q.u, q.v)
    if closing[g] == 0 and wp.length(m - c) < thickness and wp.length(x[i] - x[j]) < closed:
        return
    via[k] = c + outward_normal(mesh, q.face, q.u, q.v, q.sign, m) * thickness
    via_on[k] = 1


@wp.func
def push_out_of_plane(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], i: int, c: wp.vec3, n: wp.vec3,
                      mu: float, thickness: float):
    """Push vertex i to `thickness` in front of the plane (c, n) with position-based Coulomb
    friction `mu`."""
    p = x[i]
    sd = wp.dot(p - c, n)
    if sd >= thickness:
        return
    depth = thickness - sd
    pn = p + n * depth
    moved = pn - x_prev[i]
    tangential = moved - n * wp.dot(moved, n)
    lt = wp.length(tangential)
    if lt > 0.0:
        if lt <= mu * depth:
            pn = pn - tangential
        else:
            pn = pn - tangential * (mu * depth / lt)
    push_without_kick(x, x_prev, i, pn, n, 1.0)


@wp.kernel
def body_contact(vertices: wp.array[int], x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], vgar: wp.array[int],
                 active: wp.array[int],
                 closing: wp.array[int], near: wp.array[int], plane_p: wp.array[wp.vec3],
                 plane_n: wp.array[wp.vec3], crevice: wp.array[int],
                 friction: wp.array[float], body: wp.uint64, sewing_body: wp.uint64, through_arms: wp.array[int],
                 sewn: wp.array[int], exact: int, sweep: int, thickness: float, radius: float):
    """Push vertices out to `thickness` above the body with position-based Coulomb friction: the
    tangential motion of this substep is cancelled up to `friction` × the push-out depth. The body
    is the tangent plane from body_planes, except with `exact`, in a crevice, and while a garment's
    stitches close (its panels then sweep several centimetres a frame around shoulders and hips):
    then every substep asks the BVH; while sewing, vertices marked `through_arms` ask
    `sewing_body` (the body less the parts they may pass through while being sewn). With `sweep`
    (the push inside each constraint sweep, just before the stitches) only the stitched vertices
    of sewn garments move: the pairs the stitches are about to close. A thread each of `vertices`
    (each vertex's push reads and writes only its own state, so which ones a launch visits changes
    nothing else)."""
    i = vertices[wp.tid()]
    g = vgar[i]
    if active[g] == 0 or (sweep != 0 and (closing[g] != 0 or sewn[i] == 0)):
        return
    # no friction on sewn vertices: it would cancel the stitch's own pull along the skin and hold
    # a seam that is pressed onto the body (a snug waistband) open
    mu = wp.where(sewn[i] != 0, 0.0, friction[g])
    if closing[g] != 0 or exact != 0 or crevice[i] != 0:
        mesh = body
        if closing[g] != 0 and through_arms[i] != 0:
            mesh = sewing_body
        p = x[i]
        q = wp.mesh_query_point_sign_normal(mesh, p, radius)
        if q.result:
            push_out_of_plane(x, x_prev, i, wp.mesh_eval_position(mesh, q.face, q.u, q.v),
                              outward_normal(mesh, q.face, q.u, q.v, q.sign, p), mu, thickness)
        return
    if near[i] == 0:
        return
    push_out_of_plane(x, x_prev, i, plane_p[i], plane_n[i], mu, thickness)


@wp.kernel
def update_velocity(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], v: wp.array[wp.vec3], vgar: wp.array[int],
                    active: wp.array[int], closing: wp.array[int], damping: float, closing_damping: float,
                    drag: float, max_speed: float, dt: float):
    """v from the substep's displacement; damped (more strongly while the stitches close, so the
    panels glide together rather than swing), slowed by quadratic drag (`drag` per cm: the factor
    exp(-drag |v| dt), GarmentCode's global damping); clamped to `max_speed` (cm/s)."""
    i = wp.tid()
    g = vgar[i]
    if active[g] == 0:
        v[i] = wp.vec3(0.0)
        return
    vi = (x[i] - x_prev[i]) / dt
    vi = vi * wp.where(closing[g] != 0, closing_damping, damping)
    s = wp.length(vi)
    if drag > 0.0:
        vi = vi * wp.exp(-drag * s * dt)
    if s > max_speed:
        vi = vi * (max_speed / s)
    v[i] = vi


@wp.kernel
def frame_stats(x: wp.array[wp.vec3], x_frame: wp.array[wp.vec3], vgar: wp.array[int], active: wp.array[int],
                box_lo: wp.array[wp.vec3], box_hi: wp.array[wp.vec3], static_threshold: float,
                stats: wp.array2d[float]):
    """Per garment: [0] vertices that moved more than `static_threshold` this frame, [1]
    non-finite vertices, [2] vertices outside garment g's box [box_lo[g], box_hi[g]] around the body."""
    i = wp.tid()
    g = vgar[i]
    p = x[i]
    if active[g] != 0:
        lo = box_lo[g]
        hi = box_hi[g]
        if wp.length(p - x_frame[i]) > static_threshold:
            wp.atomic_add(stats, g, 0, 1.0)
        if not wp.isfinite(p):
            wp.atomic_add(stats, g, 1, 1.0)
        if p[0] < lo[0] or p[1] < lo[1] or p[2] < lo[2] or p[0] > hi[0] or p[1] > hi[1] or p[2] > hi[2]:
            wp.atomic_add(stats, g, 2, 1.0)
    x_frame[i] = p


@wp.kernel
def stitch_gaps(seam: wp.array[wp.vec2i], x: wp.array[wp.vec3], vgar: wp.array[int], stats: wp.array2d[float]):
    """Per garment: [3] the largest distance between two sewn vertices."""
    k = wp.tid()
    i = seam[k][0]
    wp.atomic_max(stats, vgar[i], 3, wp.length(x[i] - x[seam[k][1]]))


@wp.kernel
def zero_stats(stats: wp.array2d[float]):
    g, c = wp.tid()
    stats[g, c] = 0.0


# ---------------------------------------------------------------- final measurements

@wp.kernel
def untangle_step(x: wp.array[wp.vec3], x_prev: wp.array[wp.vec3], direction: wp.array[wp.vec3],
                  untangling: wp.array[int], reach_left: wp.array[float], step: float, near: wp.array[int],
                  plane_p: wp.array[wp.vec3], plane_n: wp.array[wp.vec3], thickness: float):
    """Move island vertices `step` along their untangling direction, position and previous
    position alike: a shift, no velocity (gslc.sim.untangle). A vertex moves at most its
    `reach_left` in all: a piece that stays cut off (held by a seam, say) would otherwise be
    dragged on at the untangling speed for ever and tear its seams (metres apart, on the GPU).
    Nor does it move into the body: a vertex whose step goes towards its body plane (body_planes)
    and would end within `thickness` of it stops untangling for good (its reach spent); one moving
    away goes on, however close it is (cloth rests just under the thickness). Without that, sleeve pieces
    moved back through the layer they crossed went on into the arm and tore their seams open
    2–8 cm (H200, 2026-12-21: rand_L3B8Q4G92H, rand_32U5CXUHGK, rand_U1I21PGPP4 with cloth 4–7 cm
    inside the arm)."""
    i = wp.tid()
    if untangling[i] == 0:
        return
    s = wp.min(step, reach_left[i])
    if (near[i] != 0 and wp.dot(direction[i], plane_n[i]) < 0.0
            and wp.dot(x[i] + direction[i] * s - plane_p[i], plane_n[i]) < thickness):
        reach_left[i] = 0.0
        untangling[i] = 0
        direction[i] = wp.vec3(0.0)
        return
    x[i] = x[i] + direction[i] * s
    x_prev[i] = x_prev[i] + direction[i] * s
    reach_left[i] = reach_left[i] - s
    if reach_left[i] <= 0.0:
        untangling[i] = 0
        direction[i] = wp.vec3(0.0)


@wp.func
def segment_hits_triangle(p: wp.vec3, q: wp.vec3, a: wp.vec3, b: wp.vec3, c: wp.vec3):
    """Möller–Trumbore: does the segment pq cross triangle abc?"""
    d = q - p
    e1 = b - a
    e2 = c - a
    h = wp.cross(d, e2)
    det = wp.dot(e1, h)
    if wp.abs(det) < 1.0e-12:
        return False
    inv = 1.0 / det
    s = p - a
    u = inv * wp.dot(s, h)
    if u < 0.0 or u > 1.0:
        return False
    qv = wp.cross(s, e1)
    v = inv * wp.dot(d, qv)
    if v < 0.0 or u + v > 1.0:
        return False
    t = inv * wp.dot(e2, qv)
    return t > 0.0 and t < 1.0


@wp.kernel
def count_body_crossings(edges: wp.array[wp.vec2i], x: wp.array[wp.vec3], vgar: wp.array[int],
                         body: wp.uint64, counts: wp.array[int]):
    """Cloth edges that cross the body surface (GarmentCode's cloth-body intersection count)."""
    k = wp.tid()
    i = edges[k][0]
    j = edges[k][1]
    g = vgar[i]
    a = x[i]
    d = x[j] - a
    length = wp.length(d)
    if length < 1.0e-7:
        return
    hit = wp.mesh_query_ray(body, a, d / length, length)
    if hit.result:
        wp.atomic_add(counts, g, 1)


@wp.kernel
def self_crossings(edges: wp.array[wp.vec2i], x: wp.array[wp.vec3], vgar: wp.array[int], wanted: wp.array[int],
                   cloth: wp.array[wp.uint64], face_start: wp.array[int], tri: wp.array[int],
                   partner_offsets: wp.array[int], partners: wp.array[int], edge_face: wp.array[int]):
    """For each edge of a `wanted` garment, a cloth triangle it crosses that is not adjacent to it
    (nor to a vertex sewn to its ends), or -1: their count is GarmentCode's cloth
    self-intersection count, and the edges themselves cut the cloth along the intersection
    contours for untangling (gslc.sim.untangle)."""
    k = wp.tid()
    edge_face[k] = -1
    i = edges[k][0]
    j = edges[k][1]
    g = vgar[i]
    if wanted[g] == 0:
        return
    p = x[i]
    q = x[j]
    query = wp.mesh_query_aabb(cloth[g], wp.min(p, q), wp.max(p, q))
    local = int(0)
    while wp.mesh_query_next(query, local):
        f = face_start[g] + local
        a = tri[3 * f]
        b = tri[3 * f + 1]
        c = tri[3 * f + 2]
        if excluded(i, a, b, c, partner_offsets, partners) or excluded(j, a, b, c, partner_offsets, partners):
            continue
        if segment_hits_triangle(p, q, x[a], x[b], x[c]):
            edge_face[k] = f
            return


@wp.kernel
def body_distance(x: wp.array[wp.vec3], body: wp.uint64, radius: float, sd: wp.array[float]):
    """Signed distance of each vertex to the body (negative inside), `radius` where farther. Inside
    by the winding number: far from the surface the angle-weighted normal test is not reliable."""
    i = wp.tid()
    p = x[i]
    q = wp.mesh_query_point_sign_winding_number(body, p, radius)
    sd[i] = radius
    if q.result:
        dist = wp.length(p - wp.mesh_eval_position(body, q.face, q.u, q.v))
        sd[i] = wp.where(q.sign < 0.0, -dist, dist)
