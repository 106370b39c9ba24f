"""Writes the conformance corpus from the bundled examples: valid documents, and invalid ones
made by one targeted corruption each, with the diagnostic codes a conforming implementation
must report in a sidecar `NAME.expected.json`. Run from the project root:

    .venv/bin/python tests/conformance/make_corpus.py

The expected codes are written by hand in RECIPES below (not computed by gslc); the conformance
run (`gslc conformance tests/conformance`) is what checks gslc against them.
"""
from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).parent
EXAMPLES = HERE.parent.parent / "examples"
SKIRT = "rand_FPSMHLZATP.gsl.json"  # lines only
SHIRT = "rand_51JWFTSYE7.gsl.json"  # lines, cubics, arcs


def load(name):
    return json.loads((EXAMPLES / name).read_text())


def first(doc, kind):
    for pi, p in enumerate(doc["panels"]):
        for ei, e in enumerate(p["edges"]):
            if e["type"] == kind:
                return p, e
    raise LookupError(kind)


def text_recipe(source, edit):
    return lambda: edit((EXAMPLES / source).read_text())


def doc_recipe(source, edit):
    def make():
        d = load(source)
        edit(d)
        return json.dumps(d, indent=1)
    return make


def _set(path_fn, value):
    def edit(d):
        obj, key = path_fn(d)
        obj[key] = value
    return edit


# name: (maker, expected error/warning codes, description)
RECIPES = {
    "truncated": (text_recipe(SKIRT, lambda t: t[: len(t) // 2]), ["GSL002"], "document cut in half"),
    "trailing_comma": (text_recipe(SKIRT, lambda t: t.replace('"samples": 8,', '"samples": 8,,', 1)), ["GSL001"],
                       "two commas in a row"),
    "nan": (text_recipe(SKIRT, lambda t: t.replace('"scale": 2.50', '"scale": NaN', 1)), ["GSL005"], "NaN literal"),
    "duplicate_key": (text_recipe(SKIRT, lambda t: t.replace('"samples": 8,', '"samples": 8, "samples": 8,', 1)),
                      ["GSL004"], "meta.samples twice"),
    "not_an_object": (lambda: "[1, 2, 3]\n", ["GSL102"], "a JSON array"),
    "missing_meta": (doc_recipe(SKIRT, lambda d: d.pop("meta")), ["GSL101"], "no meta block"),
    "wrong_type": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][0], "rotation"), "none")), ["GSL102"],
                   "rotation is a string"),
    "unknown_field": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][0], "colour"), "red")), ["GSL103"],
                      "an extra panel field (a warning)"),
    "translation_length": (doc_recipe(SKIRT, lambda d: d["panels"][0]["translation"].append(0.0)), ["GSL104"],
                           "four translation components"),
    "edge_type": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][0]["edges"][0], "type"), "spline")), ["GSL105"],
                  "unknown edge type"),
    "bad_side": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][0], "side"), "left")), ["GSL106"],
                 "side is neither front nor back"),
    "version": (doc_recipe(SKIRT, _set(lambda d: (d["meta"], "version"), "9.9")), ["GSL107"], "unknown version"),
    "panel_count": (doc_recipe(SKIRT, _set(lambda d: (d["meta"], "panel_count"), 7)), ["GSL201"],
                    "meta.panel_count wrong"),
    "panel_ids": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][1], "id"), 9)), ["GSL202", "GSL206"],
                  "panel 2 renumbered 9: its id warns, stitches naming id 2 now name no panel"),
    "edge_count": (doc_recipe(SKIRT, lambda d: d["panels"][0]["edges"].pop()), ["GSL203"], "one edge missing"),
    "line_samples": (doc_recipe(SKIRT, _set(lambda d: (d["panels"][0]["edges"][0], "samples"), [[0.0, 0.0]])),
                     ["GSL204"], "samples on a line"),
    "sample_count": (doc_recipe(SHIRT, lambda d: first(d, "cubic")[1]["samples"].pop()), ["GSL205"],
                     "seven samples where meta says eight"),
    "stitch_panel": (doc_recipe(SKIRT, _set(lambda d: (d["stitches"][0], "to_panel_id"), 99)), ["GSL206"],
                     "a stitch to panel 99"),
    "stitch_edge": (doc_recipe(SKIRT, _set(lambda d: (d["stitches"][0], "to_edge_index"), 99)), ["GSL206"],
                    "a stitch to edge 99"),
    "side_vs_tz": (doc_recipe(SKIRT, lambda d: d["panels"][0].update(
        side="front" if d["panels"][0]["side"] == "back" else "back")), ["GSL207"], "side contradicts t_z"),
    "samples_off_curve": (doc_recipe(SHIRT, lambda d: first(d, "cubic")[1]["samples"][2].__setitem__(0, 999.0)),
                          ["GSL208"], "a sample far from its curve (a warning)"),
    "params_missing": (doc_recipe(SHIRT, lambda d: first(d, "circle")[1].pop("params")), ["GSL209"],
                       "arc parameters recovered from samples (a warning)"),
    "panel_order": (doc_recipe(SKIRT, lambda d: d["panels"].reverse()), ["GSL202", "GSL210"],
                    "panels not sorted by name (warnings)"),
    "duplicate_name": (doc_recipe(SKIRT, lambda d: d["panels"][1].update(name=d["panels"][0]["name"])),
                       ["GSL211"], "two panels with one name"),
    "arc_flag": (doc_recipe(SHIRT, lambda d: first(d, "circle")[1]["params"].__setitem__(1, 1)), ["GSL212"],
                 "large_arc set on a small arc"),
    "edge_twice": (doc_recipe(SKIRT, lambda d: d["stitches"][1].update(
        from_panel_id=d["stitches"][0]["from_panel_id"], from_edge_index=d["stitches"][0]["from_edge_index"])),
                   ["GSL213"], "one edge in two stitches"),
    "precision": (doc_recipe(SKIRT, lambda d: d["panels"][0]["translation"].__setitem__(0, 1.23456)), ["GSL301"],
                  "a coordinate with five decimals (a warning)"),
    "stitch_order": (doc_recipe(SKIRT, lambda d: d["stitches"].reverse()), ["GSL202", "GSL303"],
                     "stitches in reverse order (warnings)"),
    "tiny_scale": (doc_recipe(SKIRT, _set(lambda d: (d["meta"], "scale"), 0.001)), ["GSL106", "GSL301"],
                   "σ below the smallest the text holds (found by bench/fuzz.py: fmt divided by zero)"),
    "huge_samples": (doc_recipe(SKIRT, _set(lambda d: (d["meta"], "samples"), 10 ** 9)), ["GSL106"],
                     "N_s of a billion (found by the property tests: repair ran out of memory)"),
    "orphan_panel": (doc_recipe(SKIRT, lambda d: (d.__setitem__("stitches", [s for s in d["stitches"] if 1 not in (
        s["from_panel_id"], s["to_panel_id"])]), d["meta"].__setitem__("stitch_count", len(d["stitches"])),
        [s.__setitem__("stitch_id", i + 1) for i, s in enumerate(d["stitches"])])), ["GSL502"],
                     "panel 1 has no stitches"),
}


def main():
    for sub in ("valid", "invalid"):
        (HERE / sub).mkdir(exist_ok=True)
        for old in (HERE / sub).glob("*.json"):
            old.unlink()
    for src in sorted(EXAMPLES.glob("*.gsl.json")):
        (HERE / "valid" / src.name).write_text(src.read_text())
        compact = json.dumps(json.loads(src.read_text()), separators=(",", ":"))
        (HERE / "valid" / src.name.replace(".gsl.json", "_compact.gsl.json")).write_text(compact + "\n")
    for name, (make, codes, what) in RECIPES.items():
        (HERE / "invalid" / f"{name}.gsl.json").write_text(make())
        (HERE / "invalid" / f"{name}.expected.json").write_text(
            json.dumps({"codes": sorted(codes), "description": what}, indent=1) + "\n")
    print(f"wrote {len(list((HERE / 'valid').glob('*.gsl.json')))} valid and {len(RECIPES)} invalid documents")


if __name__ == "__main__":
    main()
