"""Simulation settings and the per-garment report (GarmentCode's failure taxonomy)."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

# GarmentCode's labels (its sim stats "fails"), plus the solver's own numeric failures
SUCCESS = "success"
STATIC_EQUILIBRIUM = "static_equilibrium"  # not static by the last frame
BODY_INTERSECTION = "cloth_body_intersection"  # more than max_body_intersections crossing edges
SELF_INTERSECTION = "cloth_self_intersection"  # more than max_self_intersections
CRASHES = "crashes"  # the garment could not be lowered or simulated at all
TIMEOUT = "timeout"  # wall-clock limit reached
NAN = "nan"  # non-finite positions
EXPLOSION = "explosion"  # the mesh tore apart (edges far beyond their rest length)
STITCHES_OPEN = "stitches_open"  # sewn vertices still apart at the end (unmerged seams only)
FELL_OFF = "fell_off"  # the garment slid down the body after sewing (e.g. a top caught at the feet)
INSIDE_BODY = "cloth_inside_body"  # a vertex deeper inside the body than the thickness
LABELS = (SUCCESS, STATIC_EQUILIBRIUM, BODY_INTERSECTION, SELF_INTERSECTION, CRASHES, TIMEOUT, NAN, EXPLOSION,
          STITCHES_OPEN, FELL_OFF, INSIDE_BODY)
# gslc's own checks, beyond GarmentCode's taxonomy: its simulator labels neither a seam left open,
# nor a garment that slid down the body, nor cloth deep inside the body with few crossing edges
# (it counts crossing edges only); its 99.2 % counts such drapes as successes
STRICTER_THAN_GARMENTCODE = (STITCHES_OPEN, FELL_OFF, INSIDE_BODY)
# when several failures apply, `label` is the first of them in this order
PRECEDENCE = (CRASHES, NAN, EXPLOSION, TIMEOUT, STITCHES_OPEN, FELL_OFF, STATIC_EQUILIBRIUM, BODY_INTERSECTION,
              INSIDE_BODY, SELF_INTERSECTION)


@dataclass(frozen=True)
class SimConfig:
    """The fixed protocol (GarmentCode's default_sim_props.yaml) and the solver's settings. cm, s."""

    fps: float = 60.0
    substeps: int = 10
    iterations: int = 6  # constraint sweeps per substep (2 let 1–1.5 cm garments stretch and slide off)
    max_frames: int = 2400
    zero_gravity_frames: int = 10  # gravity off at least this long ...
    max_closing_frames: int = 120  # ... and on once the stitches are closed, or after this many frames
    static_threshold: float = 0.03  # cm a vertex may move in a frame and count as still
    non_static_percent: float = 1.5  # static when fewer than this % of vertices move more
    max_body_intersections: int = 35
    max_self_intersections: int = 300
    attachment_frames: int = 400  # attachments released at this frame (or once static while held)
    attachment_labels: tuple[str, ...] = ("lower_interface", "right_collar", "left_collar", "strapless_top")
    # of those, the ones kept from sinking below their placed height while sewing too: a collar
    # held up keeps a top's shoulder seams on the shoulders while its side seams close (unheld,
    # they slid to armpit height); not `lower_interface`: a waistband sewn to a skirt top placed
    # at another height could not close while both are held
    sewing_attachment_labels: tuple[str, ...] = ("right_collar", "left_collar", "strapless_top")
    body_thickness: float = 0.3  # cm kept between cloth and body (GarmentCode: 0.25)
    # a stitch whose midpoint is inside the body, up to this deep, closes on the surface above it
    # (kernels.stitch_vias); 0 turns it off
    stitch_via_reach: float = 10.0  # cm
    body_query_radius: float = 2.0  # cm: how deep inside the body a vertex is still found
    # once sewn, each sweep pushes the stitched vertices out of the body between the fabric and the
    # stitch colours, so that a seam closes over the body. With the push only after the sweeps, a
    # sleeve narrower than the forearm pulled its seam 1.8 cm into the arm every substep, the
    # stitches closed it there and the push opened it again (rand_UHIWZWT994 at 1 cm:
    # stitches_open, 1.9 cm; with it: success, 0.5 mm). Pushing all the cloth there pushed inner
    # layers through outer ones (rand_L3B8Q4G92H: 431 self-crossing edges against 252)
    sweep_contact: bool = True
    # once sewn, the vertices of a corner where three or more panels meet (stitches sharing
    # vertices) move as one to their centroid, the projection of all its stitches at once: one
    # stitch after another left the centre front of rand_BXU7T7QSKQ (two collar ends, two torso
    # fronts) 8.1 mm open every sweep (with it: 0.5 mm, a success; kernels.solve_stitches)
    sewn_corners: bool = True
    body_planes: bool = True  # substeps collide with per-frame tangent planes (False: a BVH query each)
    # a vertex whose plane turned by more than this in a frame is in a crevice (armpit, crotch)
    # and collides with the exact body for the next crevice_frames (kernels.body_planes); 180: off
    crevice_turn_deg: float = 60.0
    crevice_frames: int = 60
    # a vertex near the body whose last frame's motion, longer than this, reversed the one before
    # (a period-2 cycle between two nearly parallel planes) keeps its plane for crevice_frames; 0: off
    reversal_cm: float = 0.1
    frame_margin: float = 1.0  # cm a vertex may move in a frame: reach of the once-a-frame broad phases
    self_thickness: float = 0.3  # cm between cloth layers
    self_collision: bool = True
    # each push of a vertex out of a layer moves the triangle it was in by the opposite amount (by
    # its barycentric weights), as a contact force would: without, the pushed vertex alone moved,
    # the fabric pulled its neighbours after it every substep, and at 3 cm on the CPU the tiers of
    # rand_YW43S001R2 swayed to frame 2,400 (static at 583 with it; rand_9TRJ7O6YU3 a success at
    # 603; at 1 cm both and rand_MU0ZJ4O99P drape); the body takes a reaction towards it
    # (kernels.apply_dx); off until a GPU pass measures it (bench/RESULTS.md)
    layer_reaction: bool = False
    self_friction: float = 0.5  # share of a contacting vertex's tangential velocity lost per substep
    # from frame late_frames on: a garment still going then hangs in place, and what keeps layered
    # skirts above the static threshold is the lower tiers jittering on each other (0.03–0.05 cm a
    # frame, net/path 0.3: rand_YW43S001R2); the flared rand_P5WPVI06B8 settles with it at 3 cm
    # (frame 1,990) and never did without. From frame 0 it cost two of 40 garments at 3 cm
    late_self_friction: float = 0.9
    late_frames: int = 600
    # untangling (gslc.sim.untangle): every untangle_frames frames of a garment, the islands its
    # self-crossing edges cut off move back through the cloth at untangle_speed; 0 frames: off
    untangle_frames: int = 0
    untangle_speed: float = 30.0  # cm/s
    untangle_reach: float = 10.0  # cm a vertex may be moved by untangling in all
    # garments with fewer crossing edges are left alone: a few crossings at seams are harmless
    # (half the H100 pass's successes end with 3 or fewer, GarmentCode allows 300), and each
    # untangling costs ~30 ms of host time per 20k-vertex garment
    untangle_min_crossings: int = 30
    # once sewn, a garment whose last this-many analyses, each with at least untangle_min_crossings
    # crossing edges, found no fewer than the one before them is left alone from then on
    # (untangling has not helped it; the analysis costs host time every untangle_frames frames); 0:
    # never
    untangle_patience: int = 10
    self_filter_edges: float = 3.0  # same-panel cloth this many mean edge lengths apart in the pattern never collides
    friction: float = 0.5  # GarmentCode body_friction
    # body parts that panels other than sleeves and cuffs pass through while sewing (GarmentCode's
    # body collision filters, e.g. body.ARMS); needs a body with part labels (the mannequin's, or
    # load_body(..., segmentation=...)). Off: at 1 cm a torso free to enter the arm while its
    # armhole is sewn ends up inside the sleeve wrapped on that arm, and stays crossed through it
    # (self-crossing edges with the arms ignored → without: rand_ZXA3SLA5GM 436 → 272,
    # rand_MU0ZJ4O99P 394 → 13, rand_HVXDJMW7HM 570 → 89, rand_GO7Z55HPQA 461 → 47)
    sewing_ignores: tuple[str, ...] = ()
    closing_friction: float = 0.1  # while the stitches close, so seams slide over shoulders
    # after sewing, while a seam is still more than open_seam_gap open: the stiff stitches then pull
    # the panels around the limb, and full friction pins the panel whose seam edge landed first
    # (a sleeve's front edge dragged 6 cm round the upper arm, its first rows stretched 5–7×, the
    # seam left 1.4 cm open: rand_JKUUHCLRR6 at 1 cm); full friction once every seam is closed.
    # `friction` turns it off
    open_seam_friction: float = 0.1
    # GarmentCode's dynamics as its simulator runs them: it sets Warp's gravity (0, -9.81, 0) and
    # its global damping (0.25, 0, 25) in a scene measured in centimetres, so its garments fall at
    # 9.81 cm/s² (1 % of g) under quadratic drag and never move faster than 25 cm/s. Its draping
    # success and its draped meshes are those of this slow, nearly quasi-static settling;
    # with_physical_gravity() is the physical alternative (docs/simulation.md)
    gravity: float = 9.81  # cm/s²
    # GarmentCode's springs and bending elements carry their own damping (kd), which these XPBD
    # constraints do not: 1/s of linear damping stands in (two tiered skirts that swayed past frame
    # 2400 undamped settle by frames 220 and 440; the CPU subset keeps its labels)
    damping: float = 1.0  # 1/s: velocity decays as exp(-damping t)
    closing_damping: float = 30.0  # 1/s, while the stitches close
    drag: float = 0.25  # 1/cm: quadratic drag, v × exp(-drag |v| dt) (GarmentCode's global damping factor)
    max_speed: float = 25.0  # cm/s (GarmentCode's global_max_velocity, in its centimetre scene)
    closing_speed: float = 300.0  # cm/s: stitches and overstretched edges close at most this fast
    stretch_compliance: float = 1.0e-8  # XPBD compliance (normalized masses, s²): nearly inextensible
    compress_compliance: float = 2.0e-7  # cloth buckles rather than resisting compression
    bend_compliance: float = 2.0e-5  # soft fabric (GarmentCode garment_edge_ke 1)
    stitch_tolerance: float = 0.5  # cm: a stitch counts as closed
    # success as a user sees it (issue 24): seams closed to under 5 mm at the end (GarmentCode does
    # not check seams at all; 1 cm until 2026-12-21), no vertex deeper inside the body than
    # body_thickness (GarmentCode counts crossing edges only: rand_7H81JMBPTP once ended with 3
    # vertices 6.2 cm inside and a clean count)
    max_stitch_gap: float = 0.5  # cm
    # after sewing, a seam more open than this keeps the sewing friction (open_seam_friction)
    open_seam_gap: float = 1.0  # cm
    explosion_strain: float = 3.0  # an edge longer than this × its rest length (and by > 1 cm) is torn ...
    explosion_edges: float = 0.002  # ... and more than this share of torn edges is an explosion
    max_time: float = 600.0  # s of wall-clock per run (GarmentCode max_sim_time)
    max_drop: float = 20.0  # cm the garment's median height may sink after sewing before it "fell off"

    @property
    def dt(self) -> float:
        return 1.0 / (self.fps * self.substeps)

    def with_physical_gravity(self) -> "SimConfig":
        """This protocol with g = 981 cm/s², light linear damping and no drag or 25 cm/s cap: real
        fabric falls and swings; GarmentCode's success rates are not measured this way."""
        from dataclasses import replace

        return replace(self, gravity=981.0, drag=0.0, max_speed=2500.0, damping=2.0)


@dataclass
class DrapeResult:
    """What one garment's drape did. `success` is True only when `label` is "success"."""

    name: str
    success: bool
    label: str
    failures: list[str] = field(default_factory=list)
    detail: str = ""
    frames: int = 0
    closing_frames: int = 0  # frames with gravity off while the stitches closed
    release_frame: int | None = None  # when attachments were let go (None: nothing attached)
    static: bool = False
    time_s: float = 0.0  # wall clock from the garment's first solve to its end (a batch's garments share it)
    device: str = ""
    n_vertices: int = 0
    n_faces: int = 0
    n_edges: int = 0
    body_intersections: int = 0  # cloth edges crossing the body
    self_intersections: int = 0  # cloth edges crossing the cloth
    max_stitch_gap_cm: float = 0.0
    mean_stitch_gap_cm: float = 0.0
    penetrating_vertices: int = 0  # vertices inside the body
    max_penetration_cm: float = 0.0  # deepest of them
    min_body_distance_cm: float = 0.0
    drop_cm: float = 0.0  # how far the garment's median height sank from the end of sewing to the end
    max_strain: float = 0.0  # largest edge length / rest length − 1 (tiny corner edges dominate it)
    torn_edges: int = 0  # edges stretched beyond explosion_strain × rest and by more than 1 cm
    mean_strain: float = 0.0  # mean |length / rest − 1|
    vertices: np.ndarray | None = field(default=None, repr=False)  # (V, 3) draped positions, cm
    faces: np.ndarray | None = field(default=None, repr=False)

    @property
    def garmentcode_success(self) -> bool:
        """Success by GarmentCode's labels alone: every failure is one of gslc's stricter checks."""
        return all(f in STRICTER_THAN_GARMENTCODE for f in self.failures)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["garmentcode_success"] = self.garmentcode_success
        d.pop("vertices")
        d.pop("faces")
        return d


def classify(r: DrapeResult, cfg: SimConfig, merged: bool) -> None:
    """Set failures, label and success from the measured fields (in place)."""
    fails = list(r.failures)
    if not r.static and not fails:
        fails.append(STATIC_EQUILIBRIUM)
    if r.torn_edges > cfg.explosion_edges * max(r.n_edges, 1) and EXPLOSION not in fails:
        fails.append(EXPLOSION)
    if not merged and r.max_stitch_gap_cm > cfg.max_stitch_gap:
        fails.append(STITCHES_OPEN)
    if r.drop_cm > cfg.max_drop:
        fails.append(FELL_OFF)
    if r.body_intersections > cfg.max_body_intersections:
        fails.append(BODY_INTERSECTION)
    if r.max_penetration_cm > cfg.body_thickness:
        fails.append(INSIDE_BODY)
    if r.self_intersections > cfg.max_self_intersections:
        fails.append(SELF_INTERSECTION)
    fails = [f for f in PRECEDENCE if f in fails]
    r.failures = fails
    r.label = fails[0] if fails else SUCCESS
    r.success = not fails
