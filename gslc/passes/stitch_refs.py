"""Analysis: every stitch names two existing, different edges, and no edge is in two stitches.

The reader checks this for documents; this pass checks any IR (built by a program, or left
by an earlier pass)."""
from __future__ import annotations

from ..diagnostics import Diagnostic, make
from ..ir import Garment
from . import Pass
from ._shared import ref_name


def check_stitches(g: Garment) -> list[tuple[int, bool, Diagnostic]]:
    """(stitch position, broken, diagnostic) for each bad stitch. broken: the stitch is wrong in
    itself (bad reference, self-stitch, duplicate); otherwise it reuses an edge of an earlier
    stitch (the first stitch to use an edge keeps it)."""
    index = g.panel_index()
    out, used, pairs = [], {}, {}
    for k, s in enumerate(g.stitches):
        path = ("stitches", k)
        bad = False
        for r, end in ((s.a, "from"), (s.b, "to")):
            if r.panel not in index:
                out.append((k, True, make("GSL206", f"stitch {k + 1}: no panel is named {r.panel!r}", path + (f"{end}_panel_id",))))
                bad = True
            elif not 0 <= r.edge < len(g.panels[index[r.panel]].edges):
                n = len(g.panels[index[r.panel]].edges)
                out.append((k, True, make("GSL206", f"stitch {k + 1}: panel {r.panel!r} (id {index[r.panel] + 1}) has {n} "
                                              f"edges, no edge {r.edge}", path + (f"{end}_edge_index",))))
                bad = True
        if bad:
            continue
        if s.a == s.b:
            out.append((k, True, make("GSL213", f"stitch {k + 1} joins {ref_name(s.a)} to itself", path)))
            continue
        pair = frozenset((s.a, s.b))
        if pair in pairs:
            out.append((k, True, make("GSL505", f"stitch {k + 1} repeats stitch {pairs[pair] + 1} "
                                          f"({ref_name(s.a)} with {ref_name(s.b)})", path)))
            continue
        pairs[pair] = k
        for r, end in ((s.a, "from"), (s.b, "to")):
            if r in used:
                out.append((k, False, make("GSL213", f"stitch {k + 1}: {ref_name(r)} is already in stitch {used[r] + 1}",
                                    path + (f"{end}_edge_index",), help="an edge belongs to at most one stitch")))
        for r in (s.a, s.b):
            used.setdefault(r, k)
    return out


def run(g: Garment) -> tuple[Garment, list[Diagnostic]]:
    return g, [d for _, _, d in check_stitches(g)]


PASS = Pass("stitch_refs", "analysis", run,
            "stitch ends name existing edges; no self-stitch, duplicate stitch or edge in two stitches")
