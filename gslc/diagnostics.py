"""One Diagnostic type and the registry of every code gslc reports.

Each code is declared once here, with its severity and a one-line summary;
`docs/diagnostics.md` is generated from this table (`python -m gslc.diagnostics`)
and a test keeps the two in sync.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Iterable


class Severity(str, enum.Enum):
    ERROR = "error"
    WARNING = "warning"
    INFO = "info"


@dataclass(frozen=True)
class Span:
    """A source range: 1-based line and column, 0-based character offsets [start, end)."""

    line: int
    column: int
    end_line: int
    end_column: int
    start: int
    end: int


# JSON path inside a document: keys and list indices, e.g. ("panels", 3, "edges", 1, "params").
Path = tuple


@dataclass(frozen=True)
class Diagnostic:
    code: str
    message: str
    severity: Severity
    path: Path = ()
    span: Span | None = None
    help: str | None = None
    fix: str | None = None  # what a repair changed (repair passes) or would change
    file: str | None = None

    def with_span(self, span: Span | None) -> "Diagnostic":
        return replace(self, span=span)

    def to_json(self) -> dict:
        out = {
            "code": self.code,
            "severity": self.severity.value,
            "message": self.message,
            "path": list(self.path),
            "file": self.file,
        }
        if self.span:
            s = self.span
            out["span"] = {"line": s.line, "column": s.column, "end_line": s.end_line,
                           "end_column": s.end_column, "start": s.start, "end": s.end}
        if self.help:
            out["help"] = self.help
        if self.fix:
            out["fix"] = self.fix
        return out


@dataclass(frozen=True)
class Code:
    code: str
    severity: Severity
    title: str
    explanation: str


E, W, I = Severity.ERROR, Severity.WARNING, Severity.INFO

_CODES = [
    # --- GSL0xx: reading and syntax -----------------------------------------------------
    Code("GSL001", E, "invalid JSON syntax", "The text is not JSON: an unexpected character or token was found. The message says what was found and what the grammar expected at that point."),
    Code("GSL002", E, "unexpected end of input", "The document stops before the JSON value is complete (typically a truncated model output)."),
    Code("GSL003", E, "input is not UTF-8", "GSL documents are UTF-8 text."),
    Code("GSL004", E, "duplicate key", "An object has the same key twice; JSON parsers disagree on which value wins, so GSL forbids it."),
    Code("GSL005", E, "non-finite number", "NaN, Infinity or a number too large for a double (a decimal like `1e999`, an integer literal of 309 digits or more) appears; GSL numbers are finite."),
    Code("GSL006", E, "cannot read file", "The file does not exist or cannot be read."),
    Code("GSL007", E, "document nested too deeply", "The JSON nests deeper than any GSL document can."),
    Code("GSL008", E, "lone surrogate in a string", "A string holds a `\\uD800`-`\\uDFFF` escape that is not one half of a surrogate pair: it is no character, and no UTF-8 text can hold it. `gslc repair` replaces it by U+FFFD."),
    Code("GSL009", E, "document too large", "The input is larger than 16 MiB (16,777,216 bytes; characters for text handed to `gslc.parse`); a GSL garment is kilobytes. Reading stops at the limit."),
    # --- GSL1xx: document structure ---------------------------------------------------
    Code("GSL101", E, "missing field", "A required field is absent."),
    Code("GSL102", E, "wrong type", "A field has the wrong JSON type (e.g. a string where a number belongs, `\"12.5\"` included: `gslc repair` reads the number in it). A present key whose value is `null` is this error too, never an absent field: GSL has no null."),
    Code("GSL103", W, "unknown field", "A field that GSL does not define; it is dropped by `gslc fmt`."),
    Code("GSL104", E, "wrong array length", "A fixed-size array (a point, a translation, curve parameters) has the wrong number of elements."),
    Code("GSL105", E, "unknown edge type", "An edge's `type` is not one of line, quadratic, cubic, circle."),
    Code("GSL106", E, "invalid value", "A value is outside its domain (a negative count, a side other than front/back, a flag other than 0/1)."),
    Code("GSL107", E, "unsupported format version", "`meta.version` names a GSL version this gslc does not read."),
    # --- GSL2xx: consistency inside the document --------------------------------------
    Code("GSL201", E, "meta count mismatch", "`meta.panel_count` / `meta.stitch_count` differs from the number of panels / stitches."),
    Code("GSL202", W, "ids out of order", "Panel ids must be 1..P and stitch ids 1..S, in order; `gslc fmt` renumbers them. A repeated id is an error."),
    Code("GSL203", E, "edge count differs from vertex count", "A panel's vertex loop of n vertices needs exactly n edges (edge i runs from vertex i to vertex i+1 mod n)."),
    Code("GSL204", E, "samples on a straight edge", "Line edges carry no samples."),
    Code("GSL205", E, "wrong number of samples", "A curved edge carries exactly `meta.samples` (N_s) sample points."),
    Code("GSL206", E, "stitch reference out of range", "A stitch names a panel id that does not exist or an edge index past that panel's edge count."),
    Code("GSL207", E, "side disagrees with translation", "`side` is front when t_z >= 0 and back when t_z < 0."),
    Code("GSL208", W, "samples disagree with the curve", "The sample points are further from the curve given by the parameters than quantization explains; the parameters win (see GSL209 for the opposite case)."),
    Code("GSL209", W, "curve parameters recovered from samples", "Curve parameters were missing or unusable, and were fitted to the sample points."),
    Code("GSL210", W, "panels not in canonical order", "Panels are sorted by name in canonical GSL; `gslc fmt` reorders them (stitches follow)."),
    Code("GSL211", E, "duplicate panel name", "Two panels share a name."),
    Code("GSL212", E, "arc flag disagrees with sagitta", "A circle's large_arc flag must be 1 exactly when its relative sagitta exceeds 0.5."),
    Code("GSL213", E, "stitch uses an edge twice", "An edge may belong to at most one stitch, and a stitch may not join an edge to itself."),
    # --- GSL3xx: canonical form -------------------------------------------------------
    Code("GSL301", W, "number not at canonical precision", "The number carries more decimals than its field's canonical precision; `gslc fmt` rounds it."),
    Code("GSL302", I, "not in canonical layout", "The document is valid but not byte-identical to its canonical printing; run `gslc fmt`."),
    Code("GSL303", W, "stitches not in canonical order", "Stitches are ordered by their (panel id, edge index) ends in canonical GSL; `gslc fmt` reorders them."),
    Code("GSL304", W, "byte order mark", "The text starts with a UTF-8 byte order mark (U+FEFF). It is read as if absent, but canonical GSL has none: `gslc fmt` removes it."),
    # --- GSL4xx: panel geometry (analysis passes) ---------------------------------------
    Code("GSL401", E, "panel has fewer than 3 vertices", "A panel needs at least three vertices to enclose an area."),
    Code("GSL402", E, "duplicate consecutive vertices", "Two consecutive vertices are closer than 0.005 cm (about one text quantum at σ = 2.5): the edge between them has no direction and cannot be meshed. The repair `snap_vertices` merges them."),
    Code("GSL403", E, "panel outline self-intersects", "The panel's boundary (curves included) crosses itself and the regions it wrongly encloses (holes or double layers) exceed 5% of the panel's area; no mesh of the panel is a single sheet. The repair drops the panel."),
    Code("GSL404", E, "panel has no area", "The panel's outline encloses less than 1 cm²."),
    Code("GSL405", W, "edge loop faces inward", "The loop's normal, sign(signed area)·R·ẑ with R the panel's rotation (intrinsic XYZ Euler), points toward the garment's vertical axis instead of away from it: front panels run counter-clockwise, back panels clockwise. The repair `fix_orientation` reverses the loop where this is unambiguous."),
    Code("GSL406", W, "curve bulges far off its chord", "A Bézier control point lies further from the edge's chord than 3 chord lengths (the shared GarmentCode data stays below 0.95), or an arc rises more than 20 chord lengths (the data: 6.3); likely a corrupt parameter. The repair `clamp_outliers` clamps it."),
    Code("GSL407", E, "circle arc cannot exist", "An arc's relative sagitta is not positive, so no arc bulges over the chord with that height. The repair `clamp_outliers` makes the edge straight (the limit of a vanishing sagitta)."),
    Code("GSL408", W, "short edge", "An edge is shorter than 0.01 cm (0.1 mm; the shared data's shortest edge is 0.16 mm): it makes sliver triangles. The repair `merge_short_edges` merges it into a neighbour."),
    Code("GSL409", E, "coordinate out of range", "A coordinate is implausibly large for a garment (in the text: beyond 1e6 units; in the IR: beyond 2000 cm, the shared data reaching 893 cm). The repair clamps it."),
    Code("GSL410", E, "non-finite number in the garment", "A vertex, placement or curve parameter of an IR garment is NaN or infinite (a document cannot hold one: GSL005)."),
    Code("GSL411", W, "outline crosses itself slightly", "The panel's boundary crosses itself, but the regions it wrongly encloses are at most 5% of the panel's area (e.g. a collar arc crossing a shoulder line; three garments of the shared data have one): the panel still meshes as one sheet."),
    Code("GSL412", E, "lowering fails or makes degenerate triangles", "`gslc.lower` raised on the garment, or a triangle of its mesh is degenerate (repeated corners, or height below 1e-3 of its longest side)."),
    # --- GSL5xx: stitches (analysis passes) --------------------------------------------
    Code("GSL501", W, "stitched edge lengths differ", "The two edges of a stitch differ in length by more than a factor 3 (gathers in the shared data reach 2.81); the message gives the ratio."),
    Code("GSL502", E, "panel has no stitches", "An orphan panel is not connected to the rest of the garment: in simulation it falls off the body (every panel of the shared data is stitched)."),
    Code("GSL503", W, "front/back stitch crosses the body", "A stitch joins a front panel (t_z >= 0) and a back panel whose edges lie on opposite sides (left/right, beyond 2 cm) of the garment's vertical mid-plane; front/back seams never do in the shared data, swapped stitch ends do."),
    Code("GSL504", W, "stitch orientation looks flipped", "Pairing the edges the other way round (toggling right_wrong) brings their ends closer in 3D by more than a factor 1.5 (the shared data stays below 1.12)."),
    Code("GSL505", E, "duplicate stitch", "The same pair of edges is stitched twice."),
    Code("GSL506", E, "garment falls apart", "The stitches connect the panels into several unconnected parts, which a simulation drapes separately (every garment of the shared data is one part)."),
    Code("GSL507", E, "garment has no panels", "Nothing is left to simulate."),
    Code("GSL508", W, "stitched edge lengths mismatch", "The two edges of a seam that is neither gathered nor eased differ by more than 12% of the shorter and by more than 1 cm (GarmentCode's plain seams differ by at most 10% (trouser inseams) or by at most 0.7 cm (back shoulders eased into front ones)). Seams where one side joins a cuff, waistband, skirt tier or a `lower_interface` are gathers and only GSL501 applies; sleeve caps have GSL509. `passes/seam_lengths.py`; docs/interchange.md explains the defaults."),
    Code("GSL509", W, "sleeve cap ease out of range", "Summed over a sleeve's seams with a bodice, the sleeve cap is more than 15% longer than the armhole (a set-in sleeve eases in 0–15%; more is a gathered, puffed cap, which GSL cannot mark as intended) or more than 2% shorter. Reported once per sleeve; the message gives both lengths."),
    # --- GSL6xx: repairs (each says what changed) ----------------------------------------
    Code("GSL601", I, "merged short edge", "A repair merged an edge shorter than 0.01 cm into its neighbour (the neighbour's curve is kept, re-expressed over its new end) and re-indexed stitches."),
    Code("GSL602", I, "dropped invalid panel", "A repair removed a panel that cannot be meshed, and its stitches."),
    Code("GSL603", I, "dropped invalid stitch", "A repair removed a stitch with a bad or duplicate reference, or one that reused an already stitched edge."),
    Code("GSL604", I, "reversed edge loop", "A repair reversed an inward-facing panel loop: vertex order, edge order, each curve reversed, stitch edge indices remapped."),
    Code("GSL605", I, "snapped near-duplicate vertices", "A repair merged consecutive vertices closer than 0.005 cm, dropping the zero-length edge between them (and any stitch on it)."),
    Code("GSL606", I, "clamped numeric outlier", "A repair clamped a curve parameter or coordinate to its documented limit, wrapped a rotation into (-180, 180], set an arc's large_arc flag from its sagitta, or straightened a curve whose parameters cannot exist."),
    Code("GSL607", I, "rewrote inconsistent field", "A reader consistency error (counts, ids, samples, side, order) that the canonical printing resolves: the repaired document is rewritten from the IR."),
    Code("GSL608", I, "recovered unreadable item", "While reading a document for repair, an unreadable item was dropped (a panel, a stitch) or replaced by a default (a meta field, a rotation, a curve by a straight line)."),
    Code("GSL609", E, "repair would be destructive", "The repair removes a panel, more than 5% of the garment's panel area or more than 10% of its distinct stitches: the result is no longer the garment that was written. It is not written (`gslc repair`, `lint --fix`) nor counted ready (`gslc check`) without `--allow-destructive`; the message says what it would remove. With `--allow-destructive` the same code is a warning among the changes."),
    Code("GSL610", I, "re-chained a loop missing a vertex", "While reading a document for repair, a panel with one edge more than vertices (a vertex left out) kept its vertices: the two edges around the gap were joined into one straight edge, at the place where the curves' samples and the stitched edge lengths agree best, and stitches were re-indexed."),
    Code("GSL611", I, "exchanged two vertices back", "A panel's outline crossed itself (GSL403) and exchanging two consecutive vertices makes it valid: they were written in the wrong order, and the repair puts them back instead of dropping the panel (edges, curves and stitches unchanged)."),
    Code("GSL612", W, "completed a truncated document", "`gslc repair --complete` (and `gslc predict` when generation stops at its token budget) closed a document cut off mid-way (GSL002): the unfinished last item is dropped (a panel without its whole outline, a stitch, a curve: a panel's edges not yet written become straight lines), the open lists and objects are closed and the meta counts set to what remains. The message says what was kept and dropped; the same prefix always gives the same document."),
    # --- GSL7xx: GarmentCode codec ------------------------------------------------------
    Code("GSL701", E, "not a GarmentCode specification", "The file is not JSON, or the JSON is not an object whose `pattern.panels` is a non-empty object."),
    Code("GSL702", W, "edges do not chain", "A panel's edges are not [i, i+1 mod n]; they were re-chained by following endpoints."),
    Code("GSL703", W, "invalid stitch reference dropped", "A GarmentCode stitch names a missing panel or edge and was dropped."),
    Code("GSL704", W, "legacy curvature form", "A legacy `curvature: [u, v]` or absolute coordinates were converted."),
    Code("GSL705", E, "cannot encode panel", "A panel is malformed: its vertices are not [x, y] number pairs; an edge's `endpoints` are not two indices of its vertices, or the edges do not form one loop; a `curvature` has an unknown type or the wrong `params` (a circle's radius must be positive); a translation or rotation is not 3 numbers; a label is not a string; or a field is null. The garment is not encoded (every error of the specification is reported)."),
    Code("GSL706", E, "number out of range in a specification", "A vertex, translation, rotation or curve parameter is NaN, infinite (Python's json reads and writes both) or beyond the double range, or would be, in the text, beyond what a GSL document holds (1e6 in absolute value, GSL409: e.g. after the unit conversion, or in a curve computed from it). The garment is not encoded."),
    Code("GSL707", E, "invalid specification properties", "`properties` is not an object, `units_in_meter` is not a number in [1, 10000] (1: metres, 100: centimetres, GarmentCode's; 1000: millimetres), or `curvature_coords` is neither \"relative\" nor \"absolute\". A wrong unit would scale the whole garment by orders of magnitude, or mirror it; it is not encoded."),
    Code("GSL708", E, "malformed stitch", "`pattern.stitches` is not an array, or a stitch is not `[{\"panel\": name, \"edge\": index}, {...}]`, optionally followed by a string (`\"right_wrong\"`). The garment is not encoded (a well-formed stitch naming a missing panel or edge is GSL703)."),
    # --- GSL8xx: lowering to a mesh ---------------------------------------------------
    Code("GSL801", E, "panel cannot be meshed", "The panel's outline, discretized at the lowering resolution, is not a simple polygon (or the triangulator failed on it); the message says why. A finer resolution or a repair of the outline helps."),
    Code("GSL802", E, "seam collapses an edge", "Sewing the stitches (transitively, through shared corners) would join both ends of a stitched edge into one vertex (two crossed stitches between adjacent edges of two panels do). Lint's stitch_geometry pass reports it from the corners; lowering refuses such a garment."),
    Code("GSL803", E, "mesh would be too large", "At the requested resolution the garment's box mesh would exceed 4 million faces (the panel area or the resolution is off by orders of magnitude); nothing is allocated."),
    # --- GSL9xx: batch runs and their outputs (gslc/batch.py) ----------------------------
    Code("GSL901", E, "two inputs map to one output", "Two inputs of a batch would write the same output file (the output tree mirrors the input tree, so this happens with files of one name given from different folders, or two input folders holding the same relative path). Nothing is written."),
    Code("GSL902", E, "output would replace an input", "An output path is one of the inputs, or `-o` is an input folder. Nothing is written unless `--force` is given."),
    Code("GSL903", E, "output is a file but several inputs need a folder", "`-o` names an existing file while the batch has several inputs. Nothing is written."),
    Code("GSL904", E, "cannot write output", "An output file could not be written (full disk, no permission, a file where a folder belongs). The run stops; the item being written leaves nothing behind, the items before it are complete."),
    Code("GSL905", E, "internal error", "gslc failed on this input in a way it does not diagnose: a bug in gslc. The batch goes on with the other inputs; please report the input."),
    # --- GSL91x: bounds on evaluation, pictures and simulation inputs -------------------
    Code("GSL910", E, "garment too large to evaluate", "The garment's panel outlines total more than 1 km (the shared GarmentCode data's longest: 137 m). The 2D metrics sample outlines every 1 mm, so such a garment (a coordinate off by orders of magnitude) would take minutes and gigabytes; it is refused before anything is sampled, and `gslc eval` counts the prediction as not evaluated."),
    Code("GSL911", E, "picture would be too large", "The pattern sheet does not fit 24 inches even at the coarsest drawing scale (1:10,000,000), or a PNG would exceed 100 million pixels (lower --dpi); nothing is drawn."),
    Code("GSL912", E, "not a body mesh", "The body file is not a triangle mesh: it is empty, not a mesh format (text, an image), has no faces, faces that name missing vertices, or non-finite vertices."),
    # --- GSL93x: pattern-maker interchange (gslc/exchange: DXF-AAMA/ASTM, SVG, PDF) -------------
    Code("GSL931", E, "not a readable DXF file", "The input is not DXF (text, binary garbage, a truncated file) even after ezdxf's recovery mode. Nothing is written."),
    Code("GSL932", E, "no closed boundary", "A piece (or the whole file: e.g. one holding only text or open lines) has no closed polyline on layer 1 (boundary) or 14 (sew line), or its outline encloses no area: the piece is skipped, and a file without any piece writes nothing."),
    Code("GSL933", W, "unknown DXF layers skipped", "Entities on layers outside the AAMA/ASTM D6673 layer numbers were skipped; the message lists the layers."),
    Code("GSL934", W, "broken DXF entity skipped", "ezdxf's audit fixed or removed an invalid entity, or an INSERT names a block that does not exist; the message says which."),
    Code("GSL935", W, "unknown DXF units", "`$INSUNITS` is not inches, millimetres, centimetres or metres; millimetres are assumed (the AAMA default for metric files)."),
    Code("GSL936", W, "no sew line in DXF piece", "The piece has a boundary (cut line, layer 1) but no sew line (layer 14): its cut line becomes the GSL outline, seam allowance included."),
    Code("GSL937", W, "sidecar does not match the DXF", "The stitch sidecar names a piece or an edge that the DXF lacks (that stitch is dropped), or a piece of the DXF is missing from it (default placement)."),
    Code("GSL938", E, "unreadable stitch sidecar", "The sidecar given with `--stitches` is not JSON in the gslc-dxf-sidecar format."),
    # --- GSL94x: training sets (gslc/dataset: gslc dataset build, stats, export) ----------------
    Code("GSL941", W, "design parameters unreadable", "The garment folder's `design_params.yaml` cannot be read, is not YAML, or has no `design.meta` mapping: the garment's row is kept with empty garment type labels (upper, wb, bottom)."),
    Code("GSL942", W, "rows without images left out of an export", "`gslc dataset export` found rows without both a front and a back image (the garment folder's `*_render_front.png` / `*_render_back.png`, or `gslc dataset render`'s views under the dataset's `images/`); they are not exported, and the message names the first ones. `--strict` makes it exit 1."),
    Code("GSL943", E, "not a dataset folder", "`gslc dataset stats` or `export` was given a folder without `data/*.parquet`: not the `-o` folder of `gslc dataset build`, or a build without rows."),
    Code("GSL944", E, "tokenizer cannot be loaded", "`--tokenizer` names a file that is not a Hugging Face `tokenizer.json` the `tokenizers` package can load (or the package is missing). Nothing is built."),
    Code("GSL947", E, "cannot start or join Ray", "`--engine ray` could not start a local Ray instance or connect to the cluster at `--ray-address` (wrong address, cluster down, version mismatch); the message gives Ray's reason. Nothing more is built; the shards written so far stay (resume with `--resume`)."),
    # GSL945-946: gslc dataset render (gslc/dataset/render.py, gslc/render/photo.py)
    Code("GSL945", E, "draped mesh cannot be rendered", "A row's draped mesh (its `sim_mesh`, or the file `--meshes DIR` has for its id) is not a triangle mesh trimesh can read, or has no finite vertex. That row gets no images; the others are rendered."),
    Code("GSL946", E, "no OpenGL renderer", "`gslc dataset render` needs an OpenGL context on headless EGL (the moderngl package, libEGL and Mesa's drivers, or a GPU driver) and none could be made; the message gives the reason. Nothing is rendered (a worker forked from a process holding a context cannot make one either: its rows fail with this code). Dataset images are never drawn with a lesser renderer."),
    # --- GSL95x: image-to-GSL prediction (gslc/predict.py: gslc predict) ----------------------------
    Code("GSL951", E, "image cannot be read", "A front or back image given to `gslc predict` does not exist or is not an image Pillow can decode (an empty, truncated or non-image file). Nothing is generated for that garment."),
    Code("GSL952", E, "not a model folder", "`--model` is not a Hugging Face `save_pretrained` folder that transformers can load: no `config.json`, no processor (`preprocessor_config.json` / `processor_config.json` and a tokenizer), or weights that do not load. The message gives the loader's reason."),
    Code("GSL953", E, "not a vision-language model", "The model folder holds a text-only model (no image processor, or a configuration AutoModelForImageTextToText does not know): it cannot read the garment's images. Use a Qwen2-VL, Qwen2.5-VL or Qwen3-VL family checkpoint."),
    Code("GSL954", E, "model packages not installed", "`gslc predict` needs torch, torchvision and transformers, and constrained decoding a grammar engine (llguidance or xgrammar): `pip install 'gslc[model]'`. The message names what is missing."),
    Code("GSL955", W, "generation stopped at the token budget", "The model had not closed the document after `--max-new-tokens` tokens: the prefix was completed (GSL612) so the garment can still be decoded; raise the budget for the whole garment."),
    Code("GSL956", E, "cannot drape the prediction", "`gslc predict --sim` (gslc.predict.simulation) cannot set up the drape: warp-lang is not installed (`pip install 'gslc[sim]'`), the device is not there (`--device cuda` without a CUDA device), the body or segmentation file cannot be read, or `--pass-through-arms` is given with `--body` but no `--segmentation`. It is refused before any model is loaded or garment generated (a body file that is not a mesh is GSL912)."),
]

CODES: dict[str, Code] = {c.code: c for c in _CODES}


class DiagnosticError(ValueError):
    """An operation refused its input before doing the work; `diagnostics` say why (error level).
    str(): each diagnostic as `error[CODE]: message` (and its help), for a command to print."""

    def __init__(self, diagnostics: list[Diagnostic]):
        super().__init__("; ".join(f"{d.severity.value}[{d.code}]: {d.message}" + (f" (help: {d.help})" if d.help else "")
                                   for d in diagnostics))
        self.diagnostics = diagnostics


def make(code: str, message: str, path: Path = (), *, help: str | None = None,
         fix: str | None = None, severity: Severity | None = None) -> Diagnostic:
    """Create a diagnostic for a registered code (its severity unless overridden)."""
    c = CODES[code]
    return Diagnostic(code, message, severity or c.severity, tuple(path), None, help, fix)


def has_errors(diags: Iterable[Diagnostic]) -> bool:
    return any(d.severity is Severity.ERROR for d in diags)


def render_markdown() -> str:
    lines = ["# gslc diagnostics", "",
             "Every code gslc reports, generated from `gslc/diagnostics.py` "
             "(`python -m gslc.diagnostics > docs/diagnostics.md`). Codes are stable: a code is never "
             "reused for another meaning.", "",
             "| code | severity | title | meaning |", "|---|---|---|---|"]
    for c in _CODES:
        # the anchor is what SARIF helpUri links to (gslc/report.py)
        lines.append(f'| <a id="{c.code.lower()}"></a>`{c.code}` | {c.severity.value} | {c.title} | {c.explanation} |')
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(render_markdown(), end="")
