"""Are `gslc dataset build`'s rows the same bytes as before a change? Builds the 164 shared
garments (nested as they are, 40 inputs a shard, a BPE tokenizer so both token counts are filled)
and writes every row, field by field, plus the SHA-256 of every file the build wrote, to a JSON
file; with --compare it checks a fresh build against such a file and names every difference.

    python bench/dataset_identity.py --save /tmp/rows-before.json      # before the change
    python bench/dataset_identity.py --compare /tmp/rows-before.json   # after: exit 1 on a difference

The tokenizer is trained once and saved beside the --save file (its `.tokenizer.json`), and --compare
uses that same file, so a changed printer cannot hide behind a retrained vocabulary.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

from _data import SHARED
from dataset import train_tokenizer


def snapshot(tokenizer: Path, jobs: int) -> dict:
    import pyarrow.parquet as pq

    from gslc.dataset import RowOptions, build

    with tempfile.TemporaryDirectory(prefix="gslc-dataset-identity-") as tmp:
        out = Path(tmp) / "out"
        summary = build([str(SHARED)], out, RowOptions(tokenizer=str(tokenizer)), shard_size=40, jobs=jobs)
        rows = {}
        for f in sorted((out / "data").glob("*.parquet")):
            for r in pq.read_table(f).to_pylist():
                rows[r["id"]] = r
        files = {p.relative_to(out).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
                 for p in sorted(out.rglob("*")) if p.is_file() and p.name != "README.md"}
        card = (out / "README.md").read_text()
    # the card names the builder's version only; the rest of the build's bytes are compared as files
    return dict(summary=dict(rows=summary.rows, rejects=summary.rejects, splits=summary.splits),
                rows=rows, files=files, card_sha256=hashlib.sha256(card.encode()).hexdigest())


def differences(before: dict, after: dict) -> list[str]:
    out = []
    if before["summary"] != after["summary"]:
        out.append(f"summary {before['summary']} -> {after['summary']}")
    for gid in sorted(set(before["rows"]) | set(after["rows"])):
        a, b = before["rows"].get(gid), after["rows"].get(gid)
        if a is None or b is None:
            out.append(f"{gid}: row {'added' if a is None else 'missing'}")
            continue
        out += [f"{gid}: {k} {str(a.get(k))[:60]!r} -> {str(b.get(k))[:60]!r}"
                for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    out += [f"file {name}: {before['files'].get(name)} -> {after['files'].get(name)}"
            for name in sorted(set(before["files"]) | set(after["files"]))
            if before["files"].get(name) != after["files"].get(name)]
    if before["card_sha256"] != after["card_sha256"]:
        out.append("README.md (the dataset card) differs")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path, help="write the rows of a build here")
    group.add_argument("--compare", type=Path, help="compare a build with the rows written here")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    if not SHARED.is_dir():
        sys.exit(f"no {SHARED}")
    ref = args.save or args.compare
    tokenizer = ref.with_suffix(".tokenizer.json")
    if args.save:
        train_tokenizer(tokenizer)
        snap = snapshot(tokenizer, args.jobs)
        args.save.write_text(json.dumps(snap, sort_keys=True))
        print(f"{len(snap['rows'])} rows, {len(snap['files'])} files -> {args.save}")
        return
    before = json.loads(args.compare.read_text())
    after = json.loads(json.dumps(snapshot(tokenizer, args.jobs), sort_keys=True))
    diff = differences(before, after)
    for line in diff[:50]:
        print(line)
    print(f"{len(after['rows'])} rows, {len(after['files'])} files: "
          + ("identical" if not diff else f"{len(diff)} differences"))
    sys.exit(1 if diff else 0)


if __name__ == "__main__":
    main()
