"""`gslc dataset build` throughput and memory: the 164 shared garments replicated (hard links) into
a temporary GarmentCodeData-style tree of --garments folders, built with a locally trained BPE
tokenizer (GSL + stats + token counts). Prints garments/s per core for --jobs 1 and 2, the peak
RSS of the building process and of its workers, and where one garment's time goes.

    python bench/dataset.py [--garments 5000] [--jobs 1,2] [--tokenizer-style qwen2|single-word]
    (--jobs '': the per-step table only)

The tokenizer is trained here (no downloads) but built like the paper's model's (Qwen3-VL):
Qwen2/Qwen3's tokenizer.json is an NFC normalizer, a regex Split (gslc.dataset.tokens.QWEN2_PATTERN,
"isolated"), byte-level BPE over each piece and the ByteLevel post-processor, so a GSL document is
~6,000 short pieces (every digit its own), mostly repeats. The vocabulary asked for is Qwen's size;
trained on GSL alone it stops where no merge is left (452 tokens: no piece is longer than a word,
a punctuation run or a digit, which is what a real vocabulary makes of them too). Such pieces make
tokenizers' encode slower than one long word (per-piece work; the last row of the per-step table),
which is why gslc counts them itself (gslc/dataset/tokens.py). `--tokenizer-style single-word` is
the tokenizer this benchmark used before, kept for comparison rows: byte-level BPE without the
regex, the whole document one BPE word, as no VLM tokenizer works.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _data import SHARED, machine, spec_paths


def replicate(dest: Path, n: int) -> None:
    """n garment folders rep{r}/<name>/ (GarmentCodeData's layout) hard-linking the shared files."""
    specs = spec_paths()
    for k in range(n):
        spec = specs[k % len(specs)]
        name = spec.name.removesuffix("_specification.json")
        folder = dest / f"rep{k // len(specs):03d}" / name
        folder.mkdir(parents=True)
        os.link(spec, folder / spec.name)
        if (spec.parent / "design_params.yaml").is_file():
            os.link(spec.parent / "design_params.yaml", folder / "design_params.yaml")


QWEN2_VOCAB = 151_643  # its BPE vocabulary, special tokens aside
TOKENIZER_STYLES = ("qwen2", "single-word")
ENCODE_ROW = "the same counts by tokenizers' encode"


def train_tokenizer(path: Path, style: str = "qwen2") -> None:
    """A BPE tokenizer trained on every 8th shared garment's canonical GSL, saved as tokenizer.json."""
    from tokenizers import Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, processors, trainers

    from gslc.codec.garmentcode import encode, read_spec
    from gslc.dataset.tokens import QWEN2_PATTERN
    from gslc.document import print_gsl

    texts = [print_gsl(encode(read_spec(p)[0])[0]) for p in spec_paths()[::8]]
    tk = Tokenizer(models.BPE())
    byte_level = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    if style == "qwen2":
        tk.normalizer = normalizers.NFC()
        tk.pre_tokenizer = pre_tokenizers.Sequence([pre_tokenizers.Split(Regex(QWEN2_PATTERN), behavior="isolated"),
                                                    byte_level])
        tk.post_processor = processors.ByteLevel(trim_offsets=False)
    else:
        tk.pre_tokenizer = byte_level
    tk.decoder = decoders.ByteLevel()
    tk.train_from_iterator(texts, trainers.BpeTrainer(vocab_size=QWEN2_VOCAB if style == "qwen2" else 2048,
                                                      show_progress=False,
                                                      initial_alphabet=pre_tokenizers.ByteLevel.alphabet()))
    tk.save(str(path))


def stages(tokenizer: Path, repeats: int = 3) -> list[tuple[str, float]]:
    """CPU milliseconds per garment of each step of a row (build_row's calls, in its order), over
    the 164 shared specs in this process: each step over all of them `repeats` times, the least
    CPU time kept (other processes' load shows in wall time, much less in CPU time). The last
    row, not a step of build_row, is what the tokenizer's own encode takes for the same counts
    (what a tokenizer the fast count does not cover costs)."""
    from gslc.codec.fidelity import count_tokens
    from gslc.codec.garmentcode import encode, read_spec
    from gslc.dataset.garment import DEFAULT_PASSES, garment_labels, side_files, token_counter, topology_key
    from gslc.document import compact_text, print_gsl
    from gslc.passes import run_analysis

    paths = spec_paths()
    counter = token_counter(str(tokenizer))
    count, encode_fast = counter.count, counter.tokenizer.encode_batch_fast
    state: dict = {}

    def step(fn):
        return lambda: [fn(i, p) for i, p in enumerate(paths)]

    steps = [
        ("read + JSON", step(lambda i, p: state.setdefault("spec", {}).__setitem__(i, read_spec(p)[0]))),
        ("encode (spec → quantized IR)", step(lambda i, p: state.setdefault("g", {}).__setitem__(i, encode(state["spec"][i])[0]))),
        ("analysis passes (default)", step(lambda i, p: run_analysis(state["g"][i], list(DEFAULT_PASSES)))),
        ("print canonical GSL", step(lambda i, p: state.setdefault("text", {}).__setitem__(i, print_gsl(state["g"][i])))),
        ("design params (labels)", step(lambda i, p: garment_labels(p.parent))),
        ("side files + source path", step(lambda i, p: (side_files(p.parent, p.name.removesuffix("_specification.json")),
                                                        str(p.resolve())))),
        ("topology key", step(lambda i, p: topology_key(state["g"][i]))),
        ("lexical token count", step(lambda i, p: count_tokens(state["text"][i]))),
        ("compact layout (compact_text)", step(lambda i, p: state.setdefault("compact", {}).__setitem__(i, compact_text(state["text"][i])))),
        (f"BPE token counts (both layouts){'' if counter.fast else ', by encode'}",
         step(lambda i, p: [count(state[k][i]) for k in ("text", "compact")])),
        (ENCODE_ROW, step(lambda i, p: [len(encode_fast([state[k][i]])[0]) for k in ("text", "compact")])),
    ]
    out = []
    for name, fn in steps:
        best = float("inf")
        for _ in range(repeats):
            t = time.process_time()
            fn()
            best = min(best, time.process_time() - t)
        out.append((name, best * 1000 / len(paths)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garments", type=int, default=5000)
    ap.add_argument("--jobs", default="1,2", help="comma-separated --jobs values to measure ('' for none: the steps only)")
    ap.add_argument("--tokenizer-style", choices=TOKENIZER_STYLES, default="qwen2",
                    help="qwen2: Qwen's regex pre-tokenizer (the default); single-word: the document one BPE word")
    args = ap.parse_args()
    if not SHARED.is_dir():
        sys.exit(f"no {SHARED}")
    print(f"{machine()}; load average {os.getloadavg()[0]:.1f} at start")
    with tempfile.TemporaryDirectory(prefix="gslc-dataset-bench-") as tmp:
        tmp = Path(tmp)
        replicate(tmp / "src", args.garments)
        train_tokenizer(tmp / "tokenizer.json", args.tokenizer_style)
        from tokenizers import Tokenizer

        vocab = Tokenizer.from_file(str(tmp / "tokenizer.json")).get_vocab_size()
        print(f"{args.garments} garment folders (the 164 shared ones replicated), "
              f"{args.tokenizer_style} BPE tokenizer ({vocab} tokens)")
        print(f"{'jobs':>4} {'seconds':>8} {'garments/s':>11} {'per core':>9} {'per CPU-s':>10} "
              f"{'parent RSS MB':>14} {'worker RSS MB':>14} {'load avg':>9}")
        for jobs in [int(j) for j in args.jobs.split(",") if j]:
            out = tmp / f"out{jobs}"
            # a fresh process per run: its own peak RSS (getrusage's children = the pool's workers)
            code = ("import resource, sys, time; from gslc.dataset import build, RowOptions; "
                    f"t=time.perf_counter(); s=build([{str(tmp / 'src')!r}], {str(out)!r}, "
                    f"RowOptions(tokenizer={str(tmp / 'tokenizer.json')!r}), jobs={jobs}); "
                    "dt=time.perf_counter()-t; "
                    "me, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)); "
                    "print(s.rows, s.rejects, dt, me.ru_maxrss, kids.ru_maxrss, "
                    "me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime)")
            r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                               cwd=Path(__file__).resolve().parent.parent)
            rows, rejects, dt, self_kb, child_kb, cpu = r.stdout.split()
            assert int(rows) + int(rejects) == args.garments
            rate = args.garments / float(dt)
            print(f"{jobs:4d} {float(dt):8.1f} {rate:11.0f} {rate / jobs:9.0f} {args.garments / float(cpu):10.0f} "
                  f"{int(self_kb) / 1024:14.0f} "
                  f"{int(child_kb) / 1024 if jobs > 1 else 0:14.0f} {os.getloadavg()[0]:9.1f}")
        tokenizer = tmp / "tokenizer.json"
        steps = stages(tokenizer)
    print("\none garment, in this process (CPU ms, least of 3 runs over the 164 shared specs):")
    for name, ms in steps:
        if name != ENCODE_ROW:
            print(f"  {name:46} {ms:7.2f}")
    print(f"  {'total':46} {sum(ms for name, ms in steps if name != ENCODE_ROW):7.2f}")
    print(f"  ({ENCODE_ROW:44} {dict(steps)[ENCODE_ROW]:7.2f})")


if __name__ == "__main__":
    main()
