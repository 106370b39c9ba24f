"""One garment folder → one dataset row (or a reject): the per-item function of `gslc dataset build`.

It is the same function whatever runs it: in-process, gslc/batch.py's process pool, or a Ray task.
It reads the spec (bounded), encodes it to canonical GSL, runs the selected analysis passes, and
derives everything a row holds: counts, edge-type counts, garment type labels from
`design_params.yaml`, the panel-graph topology key, the split, token counts and the paths of the
dataset's own files (renders, draped mesh, body measurements) beside the spec.
"""
from __future__ import annotations

import hashlib
import os
import re
from collections import Counter
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

from .. import batch
from ..codec.fidelity import count_tokens
from ..codec.garmentcode import encode, read_spec
from ..diagnostics import Diagnostic, has_errors, make
from ..document import compact_text, print_gsl
from ..ir import Garment
from .tokens import TokenCounter

SPEC_SUFFIX = "_specification.json"
SPLITS = ("train", "validation", "test")
# the analysis passes a build runs by default: the structural ones (references, curve parameters,
# one connected garment) at ~1 ms a garment; `--passes all` adds the geometric ones (~50x slower)
DEFAULT_PASSES = ("curve_params", "stitch_refs", "connectivity")
LABEL_KEYS = ("upper", "wb", "bottom")  # GarmentCode's MetaGarment components (design.meta)


@dataclass(frozen=True)
class RowOptions:
    """Everything a row depends on besides its input (so a resumed build can check it is the same)."""
    passes: tuple[str, ...] | None = DEFAULT_PASSES  # None: every analysis pass
    split: str = "random"  # "random" (hash of id) or "topology" (hash of the topology key)
    fractions: tuple[float, float, float] = (0.9, 0.05, 0.05)
    seed: int = 0
    tokenizer: str | None = None  # a Hugging Face tokenizer.json

    def fingerprint(self) -> dict:
        tok = None
        if self.tokenizer is not None:
            tok = hashlib.sha256(Path(self.tokenizer).read_bytes()).hexdigest()
        return dict(passes=list(self.passes) if self.passes is not None else "all", split=self.split,
                    fractions=list(self.fractions), seed=self.seed, tokenizer_sha256=tok)


def garment_id(rel: Path) -> str:
    """A garment's id: the spec's path below its input folder without `_specification.json`,
    and `D/D` shortened to `D` (GarmentCodeData's folder-per-garment layout), so the id is the
    garment folder's relative path — unique, like the path itself."""
    name = rel.name[:-len(SPEC_SUFFIX)] if rel.name.endswith(SPEC_SUFFIX) else rel.stem
    parent = rel.parent
    if parent.name == name:
        return parent.as_posix()
    return (parent / name).as_posix()


# --- topology ----------------------------------------------------------------------------------

def topology_key(g: Garment) -> str:
    """A key equal for garments whose panel graphs are the same up to renaming panels.

    The graph: one node per panel labelled with its edge count; one (multi-)edge per stitch
    between the panels it joins (a loop when both ends are on one panel). The key hashes the
    multiset of node labels refined by Weisfeiler-Lehman colour refinement (each round: a node's
    colour and the sorted multiset of its neighbours' colours, one entry per stitch), run for as
    many rounds as there are panels. Isomorphic graphs always get one key, so a topology split
    can never put twins on two sides; the rare non-isomorphic graphs WL cannot tell apart also
    share one, which only makes the held-out set coarser."""
    index = g.panel_index()
    colour = [str(len(p.edges)) for p in g.panels]
    neighbours: list[list[int]] = [[] for _ in g.panels]
    for s in g.stitches:
        a, b = index[s.a.panel], index[s.b.panel]
        neighbours[a].append(b)
        neighbours[b].append(a)
    for _ in range(len(colour)):
        refined = [_digest(colour[i] + "|" + ",".join(sorted(colour[j] for j in neighbours[i])))
                   for i in range(len(colour))]
        if len(set(refined)) == len(set(colour)):  # stable partition: more rounds change nothing
            colour = refined
            break
        colour = refined
    return _digest(";".join(sorted(colour)) + f"#{len(g.stitches)}")[:16]


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def split_of(key: str, fractions: tuple[float, float, float], seed: int) -> str:
    """The split of a garment (random mode: key = its id) or of a whole topology (key = topology):
    a uniform number in [0, 1) from SHA-256 of seed and key, cut at the cumulative fractions."""
    u = int.from_bytes(hashlib.sha256(f"{seed}:{key}".encode()).digest()[:8], "big") / 2.0 ** 64
    if u < fractions[0]:
        return SPLITS[0]
    return SPLITS[1] if u < fractions[0] + fractions[1] else SPLITS[2]


# --- design parameters and the files beside the spec -------------------------------------------

_META_BLOCK = re.compile(r"^  meta:\n((?:    .*\n|\s*\n)*)", re.M)


def garment_labels(folder: Path) -> tuple[dict[str, str | None], list[Diagnostic]]:
    """`design.meta.{upper,wb,bottom}.v` of the folder's design_params.yaml (all None without one).

    Only the `meta:` block is parsed when it can be cut out (GarmentCodeData writes it with two
    spaces under `design:`): the whole 14 KB file through PyYAML costs more than the rest of a row.
    A dataset has few distinct blocks (its garment types' combinations), so each is parsed once."""
    path = folder / "design_params.yaml"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return dict.fromkeys(LABEL_KEYS), []
    except (OSError, ValueError) as e:
        return dict.fromkeys(LABEL_KEYS), [_design_problem(path, f"cannot read it: {e}")]
    meta = _META_BLOCK.search(text)
    values, why = _block_labels(meta.group(1)) if meta is not None else _labels(text, block=False)
    return dict(zip(LABEL_KEYS, values)), [_design_problem(path, why)] if why else []


def _labels(text: str, block: bool) -> tuple[tuple[str | None, ...], str | None]:
    """The labels in YAML text (the `meta:` block's lines, or the whole file), or all None and
    why they cannot be read."""
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    none = (None,) * len(LABEL_KEYS)
    try:
        if block:
            meta = yaml.load("meta:\n" + text, Loader=loader)["meta"]
        else:
            doc = yaml.load(text, Loader=loader)
            meta = doc.get("design", {}).get("meta", {}) if isinstance(doc, dict) else None
    except yaml.YAMLError as e:
        return none, f"not YAML: {str(e).splitlines()[0]}"
    if not isinstance(meta, dict):
        return none, "design.meta is not a mapping"
    values = []
    for k in LABEL_KEYS:
        v = meta.get(k)
        v = v.get("v") if isinstance(v, dict) else None
        values.append(v if isinstance(v, str) else None)
    return tuple(values), None


@lru_cache(maxsize=4096)
def _block_labels(lines: str) -> tuple[tuple[str | None, ...], str | None]:
    return _labels(lines, block=True)


def _design_problem(path: Path, why: str) -> Diagnostic:
    return replace(make("GSL941", f"design parameters unreadable, garment type labels left empty: {why}", (),
                        help="the row is kept; fix or remove design_params.yaml to get its labels"), file=str(path))


def side_files(folder: Path, name: str) -> dict[str, str | None]:
    """Absolute paths of the dataset's own files for this garment, None where absent: renders
    (`*_render_front.png`, `*_render_back.png`), the draped mesh (`*_sim.ply` or `.obj`) and
    body measurements (`*body_measurements.yaml`). GarmentCodeData names them after the garment;
    any prefix is accepted, the garment's own name first."""
    try:
        present = sorted(f.name for f in folder.iterdir() if f.is_file())
    except OSError:
        present = []

    def find(*suffixes: str) -> str | None:
        for suffix in suffixes:
            if name + suffix in present:
                return str((folder / (name + suffix)).resolve())
            for f in present:
                if f.endswith(suffix):
                    return str((folder / f).resolve())
        return None

    return dict(image_front=find("_render_front.png"), image_back=find("_render_back.png"),
                sim_mesh=find("_sim.ply", "_sim.obj"), body_measurements=find("body_measurements.yaml"))


# --- the row -----------------------------------------------------------------------------------

_token_counters: dict[str, TokenCounter] = {}  # tokenizer.json path → its counter, loaded once per process


def token_counter(path: str) -> TokenCounter:
    tc = _token_counters.get(path)
    if tc is None:
        tc = _token_counters[path] = TokenCounter(path)
    return tc


def build_row(options: RowOptions, task: batch.Task) -> batch.Outcome:
    """A garment's row (Outcome.result) or its reject (ok False, with the diagnostics why).
    Warnings travel with a kept row (Outcome.diagnostics)."""
    from ..passes import run_analysis

    src = task.item.src
    gid = garment_id(task.item.rel)
    spec, diags = read_spec(src)
    if spec is None:
        return batch.Outcome(False, diagnostics=diags, result=gid)
    g, codec_diags = encode(spec)
    diags = diags + [replace(d, file=str(src)) for d in codec_diags]
    if g is None or has_errors(diags):
        return batch.Outcome(False, diagnostics=diags, result=gid)
    lint = run_analysis(g, list(options.passes) if options.passes is not None else None)
    diags += [replace(d, file=str(src)) for d in lint]
    if has_errors(diags):
        return batch.Outcome(False, diagnostics=diags, result=gid)
    text = print_gsl(g)
    labels, label_diags = garment_labels(src.parent)
    diags += label_diags
    topology = topology_key(g)
    kinds = Counter(e.kind for p in g.panels for e in p.edges)
    edges_per_panel = [len(p.edges) for p in g.panels]
    row = dict(
        id=gid, source=os.path.realpath(src), gsl=text,
        content_hash=hashlib.sha256(text.encode()).hexdigest(),
        panels=len(g.panels), edges=sum(edges_per_panel), stitches=len(g.stitches),
        edges_per_panel=edges_per_panel,
        lines=kinds["line"], quadratics=kinds["quadratic"], cubics=kinds["cubic"], arcs=kinds["circle"],
        **labels, topology=topology,
        split=split_of(topology if options.split == "topology" else gid, options.fractions, options.seed),
        lexical_tokens=count_tokens(text), tokens_canonical=None, tokens_compact=None,
        **side_files(src.parent, src.name[:-len(SPEC_SUFFIX)] if src.name.endswith(SPEC_SUFFIX) else src.stem),
        warnings=sorted({d.code for d in diags}),
    )
    if options.tokenizer is not None:
        count = token_counter(options.tokenizer).count
        row["tokens_canonical"], row["tokens_compact"] = count(text), count(compact_text(text))
    return batch.Outcome(True, diagnostics=diags, result=row)
