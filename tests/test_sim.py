"""Cloth simulation (gslc.sim) on the CPU: small meshes triangulated here, the bundled skirt and
shirt at a coarse resolution on GarmentCode's mean_all body, broken garments, the CLI. GPU tests
are marked `gpu` and skip without CUDA. Warp compiles the kernels once (~10 s, cached in
~/.cache/warp)."""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

wp = pytest.importorskip("warp")

from gslc.boxmesh import BoxMesh  # noqa: E402
from gslc.ir import EdgeRef, Stitch  # noqa: E402
from gslc.parse import read_file  # noqa: E402
from gslc.sim import LABELS, SimConfig, drape, drape_many, load_body, mannequin  # noqa: E402
from gslc.sim.body import ARMS, MEAN_ALL, Body  # noqa: E402
from gslc.sim.cloth import STITCH, build_cloth, colour_constraints  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SKIRT = ROOT / "examples" / "rand_FPSMHLZATP.gsl.json"  # skirt with a waistband
SHIRT = ROOT / "examples" / "rand_51JWFTSYE7.gsl.json"  # sleeveless shirt
RES = 3.0  # cm: coarse, for the CI budget
FRAMES = 1000  # the shirt settles by frame ~830 under the protocol's slow dynamics
CFG = SimConfig()


def has_cuda() -> bool:
    from gslc.sim import available_devices

    return any(d.startswith("cuda") for d in available_devices())


def lowered(path, resolution=RES):
    from gslc.lower import lower

    return lower(read_file(path).garment, resolution=resolution, merge=False)


# ---------------------------------------------------------------- a scene triangulated here

def rect_panel(w, h, res):
    """A w × h rectangle meshed with `triangle`, boundary vertices first (counter-clockwise from
    the origin), and the index ranges of its four sides."""
    import triangle

    nx, ny = max(2, round(w / res)), max(2, round(h / res))
    b = np.concatenate([
        np.stack([np.linspace(0, w, nx + 1), np.zeros(nx + 1)], 1)[:-1],
        np.stack([np.full(ny + 1, w), np.linspace(0, h, ny + 1)], 1)[:-1],
        np.stack([np.linspace(w, 0, nx + 1), np.full(nx + 1, h)], 1)[:-1],
        np.stack([np.zeros(ny + 1), np.linspace(h, 0, ny + 1)], 1)[:-1]])
    seg = np.stack([np.arange(len(b)), (np.arange(len(b)) + 1) % len(b)], 1)
    t = triangle.triangulate({"vertices": b, "segments": seg}, f"pq30a{0.5 * res * res:.4f}Y")
    sides = {"right": np.arange(nx, nx + ny + 1), "left": np.r_[np.arange(2 * nx + ny, len(b)), 0],
             "top": np.arange(nx + ny, 2 * nx + ny + 1)}
    return t["vertices"], t["triangles"], sides


def tube(w=60.0, h=40.0, y0=75.0, z=20.0, res=2.0) -> BoxMesh:
    """Front (+z) and back (−z) rectangles sewn along both vertical sides (unmerged), top edge
    labelled `lower_interface`: a tube skirt around the hips."""
    v2, f, sides = rect_panel(w, h, res)
    nv = len(v2)
    verts, faces, rest = [], [], []
    for k, zz in enumerate((z, -z)):
        verts.append(np.stack([v2[:, 0] - w / 2, v2[:, 1] + y0, np.full(nv, zz)], 1))
        ff = f if zz > 0 else f[:, ::-1]  # both panels counter-clockwise seen from outside
        faces.append(ff + k * nv)
        rest.append(v2[ff])
    label = np.full(2 * nv, -1)
    label[sides["top"]] = label[sides["top"] + nv] = 0
    pairs = np.concatenate([np.stack([s, s + nv], 1) for s in (sides["right"], sides["left"])])
    return BoxMesh(np.concatenate(verts), np.concatenate(faces), np.concatenate(rest), np.concatenate([v2, v2]),
                   np.repeat([0, 1], nv), np.repeat([0, 1], len(f)), label, pairs, ("front", "back"),
                   ("lower_interface",), merged=False, resolution=res)


def box_body(size=(30.0, 60.0, 20.0), center=(0.0, 95.0, 0.0)) -> Body:
    import trimesh

    m = trimesh.creation.box(extents=size)
    return Body(np.asarray(m.vertices) + center, np.asarray(m.faces, dtype=np.int64), "box")


# ---------------------------------------------------------------- bodies

def test_mannequin_is_closed_outward_and_sized_like_mean_all():
    import trimesh

    b = mannequin()
    m = trimesh.Trimesh(b.vertices, b.faces, process=False)
    assert m.is_watertight and m.is_winding_consistent and m.volume > 0
    lo, hi = b.bounds
    assert lo[1] == pytest.approx(0.0, abs=1e-9) and hi[1] == pytest.approx(171.99, rel=0.02)
    # torso girth (perimeter of the section's convex hull, arms left out) at the waist and hips
    from scipy.spatial import ConvexHull

    for y, girth in ((110.0, 84.33), (88.0, 103.48)):
        seg = trimesh.intersections.mesh_plane(m, [0, 1, 0], [0, y, 0]).reshape(-1, 3)
        torso = seg[np.abs(seg[:, 0]) < 25][:, [0, 2]]
        assert ConvexHull(torso).area == pytest.approx(girth, rel=0.06)


def test_mannequin_follows_measurements():
    tall = mannequin({"height": 190.0, "waist": 100.0})
    assert tall.bounds[1][1] == pytest.approx(190.0, rel=0.02)
    assert tall.bounds[1][1] > mannequin().bounds[1][1]


def test_load_body_units_and_up_axis(tmp_path):
    path = tmp_path / "tri.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 2\nf 1 2 3\nf 1/1 3/1 4/1\n")
    b = load_body(path, units="m", up_axis="y")
    assert b.faces.tolist() == [[0, 1, 2], [0, 2, 3]]
    assert b.vertices[3].tolist() == [0, 0, 200]
    bz = load_body(path, units="cm", up_axis="z")  # z-up: (x, y, z) → (x, z, −y)
    assert bz.vertices[3].tolist() == [0, 2, 0] and bz.vertices[2].tolist() == [0, 0, -1]
    with pytest.raises(ValueError):
        load_body(path, units="inch")


def test_mean_all_loads_in_cm(body_obj):
    b = load_body(body_obj)
    assert b.bounds[1][1] == pytest.approx(171.99, abs=0.1) and b.bounds[0][1] == pytest.approx(0.0, abs=0.1)


# ---------------------------------------------------------------- constraints

def test_colouring_never_puts_two_constraints_on_one_vertex():
    c = build_cloth(tube(), ("lower_interface",))
    for k in range(c.n_colours):
        ij = c.con_ij[c.colour_offsets[k]:c.colour_offsets[k + 1]].ravel()
        assert len(np.unique(ij)) == len(ij)
    # stitches come last, in colours of their own
    kinds = c.con_kind
    first_stitch = np.argmax(kinds == STITCH)
    assert (kinds[first_stitch:] == STITCH).all() and first_stitch in c.colour_offsets
    rng = np.random.default_rng(0)
    ij = rng.integers(0, 50, size=(400, 2))
    ij = ij[ij[:, 0] != ij[:, 1]]
    col = colour_constraints(ij, 50)
    for k in np.unique(col):
        v = ij[col == k].ravel()
        assert len(np.unique(v)) == len(v)


def test_rest_lengths_come_from_the_flat_pattern():
    m = tube(res=2.0)
    c = build_cloth(m, ("lower_interface",))
    flat = np.linalg.norm(m.uv[c.edges[:, 0]] - m.uv[c.edges[:, 1]], axis=1)
    np.testing.assert_allclose(c.edge_rest, flat, rtol=1e-9)
    assert (c.con_rest[c.con_kind == STITCH] == 0).all() and c.attached.sum() == 2 * 31


def test_cloth_within_two_edges_across_a_seam_never_collides():
    # where a seam folds, the first row of cloth on one side rests on the second row of the other;
    # repelled, it pushed it every substep and the fold never settled
    from gslc.unionfind import components

    m = tube(res=4.0)
    c = build_cloth(m, ("lower_interface",))
    node = components(m.n_vertices, c.seam_pairs)  # closed seams: a sewn pair is one point
    nbrs = {}
    for i, j in node[c.edges]:
        nbrs.setdefault(i, set()).add(j)
        nbrs.setdefault(j, set()).add(i)

    def hops(src):  # breadth-first edge distance from src across closed seams
        dist, ring = {src: 0}, [src]
        for h in (1, 2, 3):
            ring = [j for i in ring for j in nbrs[i] if j not in dist]
            dist.update((j, h) for j in ring)
        return dist

    checked = 0
    for i in np.unique(c.seam_pairs[:, 0]):
        d = hops(node[i])
        excluded = set(c.partners[c.partner_offsets[i]:c.partner_offsets[i + 1]].tolist())
        other = np.where(m.vertex_panel != m.vertex_panel[i])[0]
        assert {j for j in other if d.get(node[j], 9) <= 2} <= excluded
        assert all(d.get(node[j], 9) <= 3 for j in other if j in excluded)
        checked += 1
    assert checked > 10


# ---------------------------------------------------------------- drapes

def test_tube_closes_around_a_box_and_stays_out_of_it():
    r = drape(tube(), box_body(), device="cpu", name="tube", max_frames=400)
    assert r.label in LABELS and r.frames > 0
    assert r.max_stitch_gap_cm < 0.5
    assert r.max_penetration_cm < CFG.body_thickness
    assert r.body_intersections == 0
    assert np.isfinite(r.vertices).all() and r.vertices.shape == (r.n_vertices, 3)
    assert r.closing_frames >= CFG.zero_gravity_frames


def cpu_mesh(vertices, faces) -> wp.Mesh:
    return wp.Mesh(points=wp.array(np.asarray(vertices, float), dtype=wp.vec3, device="cpu"),
                   indices=wp.array(np.asarray(faces, dtype=np.int32).ravel(), dtype=int, device="cpu"))


def test_a_stitch_across_a_limb_closes_on_the_surface_above_its_midpoint():
    # a sleeve's front and back edges either side of the arm: the straight closing path runs
    # through the arm; the stitch's target becomes the surface point above its midpoint (the top
    # of the arm), as GarmentCode's seams welded at the midpoint and dragged out of the body do.
    # A pair whose midpoint is outside the body keeps pulling straight.
    import trimesh

    from gslc.sim import kernels as K

    m = trimesh.creation.cylinder(radius=4.0, height=60.0, sections=96)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))  # along x
    arm = cpu_mesh(np.asarray(m.vertices) + [0.0, 100.0, 0.0], m.faces)
    x = np.array([[0.0, 103.0, 2.95], [0.0, 103.0, -2.95],  # either side of the arm, 1 cm below its top
                  [5.0, 110.0, 2.0], [5.0, 110.0, -2.0],  # above the arm
                  [-5.0, 103.85, 0.0], [-5.0, 103.85, 0.0],  # a closed pair 0.15 cm inside the arm's top
                  [-11.9, 103.85, 0.0], [-8.1, 103.85, 0.0]])  # a pair 3.8 cm open, its midpoint as deep
    ij = np.array([[0, 1], [2, 3], [4, 5], [6, 7]], np.int32)
    via = wp.zeros(4, dtype=wp.vec3, device="cpu")
    zeros = wp.array(np.zeros(8, np.int32), dtype=int, device="cpu")

    def vias(closing):
        via_on = wp.zeros(4, dtype=int, device="cpu")
        wp.launch(K.stitch_vias, 4, [wp.array(ij, dtype=wp.vec2i, device="cpu"),
                                     wp.array(np.full(4, STITCH, np.int32), dtype=int, device="cpu"),
                                     wp.array(x, dtype=wp.vec3, device="cpu"), wp.array(np.ones(8), dtype=float, device="cpu"),
                                     zeros, wp.array(np.ones(1, np.int32), dtype=int, device="cpu"),
                                     wp.array(np.array([closing], np.int32), dtype=int, device="cpu"),
                                     arm.id, arm.id, zeros,
                                     CFG.stitch_via_reach, CFG.body_thickness, CFG.stitch_tolerance, via, via_on],
                  device="cpu")
        return via_on.numpy().tolist()

    assert vias(closing=1) == [1, 0, 1, 1]
    # (the top of the 96-sided cylinder: within half a facet, 0.13 cm)
    np.testing.assert_allclose(via.numpy()[0], [0.0, 104.0 + CFG.body_thickness, 0.0], atol=0.13)
    # once sewn, a closed pair less than the thickness inside is left to the body contact: its
    # target flipped on and off every frame (shirt_mean's armpit seam, 0.35 cm back and forth for
    # 2,400 frames); a deeper one is still dragged out, and so is an open one (without its target
    # rand_4RWBI2STH9's cuff seam stalled 3.8 cm open under the forearm)
    assert vias(closing=0) == [1, 0, 0, 1]
    np.testing.assert_allclose(via.numpy()[0], [0.0, 104.0 + CFG.body_thickness, 0.0], atol=0.13)


def test_protocol_dynamics_are_garmentcodes_and_physical_gravity_is_an_option():
    # the tube sewn around the box, then held for nothing (no attachments) and let fall past it:
    # GarmentCode's 9.81 cm/s² under drag and a 25 cm/s cap moves it centimetres in 60 frames of
    # gravity, physical gravity about a metre (free fall: 981/2 · 1 s² ≈ 490 cm, less the damping)
    body = box_body()
    mesh = tube()
    cfg = SimConfig(attachment_labels=())
    frames = cfg.zero_gravity_frames + 60
    slow = drape(mesh, body, cfg, device="cpu", name="slow", max_frames=frames)
    fast = drape(mesh, body, cfg.with_physical_gravity(), device="cpu", name="fast", max_frames=frames)
    assert cfg.gravity == 9.81 and cfg.max_speed == 25.0 and cfg.drag == 0.25
    assert 0.0 <= slow.drop_cm < 10.0, slow.drop_cm
    assert fast.drop_cm > 50.0, fast.drop_cm


@pytest.fixture(scope="module")
def mean_all(body_obj):
    return load_body(body_obj, segmentation=body_obj.parent / "ggg_body_segmentation.json")


def test_segmentation_labels_mean_all_arms(body_obj):
    b = load_body(body_obj, segmentation=body_obj.parent / "ggg_body_segmentation.json")
    assert len(b.face_part) == len(b.faces) and {"left_arm", "right_arm", "body"} <= set(b.part_names)
    centre = b.vertices[b.faces].mean(axis=1)
    left = centre[b.face_part == b.part_names.index("left_arm")]
    right = centre[b.face_part == b.part_names.index("right_arm")]
    assert len(left) > 1000 and len(right) > 1000
    # the arms hang on either side of the torso (mean_all faces +z: its left arm is at +x)
    assert (left[:, 0] > 10).all() and (right[:, 0] < -10).all()
    kept = b.faces_without(ARMS)
    assert len(kept) == len(b.faces) - len(left) - len(right)
    plain = load_body(body_obj)  # without a segmentation the filter has nothing to leave out
    assert plain.face_part is None and len(plain.faces_without(ARMS)) == len(plain.faces)


def test_segmentation_must_fit_the_body(body_obj, tmp_path):
    bad = tmp_path / "seg.json"
    bad.write_text(json.dumps({"left_arm": [0, 10 ** 7]}))
    with pytest.raises(ValueError, match="outside"):
        load_body(body_obj, segmentation=bad)


def test_mannequin_arms_are_parts():
    b = mannequin()
    arms = np.isin(b.face_part, [b.part_names.index(a) for a in ARMS])
    assert arms.sum() > 0 and len(b.faces_without(ARMS)) == len(b.faces) - arms.sum()
    # arm tubes start at the shoulders: none of their faces is near the body's midline
    x = b.vertices[b.faces[arms]][..., 0]
    assert (np.abs(x) > 0.35 * MEAN_ALL["shoulder_w"]).all()


def test_only_sleeves_collide_with_arms_while_sewing():
    c = build_cloth(replace(tube(), panel_names=("left_sleeve_f", "back")))
    assert (c.through_arms == (c.panel == 1)).all()
    # a panel label says it first: a trouser cuff labelled `leg` is no sleeve; an `arm` panel is one
    c = build_cloth(replace(tube(), panel_names=("pant_l_cuff_f", "back"), panel_labels=("leg", "arm")))
    assert (c.through_arms == (c.panel == 0)).all()


@pytest.fixture(scope="module")
def skirt_and_shirt(mean_all):
    return drape_many([lowered(SKIRT), lowered(SHIRT)], mean_all, CFG, "cpu", ["skirt", "shirt"],
                      max_frames=FRAMES)


def check_drape(r):
    assert r.max_stitch_gap_cm < 0.5, r  # stitches closed: < 5 mm
    # nothing deeper in the body than the thickness (to float32 rounding: since the seams are pushed
    # out inside each sweep, rand_XKACL0QM0G's deepest vertex sits at 0.3000007 cm)
    assert r.max_penetration_cm <= CFG.body_thickness + 1e-5, r
    assert r.static or r.label == "static_equilibrium", r
    assert r.body_intersections <= CFG.max_body_intersections
    lo, hi = np.percentile(r.vertices[:, 1], [1, 99])
    return lo, hi


def test_skirt_drapes_on_mean_all(skirt_and_shirt):
    r = skirt_and_shirt[0]
    lo, hi = check_drape(r)
    assert r.success, r
    assert r.release_frame is not None  # the waistband was held, then let go
    assert 95 < hi < 115 and lo < 30  # hangs from the waist towards the feet


def test_shirt_is_sewn_and_labelled_truthfully(skirt_and_shirt):
    r = skirt_and_shirt[1]
    lo, hi = check_drape(r)
    on_torso = 80 < lo and hi < 150
    assert r.success == on_torso, r  # "success" only for a shirt still on the torso ...
    if not on_torso:
        assert r.label == "fell_off" and r.drop_cm > SimConfig().max_drop  # ... else it says it fell


def test_shirt_stays_on_the_torso(skirt_and_shirt):
    # it slid off while its collars were free during sewing: its shoulder seams slid to armpit height
    assert skirt_and_shirt[1].success, skirt_and_shirt[1]


def test_dress_settles_only_with_the_crevice_rule(mean_all, shared_dir):
    # rand_XKACL0QM0G (a sleeveless collared top sewn to a waistband and skirt): without the
    # crevice rule (vertices whose tangent plane turns by more than 60° in a frame collide with
    # the exact body for 60 frames) its torso and collar panels still move up to 1.7 cm a frame
    # at frame 800 and it never settles (static_equilibrium at 2,400); with it the dress is static
    # by frame ~350. (rand_EU879KHOEO's armpit cloth, the rule's first case, settles without it
    # since collars may rise while sewing, and rand_A06Y5MIHA8's sleeve, its second, since cloth
    # also collides with itself while sewing.) Tested with open seams pinned by full friction
    # after sewing, as before that rule: with seams sliding the dress settles too (337 frames),
    # but its deepest vertex ends 0.39 cm inside the body, past check_drape's 0.3 cm
    settles_only_with(lowered_shared(shared_dir, "rand_XKACL0QM0G"), mean_all,
                      replace(CFG, open_seam_friction=CFG.friction), crevice_turn_deg=180.0)


def test_crevice_and_reversal_rules_mark_vertices():
    # body_planes, once a frame: a vertex whose tangent plane turned by more than crevice_turn_deg
    # (here from a box's top face to its side, 90°) collides with the exact body for
    # crevice_frames; one whose motion reversed keeps its plane (plane_hold) as long; a vertex
    # gliding along one face gets neither
    import trimesh

    from gslc.sim import kernels as K

    box = trimesh.creation.box(extents=(10.0, 10.0, 10.0))
    body = cpu_mesh(box.vertices, box.faces)
    frames = [np.array([[4.5, 5.5, 0.0], [-4.0, 5.5, 0.0], [0.0, 5.5, 2.0]]),  # over the top face
              np.array([[5.5, 4.5, 0.0], [-3.5, 5.5, 0.0], [0.0, 5.5, 2.5]]),  # round the edge; along; along
              np.array([[5.5, 4.4, 0.0], [-3.0, 5.5, 0.0], [0.0, 5.5, 2.0]])]  # still; along; back
    z = {k: wp.zeros(3, dtype=t, device="cpu") for k, t in
         [("near", int), ("crevice", int), ("hold", int), ("p", wp.vec3), ("n", wp.vec3), ("last", wp.vec3),
          ("move", wp.vec3)]}
    z["last"].assign(frames[0])
    seen = []
    for x in frames:
        wp.launch(K.body_planes, 3, [wp.array(x, dtype=wp.vec3, device="cpu"), wp.zeros(3, dtype=int, device="cpu"),
                                     wp.array(np.ones(1, np.int32), dtype=int, device="cpu"),
                                     body.id, 3.0, z["near"], z["p"], z["n"],
                                     z["crevice"], float(np.cos(np.radians(CFG.crevice_turn_deg))), CFG.crevice_frames,
                                     z["last"], z["move"], CFG.reversal_cm, z["hold"], CFG.frame_margin], device="cpu")
        seen.append((z["crevice"].numpy().tolist(), z["hold"].numpy().tolist()))
    assert seen[0] == ([0, 0, 0], [0, 0, 0])
    assert seen[1] == ([CFG.crevice_frames, 0, 0], [0, 0, 0])  # the plane turned 90°
    assert seen[2] == ([CFG.crevice_frames - 1, 0, 0], [0, 0, CFG.crevice_frames])  # counting down; reversed


def test_cloth_swinging_between_two_planes_settles(mean_all, shared_dir):
    # rand_8SWXQWLQB8 (trousers): the sewn crotch junction in the cleft between the buttocks moved
    # 0.2 cm sideways and back every frame between two tangent planes a few degrees apart, which
    # the 60° crevice rule does not catch; a vertex near the body whose motion reverses from one
    # frame to the next now keeps its plane for 60 frames, and it settles by frame ~120. The push
    # of the seams inside each sweep (sweep_contact) settles it too (frame 123 without the reversal rule), so
    # the garment keeps swinging only with both off
    settles_only_with(lowered_shared(shared_dir, "rand_8SWXQWLQB8"), mean_all, reversal_cm=0.0, sweep_contact=False)


@pytest.fixture(scope="module")
def tight_sleeves(mean_all, shared_dir):
    """rand_UHIWZWT994 (sleeves narrower than the forearm) at 3 cm for 600 frames under CFG with
    the given changes, each setting draped once."""
    mesh = lowered_shared(shared_dir, "rand_UHIWZWT994")
    drapes = {}

    def drape_with(**changes):
        key = tuple(sorted(changes.items()))
        if key not in drapes:
            drapes[key] = drape(mesh, mean_all, replace(CFG, **changes), "cpu", "garment", max_frames=600)
        return drapes[key]

    return drape_with


def test_open_seams_slide_until_closed(tight_sleeves):
    # rand_UHIWZWT994 (a shirt with sleeves narrower than the forearm) ends sewing with a sleeve
    # seam still 8 cm open; under full body friction the stiff stitches drag one sleeve edge
    # round the arm while the other stays pinned, and the seam stays open (stitches_open). With
    # the sewing friction kept until every seam is within open_seam_gap, the panels slide and
    # the seam closes. (At 3 cm the push of the seams in each sweep closes it under full friction
    # too, so the rule is checked with that push off; and with the torso passing through the arms
    # while sewing, as when the rule was found: by default the seam closes to 9.4 mm, but 3 cm
    # chords then cross the forearm, 39 edges)
    # (6 mm at 3 cm: over the 5 mm a success needs, which the protocol's 1 cm meets)
    r = tight_sleeves(sweep_contact=False, sewing_ignores=ARMS)
    assert r.static and r.max_stitch_gap_cm < 0.7 and r.body_intersections <= CFG.max_body_intersections, r
    pinned = tight_sleeves(sweep_contact=False, sewing_ignores=ARMS, open_seam_friction=CFG.friction)
    assert pinned.label == "stitches_open" and pinned.max_stitch_gap_cm > CFG.open_seam_gap, pinned


def test_seams_close_over_the_body_within_each_sweep(tight_sleeves):
    # rand_UHIWZWT994's sleeves end narrower than the forearm they sit on: the tight fabric pulls
    # the sleeve seam into the arm in every sweep. Pushed out only after the sweeps, the seam was
    # closed inside the arm by the stitches and opened again by the push, every substep
    # (stitches_open at 1 cm, 1.9 cm). Pushed out between the fabric and the stitches of each
    # sweep, it closes over the arm
    r = tight_sleeves()
    assert r.success and r.max_stitch_gap_cm < 0.2, r
    after = tight_sleeves(sweep_contact=False)
    assert after.max_stitch_gap_cm > 0.5, after


def lowered_shared(shared_dir, name) -> BoxMesh:
    from gslc.codec.garmentcode import encode
    from gslc.lower import lower

    spec = json.loads(next(shared_dir.glob(f"sampled/*/{name}_specification.json")).read_text())
    return lower(encode(spec)[0], resolution=RES, merge=False)


def settles_only_with(mesh, body, cfg=CFG, **rule_off):
    """The garment drapes successfully and is static within 600 frames under `cfg`, and with the
    rule turned off (`rule_off`, SimConfig fields) is still moving 100 frames later."""
    r = drape(mesh, body, cfg, "cpu", "garment", max_frames=600)
    check_drape(r)
    assert r.success and r.static, r
    off = drape(mesh, body, replace(cfg, **rule_off), "cpu", "garment", max_frames=r.frames + 100)
    assert not off.static, off


def test_batch_matches_single_garments(mean_all, skirt_and_shirt):
    skirt, shirt = skirt_and_shirt
    assert shirt.frames < skirt.frames  # so the skirt goes on in a second solve, with the second shirt
    out = drape_many([lowered(SHIRT), lowered(SKIRT), lowered(SHIRT)], mean_all, CFG, "cpu",
                     ["shirt", "skirt", "shirt2"], batch_size=2, max_frames=FRAMES)
    # garments of a batch share the body and nothing else: each drapes exactly as alone (they once
    # sat 4 m apart, and float32 rounding far from the origin kept them from becoming static), also
    # when it moves on to another solve half way
    for solo, batched in zip((shirt, skirt, shirt), out):
        assert (batched.label, batched.frames, batched.closing_frames) == (solo.label, solo.frames, solo.closing_frames)
        np.testing.assert_array_equal(batched.vertices, solo.vertices)
        # and measures them alike (the crossing counts query the garment's own BVH, refitted last)
        assert (batched.self_intersections, batched.body_intersections) == (solo.self_intersections,
                                                                            solo.body_intersections)
        assert batched.max_stitch_gap_cm < 0.5


def test_grouped_colours_drape_as_one_launch_per_colour(mean_all, skirt_and_shirt, monkeypatch):
    # the last colours of each block run as one launch (a thread per group of constraints that
    # share vertices, in colour order): fewer launches, the same arithmetic in the same order
    from gslc.sim import solver as S

    skirt, shirt = skirt_and_shirt
    cloths = [build_cloth(lowered(m), CFG.attachment_labels) for m in (SKIRT, SHIRT)]
    grouped = S.BatchSolver(cloths, mean_all, CFG, "cpu").sweep_plan
    monkeypatch.setattr(S, "MAX_GROUP", 0)  # no group is that small: a launch per fabric colour
    per_colour = S.BatchSolver(cloths, mean_all, CFG, "cpu").sweep_plan
    assert [len(block) for block in per_colour] == [max(c.n_fabric_colours for c in cloths), 1]
    assert len(grouped[0]) <= len(per_colour[0]) - 2
    ungrouped = drape_many([lowered(SKIRT), lowered(SHIRT)], mean_all, CFG, "cpu", ["skirt", "shirt"],
                           max_frames=FRAMES)
    for a, b in zip((skirt, shirt), ungrouped):
        assert (a.label, a.frames) == (b.label, b.frames)
        np.testing.assert_array_equal(a.vertices, b.vertices)


def test_a_sewn_corner_closes_as_one_point():
    # four vertices joined by a chain of three stitches (two collar ends and two torso fronts at a
    # centre front): once sewn they move together to their mass-weighted centroid (to a vertex of
    # infinite mass, if one is); while the seams close, each stitch is projected in turn
    # (rate-limited), which leaves the chain open
    import warp as wp

    from gslc.sim import kernels as K
    from gslc.sim.solver import stitch_groups

    ij = np.array([[0, 1], [4, 5], [2, 3], [1, 2]])  # colour order: two pairs, a lone stitch, then the chain's link
    x0 = np.array([[-1.0, 0, 0], [0, 0.5, 0], [0.2, -0.5, 0], [1.0, 0, 0], [5.0, 0, 0], [6.0, 0, 0]])
    # the chain 0-1-2-3 (constraints 0, 3, 2) is one group, the lone stitch 4-5 another
    group_start, order, vertex_start, vertices = stitch_groups(ij, 0, 4)
    assert sorted(order[group_start[k]:group_start[k + 1]].tolist() for k in range(2)) == [[0, 2, 3], [1]]

    def stitched(closing, inv_mass):
        x = wp.array(x0, dtype=wp.vec3, device="cpu")
        con = K.Distances()
        con.ij, con.rest = wp.array(ij.astype(np.int32), dtype=wp.vec2i, device="cpu"), wp.zeros(4, dtype=float, device="cpu")
        con.kind, con.lam = wp.full(4, 2, dtype=int, device="cpu"), wp.zeros(4, dtype=float, device="cpu")
        con.x, con.inv_mass = x, wp.array(inv_mass, dtype=float, device="cpu")
        con.vgar, con.active = wp.zeros(6, dtype=int, device="cpu"), wp.ones(1, dtype=int, device="cpu")
        con.closing = wp.full(1, closing, dtype=int, device="cpu")
        con.stretch_compliance, con.compress_compliance, con.bend_compliance, con.stitch_compliance = 1e-8, 2e-7, 2e-5, 0.0
        con.via, con.via_on = wp.zeros(4, dtype=wp.vec3, device="cpu"), wp.zeros(4, dtype=int, device="cpu")
        con.max_step, con.dt = 0.1, 1 / 600
        arrays = [wp.array(a, dtype=int, device="cpu") for a in (group_start, order, vertex_start, vertices)]
        wp.launch(K.solve_stitches, 2, arrays + [1, con], device="cpu")
        return x.numpy()

    inv_mass = np.array([1.0, 2.0, 1.0, 1.0, 1.0, 1.0])
    out = stitched(0, inv_mass)
    np.testing.assert_allclose(out[4:, 0], [5.5, 5.5], atol=2e-3)  # a lone stitch: its pair meets (to the compliance)
    centroid = (x0[:4] / inv_mass[:4, None]).sum(axis=0) / (1.0 / inv_mass[:4]).sum()
    np.testing.assert_allclose(out[:4], np.tile(centroid, (4, 1)), atol=1e-5)
    pinned = inv_mass.copy()
    pinned[2] = 0.0
    np.testing.assert_allclose(stitched(0, pinned)[:4], np.tile(x0[2], (4, 1)), atol=1e-6)
    out = stitched(1, inv_mass)  # while closing: each projection closes a pair by 0.1 cm at most
    np.testing.assert_allclose(out[4:, 0], [5.05, 5.95], atol=1e-5)
    assert np.linalg.norm(out[0] - out[1]) > 0.5


def test_sewn_corners_close_a_collar_on_two_torso_fronts(mean_all, shared_dir):
    # rand_BXU7T7QSKQ's collar ends meet both torso fronts at the centre front neck: stitched one
    # after another, that corner stayed ~7 mm open at every frame (every other seam closed); moved
    # as one point once sewn, it closes
    mesh = lowered_shared(shared_dir, "rand_BXU7T7QSKQ")
    corners = drape(mesh, mean_all, CFG, "cpu", "garment", max_frames=300)
    in_turn = drape(mesh, mean_all, replace(CFG, sewn_corners=False), "cpu", "garment", max_frames=300)
    assert corners.static and in_turn.static
    assert corners.max_stitch_gap_cm < 0.1 < 0.5 < in_turn.max_stitch_gap_cm, (corners, in_turn)


def test_layer_friction_rises_at_late_frames(mean_all):
    from gslc.sim.solver import BatchSolver

    cloth = build_cloth(lowered(SHIRT), CFG.attachment_labels)
    keep = {}
    for late in (3, 10):
        solver = BatchSolver([cloth], mean_all, replace(CFG, late_frames=late), "cpu")
        solver.run(max_frames=5)
        keep[late] = solver.h_self_keep[0]
        assert solver.take([0])[0].switches["h_self_keep"] == keep[late]  # carried to another solve
    assert keep == {3: np.float32(1.0 - CFG.late_self_friction), 10: np.float32(1.0 - CFG.self_friction)}


def test_crossings_are_counted_at_the_final_positions(mean_all):
    # a garment's frames refit its cloth BVH only while it is active, so the final measurement
    # must refit it: a BVH left at earlier positions misses crossings (and once did)
    from gslc.sim.solver import BatchSolver

    cloth = build_cloth(lowered(SHIRT), CFG.attachment_labels)
    crumpled = cloth.positions + np.random.default_rng(0).normal(0.0, 3.0, cloth.positions.shape)
    fresh = BatchSolver([replace(cloth, positions=crumpled)], mean_all, CFG, "cpu").measure()[0]
    finished = BatchSolver([cloth], mean_all, CFG, "cpu")
    finished.h_active[:] = 0
    finished.x.assign(crumpled)
    moved = finished.measure()[0]
    assert fresh["self_intersections"] > 100
    assert (moved["self_intersections"], moved["body_intersections"]) == (fresh["self_intersections"],
                                                                          fresh["body_intersections"])


def test_broken_garment_returns_a_failure_label(mean_all):
    g = read_file(SHIRT).garment
    # sew the front hem to the back collar: across the body, a seam that cannot close
    front = next(p for p in g.panels if p.name == "left_ftorso")
    back = next(p for p in g.panels if p.name == "right_btorso")
    hem = int(np.argmin([(front.vertices[i][1] + front.vertices[(i + 1) % len(front.vertices)][1])
                         for i in range(len(front.edges))]))
    collar = next(i for i, e in enumerate(back.edges) if e.label == "right_collar")
    bad = replace(g, stitches=g.stitches + (Stitch(EdgeRef(front.name, hem), EdgeRef(back.name, collar)),))
    from gslc.lower import lower

    r = drape(lower(bad, resolution=RES, merge=False), mean_all, device="cpu", name="broken", max_frames=300)
    assert not r.success and r.label in LABELS and r.label != "success"
    assert r.failures and r.label == r.failures[0]


def test_garmentcode_success_excuses_only_the_stricter_checks():
    from gslc.sim.result import DrapeResult, classify

    def classified(**fields):
        r = DrapeResult("g", False, "success", n_edges=1000, **fields)
        classify(r, CFG, merged=False)
        return r

    open_seam = classified(static=True, max_stitch_gap_cm=2.0)
    assert (open_seam.label, open_seam.success, open_seam.garmentcode_success) == ("stitches_open", False, True)
    unsettled = classified(static=False, max_stitch_gap_cm=2.0)  # stitches_open first, but never static either
    assert (unsettled.label, unsettled.garmentcode_success) == ("stitches_open", False)
    tangled = classified(static=True, self_intersections=CFG.max_self_intersections + 1)
    assert not tangled.garmentcode_success and tangled.to_dict()["garmentcode_success"] is False
    assert classified(static=True).garmentcode_success
    # success as a user sees it: seams under 5 mm, no cloth deeper inside the body than the thickness
    assert classified(static=True, max_stitch_gap_cm=0.49).success
    assert classified(static=True, max_stitch_gap_cm=0.6).label == "stitches_open"
    inside = classified(static=True, max_penetration_cm=CFG.body_thickness + 0.1)
    assert (inside.label, inside.success, inside.garmentcode_success) == ("cloth_inside_body", False, True)
    assert classified(static=True, max_penetration_cm=CFG.body_thickness).success


def test_unsimulatable_inputs_come_back_as_crashes(mean_all):
    m = tube()
    empty = replace(m, faces=np.zeros((0, 3), dtype=np.int64), face_rest=np.zeros((0, 3, 2)))
    nan = replace(m, vertices=np.full_like(m.vertices, np.nan))
    out = drape_many([empty, ValueError("could not lower"), nan], mean_all, CFG, "cpu", ["a", "b", "c"],
                     max_frames=5)
    assert [r.label for r in out] == ["crashes"] * 3
    assert "could not lower" in out[1].detail and not any(r.success for r in out)


# ---------------------------------------------------------------- command line

def test_cli_sim_writes_mesh_report_and_summary(tmp_path):
    from gslc.cli import main

    bad = tmp_path / "bad.gsl.json"
    bad.write_text('{"meta": {"version": "1.0"}, "panels": []')
    out = tmp_path / "out"
    rc = main(["sim", str(SHIRT), str(bad), "-o", str(out), "--resolution", "4", "--frames", "30", "-q"])
    assert rc == 1  # not static after 30 frames, and one unreadable file: reported, not raised
    report = json.loads((out / "rand_51JWFTSYE7.sim.json").read_text())
    assert report["label"] in LABELS and report["frames"] == 30
    assert (out / "rand_51JWFTSYE7.obj").read_text().count("\nv ") == report["n_vertices"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["garments"] == 2 and summary["labels"].get("crashes") == 1
    # GarmentCode's labels excuse only stitches_open and fell_off: neither a crash nor a garment
    # still moving at frame 30 passes them
    assert summary["garmentcode_success"] == sum(r["garmentcode_success"] for r in summary["results"]) == 0
    assert "| 2 | 0 | 0.0% | 0 (0.0%) |" in (out / "summary.md").read_text()


def test_cli_sim_shirt_on_mean_all_with_segmentation(tmp_path, body_obj, shared_dir):
    """`--pass-through-arms --segmentation` lets the shirt's torso pass the arms while sewing: it drapes."""
    from gslc.cli import main

    out = tmp_path / "out"
    seg = shared_dir / "bodies" / "ggg_body_segmentation.json"
    rc = main(["sim", str(SHIRT), "-o", str(out), "--body", str(body_obj), "--segmentation", str(seg),
               "--pass-through-arms", "--resolution", "3", "--frames", "1100", "-q"])  # it settles by frame ~950
    report = json.loads((out / "rand_51JWFTSYE7.sim.json").read_text())
    assert (rc, report["label"]) == (0, "success")
    assert report["max_stitch_gap_cm"] < 0.5


def test_cli_sim_usage_errors(tmp_path, capsys):
    from gslc.cli import main

    assert main(["sim", str(tmp_path / "missing.gsl.json"), "-o", str(tmp_path)]) == 2
    assert main(["sim", str(SHIRT), "-o", str(tmp_path), "--resolution", "0"]) == 2
    assert main(["sim", str(SHIRT), "-o", str(tmp_path), "--body", str(tmp_path / "nobody.obj")]) == 2
    assert main(["sim", str(SHIRT), "-o", str(tmp_path), "--body", str(tmp_path / "nobody.obj"),
                 "--pass-through-arms"]) == 2
    assert "needs --segmentation" in capsys.readouterr().err


def test_cli_sim_stops_when_it_cannot_write(tmp_path, capsys):
    from gslc.cli import main

    blocker = tmp_path / "out"
    blocker.write_text("a file where the output folder should be")
    rc = main(["sim", str(SHIRT), str(SKIRT), "-o", str(blocker), "--resolution", "4", "--frames", "3", "-q"])
    err = capsys.readouterr().err
    assert rc == 2 and "error[GSL903]" in err and "Traceback" not in err  # refused before anything is draped
    assert blocker.read_text() == "a file where the output folder should be"


# ---------------------------------------------------------------- GPU

@pytest.mark.gpu
@pytest.mark.skipif(not has_cuda(), reason="needs CUDA")
def test_cuda_drape_matches_cpu(mean_all, skirt_and_shirt):
    r = drape(lowered(SKIRT), mean_all, CFG, device="cuda", name="skirt", max_frames=FRAMES)
    check_drape(r)
    assert r.label == skirt_and_shirt[0].label and r.device.startswith("cuda")


def test_panels_pass_through_the_arms_while_sewing():
    """A tube skirt whose side seams close across two "arm" boxes: with the arms' faces labelled,
    the seams close through them with `sewing_ignores=ARMS` (GarmentCode's body collision filters);
    unlabelled, or with the default (no part ignored), they stall."""
    parts = [box_body()] + [box_body((8.0, 20.0, 10.0), (side * 21.0, 95.0, 0.0)) for side in (-1, 1)]
    v = np.concatenate([p.vertices for p in parts])
    f = np.concatenate([p.faces + 8 * k for k, p in enumerate(parts)])
    labels = np.repeat([0, 1, 2], [len(p.faces) for p in parts])
    body = Body(v, f, "box with arms", labels, ("body", "right_arm", "left_arm"))
    plain = Body(v, f, "box with unlabelled arms")
    filtered = replace(CFG, sewing_ignores=ARMS)
    sewn = drape(tube(), body, filtered, max_frames=40)
    stalled = drape(tube(), plain, filtered, max_frames=40)
    blocked = drape(tube(), body, CFG, max_frames=40)  # the default: no part is passed through
    assert blocked.max_stitch_gap_cm > CFG.max_stitch_gap
    assert sewn.max_stitch_gap_cm < CFG.stitch_tolerance
    assert stalled.max_stitch_gap_cm > CFG.max_stitch_gap


def test_collars_are_held_while_sewing():
    """Labels in `sewing_attachment_labels` keep from sinking below their placed height from the
    first frame (the others are held only once the stitches are closed)."""
    m = tube()
    top = m.label_mask("lower_interface")
    assert (build_cloth(m, ("lower_interface",)).attached[top] == 1).all()
    c = build_cloth(m, ("lower_interface",), sewing_attachment_labels=("lower_interface",))
    assert (c.attached[top] == 2).all() and (c.attached[~top] == 0).all()
    held = drape(m, box_body(), replace(CFG, sewing_attachment_labels=("lower_interface",)), max_frames=5)
    assert held.closing_frames == 0  # still sewing
    assert (held.vertices[top, 1] >= m.vertices[top, 1] - 1e-3).all()


def test_held_vertices_may_rise_while_sewing_and_keep_their_height_after():
    # while sewing a held collar corner only keeps from sinking: held at its placed height, below
    # the shoulder top, it could not follow its shoulder seam over the shoulder
    # (rand_32U5CXUHGK: the seam stalled 14 cm open); after sewing the height is kept exactly
    from gslc.sim import kernels as K

    start = np.array([[0.0, 12.0, 0.0], [1.0, 8.0, 0.0], [2.0, 12.0, 0.0]])
    target_y = wp.array(np.array([10.0, 10.0, 10.0]), dtype=float, device="cpu")
    attached = wp.array(np.array([2, 2, 0], np.int32), dtype=int, device="cpu")

    def held(phase):
        x = wp.array(start, dtype=wp.vec3, device="cpu")
        wp.launch(K.hold_attached, 3, [x, target_y, attached, wp.zeros(3, dtype=int, device="cpu"),
                                       wp.array(np.ones(1, np.int32), dtype=int, device="cpu"),
                                       wp.array(np.array([phase], np.int32), dtype=int, device="cpu")], device="cpu")
        return x.numpy()[:, 1].tolist()

    assert held(phase=2) == [12.0, 10.0, 12.0]  # sewing: above stays, below is lifted, unheld free
    assert held(phase=1) == [10.0, 10.0, 12.0]  # after sewing: the height, exactly


def test_panels_placed_on_each_other_skip_contact_while_sewing(mean_all, shared_dir):
    # rand_UIU5CN59AW's skirt tiers are placed in the plane of the skirt they hang on: which side
    # of the skirt each tier vertex takes is rounding noise, and self contact kept it (14,334
    # crossing edges after one frame at 1 cm). Those panel pairs do not collide while sewing
    from gslc.sim.solver import BatchSolver

    mesh = lowered_shared(shared_dir, "rand_UIU5CN59AW")
    cloth = build_cloth(mesh)
    names = list(mesh.panel_names)
    skirt, tier = names.index("skirt_back"), names.index("skirt_back_0")
    assert cloth.placed_overlaps[skirt, tier] and cloth.placed_overlaps[tier, skirt]
    assert not cloth.placed_overlaps[names.index("wb_front"), names.index("skirt_front")]  # sewn, not stacked
    assert not build_cloth(lowered(SHIRT)).placed_overlaps.any()

    solver = BatchSolver([cloth], mean_all, CFG, "cpu")
    tier_vertices = np.flatnonzero(cloth.panel == tier)
    face_panel = cloth.panel[cloth.faces[:, 0]]

    def skirt_candidates():
        cand, n = solver.cand.numpy(), solver.n_cand.numpy()
        return sum(int((face_panel[cand[i, :n[i]]] == skirt).sum()) for i in tier_vertices)

    solver.frame()  # sewing
    assert solver.h_closing[0] and skirt_candidates() == 0
    solver.h_closing[0] = 0
    solver._upload()
    solver.frame()  # sewn: the tier rests on the skirt
    assert skirt_candidates() > 0


# ---------------------------------------------------------------- untangling

def crossed_sheets(res=1.0) -> BoxMesh:
    """A horizontal 30 × 30 cm sheet at y = 100 and a vertical 10 × 20 cm fin through it, its
    bottom 2.3 cm below: a deliberately tangled garment (two panels, no seams), beside the box
    body. Off the sheet's grid lines, so that no fin edge meets a sheet edge exactly."""
    verts, faces, rest, uvs = [], [], [], []
    for k, (w, h, place) in enumerate(((30.0, 30.0, lambda u, v: np.stack([u + 50.0, np.full_like(u, 100.0), v - 15.0], 1)),
                                       (10.0, 20.0, lambda u, v: np.stack([u + 60.17, v + 97.7, np.full_like(u, 0.37)], 1)))):
        v2, f, _ = rect_panel(w, h, res)
        base = sum(len(v) for v in verts)
        verts.append(place(v2[:, 0], v2[:, 1]))
        faces.append(f + base)
        rest.append(v2[f])
        uvs.append(v2)
    n = [len(v) for v in verts]
    return BoxMesh(np.concatenate(verts), np.concatenate(faces), np.concatenate(rest), np.concatenate(uvs),
                   np.repeat([0, 1], n), np.repeat([0, 1], [len(f) for f in faces]), np.full(sum(n), -1),
                   np.zeros((0, 2), np.int64), ("sheet", "fin"), merged=False, resolution=res)


def crossing_edges(x, edges, faces) -> np.ndarray:
    """Edges crossing a triangle they do not touch (Möller–Trumbore, all pairs, in NumPy): an
    independent count of what kernels.self_crossings finds."""
    p, d = x[edges[:, 0]][:, None], (x[edges[:, 1]] - x[edges[:, 0]])[:, None]
    a, b, c = (x[faces[:, k]][None] for k in range(3))
    e1, e2 = b - a, c - a
    h = np.cross(d, e2)
    det = np.einsum("ijk,ijk->ij", e1, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        s = p - a
        u = inv * np.einsum("ijk,ijk->ij", s, h)
        q = np.cross(s, e1)
        v = inv * np.einsum("ijk,ijk->ij", d, q)
        t = inv * np.einsum("ijk,ijk->ij", e2, q)
        hit = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < 1)
    touching = (faces[None, :, :, None] == edges[:, None, None, :]).any(axis=(2, 3))
    return np.flatnonzero((hit & ~touching).any(axis=1))


def test_island_below_a_sheet_moves_back_up_through_it():
    from gslc.sim.untangle import Islands

    mesh = crossed_sheets(res=2.0)
    cloth = build_cloth(mesh, ())
    x, edges, faces = cloth.positions.copy(), cloth.edges, cloth.faces
    fin = mesh.vertex_panel == 1
    crossed = np.full(len(edges), -1)
    for k in crossing_edges(x, edges, faces):  # the face each crossing edge crosses
        for f in range(len(faces)):
            if len(crossing_edges(x, edges[k:k + 1], faces[f:f + 1])):
                crossed[k] = f
                break
    assert (crossed >= 0).sum() > 5
    direction = Islands(len(x), edges, cloth.panel).directions(x, crossed, faces)
    moving = np.abs(direction).sum(axis=1) > 0
    # the fin's part below the sheet moves straight up, and the sheet gives way straight down
    # where the fin's crossing edges cross it; nothing else moves
    below = fin & (x[:, 1] < 100.0)
    crossed_by_fin = np.zeros(len(x), dtype=bool)
    crossed_by_fin[faces[crossed[(crossed >= 0) & fin[edges[:, 0]]]].ravel()] = True
    assert below.any() and (moving == (below | crossed_by_fin)).all()
    np.testing.assert_allclose(direction[below], np.tile([0.0, 1.0, 0.0], (below.sum(), 1)), atol=1e-6)
    np.testing.assert_allclose(direction[crossed_by_fin], np.tile([0.0, -1.0, 0.0], (crossed_by_fin.sum(), 1)),
                               atol=1e-6)


def test_untangling_gives_up_on_a_garment_it_does_not_help():
    # with 1 cm of reach the fin stays crossed (test below): once the last `untangle_patience`
    # analyses find no fewer crossing edges than the one before them, the garment is left alone
    # (no more analyses, nothing moving); with all the patience in the world it is analysed on;
    # patience 0 never gives up
    from gslc.sim.solver import BatchSolver

    cloth = build_cloth(crossed_sheets(res=2.0), ())
    analysed = {}
    for patience in (3, 10_000, 0):
        cfg = SimConfig(untangle_frames=5, untangle_reach=1.0, untangle_min_crossings=1, untangle_patience=patience)
        solver = BatchSolver([cloth], box_body(), cfg, "cpu")
        calls = []
        untangle = solver.untangle
        solver.untangle = lambda garments: (calls.append(solver.states[0].frames), untangle(garments))
        solver.run(max_frames=80)
        analysed[patience] = calls
        state = solver.states[0]
        assert state.untangle_done == (patience == 3)
        if state.untangle_done:
            assert not solver.untangle_dir.numpy().any() and not solver.untangling.numpy().any()
    assert analysed[10_000] == list(range(5, 80, 5))  # every 5 frames until the last (80: it ends there)
    assert len(analysed[3]) < len(analysed[10_000]) == len(analysed[0])
    # analyses with too few crossing edges to untangle count for nothing: never given up, so
    # crossings that form later (attachments released, say) are still untangled
    cfg = SimConfig(untangle_frames=5, untangle_reach=1.0, untangle_min_crossings=10_000, untangle_patience=3)
    solver = BatchSolver([cloth], box_body(), cfg, "cpu")
    solver.run(max_frames=80)
    assert not solver.states[0].untangle_done and solver.states[0].crossing_counts == []


def test_untangling_never_moves_cloth_into_the_body():
    # one untangling step: a vertex 0.35 cm above its body plane sent 0.1 cm down would end within
    # the body's thickness (0.3): it stops untangling for good and stays; one sent up moves, also
    # from 0.1 cm above (cloth rests just under the thickness); one with no body plane near moves down
    import warp as wp

    from gslc.sim import kernels as K

    x0 = np.array([[0.0, 0.35, 0.0], [1.0, 0.35, 0.0], [2.0, 0.35, 0.0], [3.0, 0.1, 0.0]])
    x, x_prev = (wp.array(x0, dtype=wp.vec3, device="cpu") for _ in range(2))
    direction = wp.array([[0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], dtype=wp.vec3,
                         device="cpu")
    untangling = wp.array([1, 1, 1, 1], dtype=int, device="cpu")
    reach = wp.array([10.0] * 4, dtype=float, device="cpu")
    near = wp.array([1, 1, 0, 1], dtype=int, device="cpu")
    plane_p = wp.zeros(4, dtype=wp.vec3, device="cpu")
    plane_n = wp.array([[0.0, 1.0, 0.0]] * 4, dtype=wp.vec3, device="cpu")
    wp.launch(K.untangle_step, 4, [x, x_prev, direction, untangling, reach, 0.1, near, plane_p, plane_n, 0.3],
              device="cpu")
    np.testing.assert_allclose(x.numpy()[:, 1], [0.35, 0.45, 0.25, 0.2], atol=1e-6)
    np.testing.assert_allclose(x_prev.numpy()[:, 1], [0.35, 0.45, 0.25, 0.2], atol=1e-6)  # a shift: no velocity
    assert untangling.numpy().tolist() == [0, 1, 1, 1]
    np.testing.assert_allclose(reach.numpy(), [0.0, 9.9, 9.9, 9.9], atol=1e-6)


@pytest.mark.parametrize("frames, reach, freed", [(0, 10.0, False), (5, 10.0, True), (5, 1.0, False)])
def test_untangling_removes_crossings_that_contact_keeps(frames, reach, freed):
    # contact alone keeps each layer on the side it started on; untangling moves the fin's part
    # below the sheet back up and the sheet down under it, but no vertex further than
    # untangle_reach (the fin's cloth pulls its island back: 1 cm of travel is not enough)
    cfg = SimConfig(untangle_frames=frames, untangle_reach=reach, untangle_min_crossings=1)  # the fin: ~25 edges
    r = drape(crossed_sheets(res=2.0), box_body(), cfg, device="cpu", name="crossed", max_frames=60)
    assert np.isfinite(r.vertices).all()
    cloth = build_cloth(crossed_sheets(res=2.0), ())
    independent = len(crossing_edges(r.vertices, cloth.edges, cloth.faces))
    assert r.self_intersections == independent
    if freed:
        assert independent == 0
    else:
        assert independent > 5


def test_layer_pushes_move_the_triangle_back_with_layer_reaction():
    """A vertex 0.05 cm above a layer's triangle is pushed up by half its 0.25 cm overlap; with
    `layer_reaction` the triangle's vertices move down by the same amount split by the vertex's
    barycentric weights (momentum kept, as a contact force would), without it they stay, and
    where the triangle lies on the body (its vertices near it, the body's normal up) the body
    takes the reaction: it does not push the layer into the body."""
    from gslc.sim import kernels as K

    x = np.array([[0.0, 0.0, 0.0], [-1.0, -1.0, -0.05], [2.0, -1.0, -0.05], [-1.0, 2.0, -0.05]], np.float32)
    moved = {}
    for reaction, on_body in ((0, 0), (1, 0), (1, 1)):
        xs = wp.array(x, dtype=wp.vec3, device="cpu")
        prev = wp.array(x, dtype=wp.vec3, device="cpu")
        dx = wp.zeros(len(x), dtype=wp.vec3, device="cpu")
        react = wp.zeros(len(x), dtype=wp.vec3, device="cpu")
        cand = np.full((len(x), 8), -1, dtype=np.int32)
        cand[0, 0] = 0
        n_cand = np.array([1, 0, 0, 0], np.int32)
        near = np.array([0, on_body, on_body, on_body], np.int32)
        up = np.tile(np.array([0.0, 0.0, 1.0], np.float32), (len(x), 1))
        wp.launch(K.self_contact, len(x), [xs, prev, wp.array(np.array([1, 2, 3], np.int32), device="cpu"),
                                           wp.array(cand, device="cpu"), wp.array(n_cand, device="cpu"), 0.3,
                                           wp.zeros(len(x), dtype=int, device="cpu"), reaction, dx, react],
                  device="cpu")
        wp.launch(K.apply_dx, len(x), [xs, prev, dx, react, wp.zeros(len(x), dtype=int, device="cpu"),
                                       wp.ones(1, dtype=float, device="cpu"), wp.array(near, device="cpu"),
                                       wp.array(up, dtype=wp.vec3, device="cpu")], device="cpu")
        moved[reaction, on_body] = xs.numpy() - x
    push = (0.3 - 0.05) / 2
    for case in moved:
        assert moved[case][0] == pytest.approx([0, 0, push], abs=1e-5)
    assert np.abs(moved[0, 0][1:]).max() == 0 and np.abs(moved[1, 1][1:]).max() == 0
    bary = np.array([1 / 3, 1 / 3, 1 / 3])  # (0, 0) in the triangle (-1,-1), (2,-1), (-1,2)
    assert moved[1, 0][1:, 2] == pytest.approx(-push * bary, abs=1e-5)
    assert moved[1, 0][:, 2].sum() == pytest.approx(0, abs=1e-5) and np.abs(moved[1, 0][:, :2]).max() < 1e-6
