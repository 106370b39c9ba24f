"""What `gslc predict` adds around the model, measured on the shared GarmentCode garments.

1. Grammar overhead per token: for the median garment's canonical GSL, tokenized with the given
   BPE, the CPU µs per token of computing the next-token mask and consuming the token, in
   llguidance (LLMatcher) and xgrammar (GrammarMatcher) under `gslc grammar --format lark` in
   the canonical and the json layouts, and of StreamValidator.feed on the token's text.
2. Token efficiency: tokens per garment (median, p90, max over the shared garments) of GSL
   canonical, GSL compact and the GarmentCode specification JSON as GarmentCode writes it.
3. Post-generation cost: gslc.predict.finish + garment_outputs (lint, repair, GarmentCode
   spec, pattern PNG) + writing the files, on the median garment and on it cut at two thirds
   (completion first), each in a fresh interpreter (bench/predict_post.py): the first garment of
   a run without and with the Predictor's warm-up (the outputs' imports, started before the
   model loads), and the later garments of a batch (best of the passes after the first).

The tokenizer: `--tokenizer tokenizer.json`, or `--qwen-tiktoken qwen.tiktoken` (Qwen's BPE
ranks, shipped in the PyPI wheel `dashscope` as dashscope/resources/qwen.tiktoken; converted
here with transformers' TikTokenConverter), else a byte-level BPE trained on a quarter of the
garments (a stand-in: its counts are not a real model's).

    .venv/bin/python bench/predict.py --qwen-tiktoken /path/to/qwen.tiktoken
    .venv/bin/python bench/predict.py --post-only      # section 3 alone (no tokenizer needed)
"""
from __future__ import annotations

import argparse
import base64
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

from _data import machine, spec_paths

from gslc.codec.garmentcode import encode
from gslc.document import compact_text, print_gsl
from gslc.grammar.export import export
from gslc.stream import StreamValidator

QWEN_PATTERN = (r"(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}| ?[^\s\p{L}\p{N}]+[\r\n]*|"
                r"\s*[\r\n]+|\s+(?!\S)|\s+")  # Qwen's pre-tokenizer: digits one by one
QWEN_SPECIAL = ["<|endoftext|>", "<|im_start|>", "<|im_end|>"]


def qwen_tokenizer(path: str):
    from transformers import PreTrainedTokenizerFast
    from transformers.convert_slow_tokenizer import TikTokenConverter

    class FromFile(TikTokenConverter):
        @staticmethod
        def load_tiktoken_bpe(tiktoken_url: str) -> dict[bytes, int]:  # the file's format: base64 token, rank
            with open(tiktoken_url, "rb") as f:
                return {base64.b64decode(tok): int(rank) for tok, rank in (line.split() for line in f if line.strip())}

    tk = FromFile(vocab_file=path, pattern=QWEN_PATTERN, extra_special_tokens=QWEN_SPECIAL).converted()
    return PreTrainedTokenizerFast(tokenizer_object=tk, eos_token="<|im_end|>", pad_token="<|endoftext|>"), "Qwen BPE (dashscope qwen.tiktoken)"


def trained_tokenizer(texts: list[str]):
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import PreTrainedTokenizerFast

    tk = Tokenizer(models.BPE())
    tk.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tk.decoder = decoders.ByteLevel()
    tk.train_from_iterator(texts[::4], trainers.BpeTrainer(vocab_size=2048, special_tokens=["<|im_end|>"], show_progress=False,
                                                           initial_alphabet=pre_tokenizers.ByteLevel.alphabet()))
    return PreTrainedTokenizerFast(tokenizer_object=tk, eos_token="<|im_end|>"), "byte-level BPE trained here (2,048)"


def engine_cost(name: str, tokenizer, grammar: str, ids: list[int]) -> float:
    """CPU µs per token of mask + consume over the whole document."""
    n_vocab = len(tokenizer)
    if name == "llguidance":
        import llguidance as llg
        import llguidance.hf
        import llguidance.torch as lt

        tok = llguidance.hf.from_tokenizer(tokenizer, n_vocab=n_vocab)
        g = llg.grammar_from("lark", grammar)
        m = llg.LLMatcher(tok, g, log_level=0)
        mask = lt.allocate_token_bitmask(1, n_vocab)
        t0 = time.process_time()
        for t in ids:
            lt.fill_next_token_bitmask(m, mask, 0)
            assert m.consume_token(t)
        return (time.process_time() - t0) / len(ids) * 1e6
    import xgrammar as xgr

    info = xgr.TokenizerInfo.from_huggingface(tokenizer, vocab_size=n_vocab, stop_token_ids=[tokenizer.eos_token_id])
    compiled = xgr.GrammarCompiler(info).compile_grammar(xgr.Grammar.from_lark(grammar))
    m = xgr.GrammarMatcher(compiled)
    mask = xgr.allocate_token_bitmask(1, n_vocab)
    t0 = time.process_time()
    for t in ids:
        m.fill_next_token_bitmask(mask)
        assert m.accept_token(t)
    return (time.process_time() - t0) / len(ids) * 1e6


def validator_cost(tokenizer, text: str, ids: list[int], whitespace: str) -> float:
    pieces = [tokenizer.decode([t]) for t in ids]
    assert "".join(pieces) == text
    v = StreamValidator(whitespace=whitespace)
    t0 = time.process_time()
    for p in pieces:
        v.feed(p)
    assert v.complete
    return (time.process_time() - t0) / len(ids) * 1e6


def quantiles(xs: list[int]) -> tuple[int, int, int]:
    xs = sorted(xs)
    return int(statistics.median(xs)), xs[int(0.9 * (len(xs) - 1))], xs[-1]


POST_PASSES = 4  # in one process: the first garment, then three later ones


def post_runs(text: str, cut: bool, warm_up: bool) -> dict:
    """bench/predict_post.py in a fresh interpreter: the warm-up's and each pass's [wall, CPU] s."""
    script = Path(__file__).with_name("predict_post.py")
    flags = ["--passes", str(POST_PASSES)] + ["--cut"] * cut + ["--warm-up"] * warm_up
    out = subprocess.run([sys.executable, str(script), *flags], input=text, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def post_table(text: str) -> None:
    print("\n## After generation: finish + outputs (lint, repair, spec, pattern PNG) + write, median garment\n")
    print("Each run a fresh interpreter; wall / CPU s. The warm-up runs while the model loads.\n")
    print("| input | garment | warm-up | finish | outputs | write | total wall | total CPU |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for label, raw, cut in (("whole document", text, False), ("cut at 2/3, completed first", text[:len(text) * 2 // 3], True)):
        for warm in (False, True):
            run = post_runs(raw, cut, warm)
            rows = [("first of a run, warm-up" if warm else "first of a run, no warm-up", run["passes"][0])]
            if not warm:  # later garments: the best pass after the first, by CPU
                rows.append(("later in a batch", min(run["passes"][1:], key=lambda p: sum(v[1] for v in p.values()))))
            for which, p in rows:
                w = run["warm_up"] if warm and which.startswith("first") else None
                cells = [f"{p[k][0]:.3f} / {p[k][1]:.3f}" for k in ("finish", "outputs", "write")]
                total = [sum(p[k][i] for k in p) for i in (0, 1)]
                print(f"| {label} | {which} | {f'{w[0]:.3f} / {w[1]:.3f}' if w else ''} | {' | '.join(cells)} | "
                      f"{total[0]:.3f} | {total[1]:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tokenizer", help="a Hugging Face tokenizer.json")
    ap.add_argument("--qwen-tiktoken", help="Qwen's qwen.tiktoken BPE ranks (from the dashscope wheel)")
    ap.add_argument("--post-only", action="store_true",
                    help="only section 3, on the median garment by characters (no tokenizer)")
    args = ap.parse_args()
    paths = spec_paths()
    garments = [(p, encode(json.loads(p.read_text()))[0]) for p in paths]
    garments = [(p, g) for p, g in garments if g is not None]
    texts = [print_gsl(g) for _, g in garments]
    if args.post_only:
        print(f"# bench/predict.py --post-only — {machine()}; load average {os.getloadavg()[0]:.1f}")
        post_table(sorted(texts, key=len)[len(texts) // 2])
        print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
        return
    if args.qwen_tiktoken:
        tokenizer, what = qwen_tokenizer(args.qwen_tiktoken)
    elif args.tokenizer:
        from transformers import PreTrainedTokenizerFast

        tokenizer, what = PreTrainedTokenizerFast(tokenizer_file=args.tokenizer), os.path.basename(args.tokenizer)
    else:
        tokenizer, what = trained_tokenizer(texts)
    print(f"# bench/predict.py — {machine()}; load average {os.getloadavg()[0]:.1f}; tokenizer: {what}\n")

    counts = {"GSL canonical": [], "GSL compact": [], "GarmentCode JSON": []}
    for (p, _), text in zip(garments, texts):
        counts["GSL canonical"].append(len(tokenizer.encode(text)))
        counts["GSL compact"].append(len(tokenizer.encode(compact_text(text))))
        counts["GarmentCode JSON"].append(len(tokenizer.encode(p.read_text())))
    print(f"## Tokens per garment ({len(texts)} shared garments)\n")
    print("| form | median | p90 | max | median vs canonical |")
    print("|---|---:|---:|---:|---:|")
    base = statistics.median(counts["GSL canonical"])
    for form, xs in counts.items():
        med, p90, top = quantiles(xs)
        print(f"| {form} | {med:,} | {p90:,} | {top:,} | {med / base:.2f}× |")

    order = sorted(range(len(texts)), key=lambda i: counts["GSL canonical"][i])
    median = order[len(order) // 2]
    text, name = texts[median], paths[median].name.removesuffix("_specification.json")
    ids = tokenizer.encode(text)
    print(f"\n## Grammar overhead per token (median garment {name}: {len(ids):,} tokens, {len(text):,} characters)\n")
    print("| layout | llguidance mask+consume µs | xgrammar mask+consume µs | StreamValidator.feed µs |")
    print("|---|---:|---:|---:|")
    for ws in ("canonical", "json"):
        grammar = export("lark", whitespace=ws)
        llg_us = min(engine_cost("llguidance", tokenizer, grammar, ids) for _ in range(2))
        xgr_us = min(engine_cost("xgrammar", tokenizer, grammar, ids) for _ in range(2))
        val_us = min(validator_cost(tokenizer, text, ids, ws) for _ in range(2))
        print(f"| {ws} | {llg_us:.1f} | {xgr_us:.1f} | {val_us:.1f} |")

    post_table(text)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
