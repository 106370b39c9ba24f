"""BoxMesh → file bytes: OBJ (written here), PLY and GLB (through trimesh), and the NPZ sidecar
that carries everything the mesh formats cannot (docs/lowering.md, "Sidecar"). Callers write
the bytes with `gslc.fileio`, so a failed run leaves earlier outputs intact."""
from __future__ import annotations

import io

import numpy as np

from ..boxmesh import BoxMesh

MESH_FORMATS = ("obj", "ply", "glb")
SIDECAR_FORMAT = "gslc-boxmesh"
SIDECAR_VERSION = 1
GLB_SCALE = 0.01  # glTF is in metres; OBJ and PLY keep the mesh's cm


def obj_bytes(mesh: BoxMesh, comment: str = "") -> bytes:
    """Wavefront OBJ: one `v` per vertex (cm), then the faces (1-based) in one `g` group per panel."""
    head = [f"# gslc box mesh: {mesh.n_vertices} vertices, {mesh.n_faces} faces, cm, y up, "
            f"{'merged' if mesh.merged else 'unmerged'} seams"]
    if comment:
        head.append(f"# {comment}")
    parts = ["\n".join(head) + "\n",
             ("v %.6f %.6f %.6f\n" * mesh.n_vertices) % tuple(mesh.vertices.ravel().tolist())]
    order = np.argsort(mesh.face_panel, kind="stable")
    f1 = mesh.faces[order] + 1
    bounds = np.searchsorted(mesh.face_panel[order], np.arange(len(mesh.panel_names) + 1))
    for k, name in enumerate(mesh.panel_names):
        lo, hi = bounds[k], bounds[k + 1]
        if hi > lo:
            parts.append(f"g {name}\n" + ("f %d %d %d\n" * (hi - lo)) % tuple(f1[lo:hi].ravel().tolist()))
    return "".join(parts).encode("ascii")


def trimesh_bytes(mesh: BoxMesh, file_type: str) -> bytes:
    """PLY or GLB of the mesh through trimesh (imported here: it is slow to import)."""
    import trimesh

    scale = GLB_SCALE if file_type == "glb" else 1.0
    tm = trimesh.Trimesh(mesh.vertices * scale, mesh.faces, process=False)
    return tm.export(file_type=file_type)


def mesh_bytes(mesh: BoxMesh, file_type: str, comment: str = "") -> bytes:
    if file_type == "obj":
        return obj_bytes(mesh, comment)
    if file_type in MESH_FORMATS:
        return trimesh_bytes(mesh, file_type)
    raise ValueError(f"unknown mesh format {file_type!r} (one of {', '.join(MESH_FORMATS)})")


def npz_bytes(mesh: BoxMesh, **info: str) -> bytes:
    """The sidecar: every BoxMesh field under its own name, plus `format`, `version` and the
    string entries of `info` (e.g. source, rotation_order)."""
    arrays = dict(
        format=np.array(SIDECAR_FORMAT), version=np.array(SIDECAR_VERSION),
        vertices=mesh.vertices, faces=mesh.faces, face_rest=mesh.face_rest, uv=mesh.uv,
        vertex_panel=mesh.vertex_panel, face_panel=mesh.face_panel, vertex_label=mesh.vertex_label,
        seam_pairs=mesh.seam_pairs, boundary=mesh.boundary,
        panel_names=np.array(mesh.panel_names, dtype=str), labels=np.array(mesh.labels, dtype=str),
        panel_labels=np.array(mesh.panel_labels, dtype=str), merged=np.array(mesh.merged),
        resolution=np.array(mesh.resolution),
        **{k: np.array(str(v)) for k, v in info.items()})
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # uncompressed: deflate took 40 ms of a ~60 ms `gslc lower`
    return buf.getvalue()


def read_npz(path) -> BoxMesh:
    """A BoxMesh back from a sidecar written by `npz_bytes` (no pickles are loaded)."""
    with np.load(path, allow_pickle=False) as z:
        if "format" not in z or str(z["format"]) != SIDECAR_FORMAT:
            raise ValueError(f"{path}: not a {SIDECAR_FORMAT} sidecar")
        if int(z["version"]) != SIDECAR_VERSION:
            raise ValueError(f"{path}: sidecar version {int(z['version'])}, this gslc reads {SIDECAR_VERSION}")
        return BoxMesh(
            vertices=z["vertices"], faces=z["faces"], face_rest=z["face_rest"], uv=z["uv"],
            vertex_panel=z["vertex_panel"], face_panel=z["face_panel"], vertex_label=z["vertex_label"],
            seam_pairs=z["seam_pairs"].reshape(-1, 2), panel_names=tuple(z["panel_names"].tolist()),
            labels=tuple(z["labels"].tolist()),
            panel_labels=tuple(z["panel_labels"].tolist()) if "panel_labels" in z else (),  # older sidecars
            merged=bool(z["merged"]), resolution=float(z["resolution"]), boundary=z["boundary"])
