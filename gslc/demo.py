"""`make demo`: the main job on a bundled example, end to end, printing where outputs went.

    python -m gslc.demo examples/rand_FPSMHLZATP.gsl.json out/demo --drape
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .codec.garmentcode import garment_to_spec
from .diagnostics import has_errors
from .fileio import atomic_write_text
from .lint import lint_file


def main(argv: list[str]) -> int:
    drape = "--drape" in argv
    argv = [a for a in argv if a != "--drape"]
    if len(argv) != 2:
        print("usage: python -m gslc.demo EXAMPLE.gsl.json OUTDIR [--drape]", file=sys.stderr)
        return 2
    src, out = Path(argv[0]), Path(argv[1])
    name = src.name.removesuffix(".gsl.json")
    outputs: list[tuple[str, Path]] = []

    t = time.perf_counter()
    res = lint_file(src)
    print(f"lint   {src}: {len(res.diagnostics)} diagnostic(s) ({(time.perf_counter() - t) * 1e3:.0f} ms)")
    if res.garment is None or has_errors(res.diagnostics):
        for d in res.diagnostics:
            print(f"  {d.code}: {d.message}")
        return 1
    g = res.garment
    print(f"       {len(g.panels)} panels, {len(g.stitches)} stitches, "
          f"{sum(e.kind != 'line' for p in g.panels for e in p.edges)} curved edges")

    spec_path = out / f"{name}_specification.json"
    atomic_write_text(spec_path, json.dumps(garment_to_spec(g), indent=1) + "\n")
    outputs.append(("GarmentCode specification (decode)", spec_path))

    for stage in _stages(drape):
        outputs.extend(stage(g, out, name))

    print("\noutputs:")
    for what, p in outputs:
        print(f"  {what:40} {p}")
    return 0


def _lower_stage(g, out: Path, name: str) -> list[tuple[str, Path]]:
    """The box mesh at 1 cm: OBJ (unmerged panels, as `gslc lower` writes) and the NPZ sidecar."""
    from .fileio import atomic_write_bytes
    from .lower import lower
    from .lower.export import mesh_bytes, npz_bytes

    t = time.perf_counter()
    mesh = lower(g, merge=False)
    obj, npz = out / f"{name}.obj", out / f"{name}.boxmesh.npz"
    atomic_write_bytes(obj, mesh_bytes(mesh, "obj", f"{name}, resolution 1 cm"))
    atomic_write_bytes(npz, npz_bytes(mesh))
    print(f"lower  {mesh.n_vertices} vertices, {mesh.n_faces} faces, {len(mesh.seam_pairs)} seam pairs "
          f"({(time.perf_counter() - t) * 1e3:.0f} ms)")
    return [("box mesh (OBJ)", obj), ("box mesh sidecar (NPZ)", npz)]


def _render_stage(g, out: Path, name: str) -> list[tuple[str, Path]]:
    """Pictures: the 2D pattern sheet (SVG and PNG from one figure) and the box mesh from the
    front and the back (PNG)."""
    from .lower import lower
    from .render import render_mesh, render_pattern

    t = time.perf_counter()
    sheet = render_pattern(g, [out / f"{name}_pattern.svg", out / f"{name}_pattern.png"], title=name)
    t_sheet = time.perf_counter() - t
    t = time.perf_counter()
    box = render_mesh(lower(g), out / f"{name}_boxmesh.png", title=f"{name}: box mesh")
    print(f"render pattern sheet at 1:{sheet.scale} ({t_sheet * 1e3:.0f} ms), "
          f"box mesh front and back ({(time.perf_counter() - t) * 1e3:.0f} ms)")
    return [("pattern sheet (SVG)", sheet.paths[0]), ("pattern sheet (PNG)", sheet.paths[1]),
            ("box mesh, front and back (PNG)", box.paths[0])]


DRAPE_RESOLUTION = 3.0  # cm: coarse, so the CPU drape of the demo takes seconds
DRAPE_FRAMES = 900


def _drape_stage(g, out: Path, name: str) -> list[tuple[str, Path]]:
    """Drape on the built-in mannequin on the CPU (no ../shared needed): the draped mesh, the
    report, and a front/back picture with the body."""
    from dataclasses import replace

    import numpy as np

    from .fileio import atomic_write_bytes
    from .lower import lower
    from .lower.export import mesh_bytes
    from .render import render_mesh
    from .render.mesh import Surface
    from .sim import drape, mannequin

    body = mannequin()
    mesh = lower(g, resolution=DRAPE_RESOLUTION, merge=False)
    r = drape(mesh, body, name=name, max_frames=DRAPE_FRAMES)
    print(f"drape  {r.label} after {r.frames} frames ({r.time_s:.1f} s on {r.device}); max stitch gap "
          f"{r.max_stitch_gap_cm * 10:.1f} mm, {r.penetrating_vertices} vertices inside the body")
    report = out / f"{name}.sim.json"
    atomic_write_text(report, json.dumps(r.to_dict(), indent=1) + "\n")
    outputs = [("drape report (JSON)", report)]
    if r.vertices is not None:
        draped = replace(mesh, vertices=np.asarray(r.vertices, float))
        obj = out / f"{name}_draped.obj"
        atomic_write_bytes(obj, mesh_bytes(draped, "obj", f"{name} draped: {r.label}"))
        body_surface = Surface(body.vertices, body.faces, np.full(len(body.faces), -1))
        pic = render_mesh(draped, out / f"{name}_drape.png", body=body_surface, title=f"{name}: {r.label}")
        outputs += [("draped mesh (OBJ)", obj), ("drape, front and back (PNG)", pic.paths[0])]
    return outputs


def _stages(drape: bool = False):
    """Later pipeline stages, in order (each returns [(description, path)])."""
    return [_lower_stage, _render_stage] + ([_drape_stage] if drape else [])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
