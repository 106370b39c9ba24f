"""Streaming validation cost: gslc.stream.StreamValidator fed the canonical texts of the shared
GarmentCode garments the way a language model emits them (one BPE token per chunk; the BPE is
byte-level, trained here with `tokenizers` on a quarter of the garments), one character per
chunk (worst case) and one chunk per document; beside llguidance's LLMatcher consuming the
same BPE tokens under `gslc grammar --format lark`. Prints a table: CPU µs (process time: the
machine is shared, wall time says little) per chunk and per grammar token (a Lark terminal of
gsl.lark, whitespace not counted)."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import llguidance as llg
from _data import gsl_texts, machine
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers

from gslc.grammar import canonical_parser
from gslc.grammar.export import export
from gslc.stream import StreamValidator

EOS = "<|endoftext|>"


def train_bpe(texts: list[str], vocab_size: int = 512) -> Tokenizer:
    tk = Tokenizer(models.BPE())
    tk.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tk.decoder = decoders.ByteLevel()
    tk.train_from_iterator(texts, trainers.BpeTrainer(vocab_size=vocab_size, special_tokens=[EOS], show_progress=False,
                                                      initial_alphabet=pre_tokenizers.ByteLevel.alphabet()))
    return tk


def stream(chunked: list[list[str]]) -> float:
    t = time.process_time()
    for chunks in chunked:
        v = StreamValidator()
        for c in chunks:
            v.feed(c)
        assert v.complete and not v.diagnostics
    return time.process_time() - t


def llguidance(ltok, grammar, ids: list[list[int]]) -> float:
    t = time.process_time()
    for doc in ids:
        m = llg.LLMatcher(ltok, grammar, log_level=0)
        for i in doc:
            m.consume_token(i)
        assert m.is_accepting()
    return time.process_time() - t


def main():
    docs = [t for _, t in gsl_texts()]
    mb = sum(len(t.encode()) for t in docs) / 1e6
    grammar_tokens = sum(len(canonical_parser().parse_interactive(t).exhaust_lexer()) for t in docs)
    tk = train_bpe(docs[::4])
    encodings = [tk.encode(t) for t in docs]
    bpe_chunks = [[t[a:b] for a, b in e.offsets] for t, e in zip(docs, encodings)]
    n_bpe = sum(map(len, bpe_chunks))
    per_char = docs[::4]
    char_tokens = sum(len(canonical_parser().parse_interactive(t).exhaust_lexer()) for t in per_char)
    with tempfile.TemporaryDirectory() as d:
        tk.save(str(Path(d) / "tokenizer.json"))
        ltok = llg.LLTokenizer(str(Path(d) / "tokenizer.json"))
    grammar = llg.grammar_from("lark", export("lark"))

    rows = [("StreamValidator, one BPE token per chunk", stream(bpe_chunks), n_bpe, grammar_tokens),
            ("StreamValidator, one chunk per document", stream([[t] for t in docs]), len(docs), grammar_tokens),
            ("StreamValidator, one character per chunk (1/4 of the docs)", stream([list(t) for t in per_char]),
             sum(map(len, per_char)), char_tokens),
            ("llguidance LLMatcher.consume_token, same BPE tokens",
             llguidance(ltok, grammar, [e.ids for e in encodings]), n_bpe, grammar_tokens)]
    print(f"{len(docs)} canonical GSL documents, {mb:.2f} MB, {grammar_tokens} grammar tokens, "
          f"{n_bpe} BPE tokens (vocabulary {tk.get_vocab_size()}, {sum(map(len, docs)) / n_bpe:.1f} chars each); "
          f"{machine()}, one core, CPU time")
    print(f"| {'':58} | {'total s':>7} | {'µs/chunk':>8} | {'µs/grammar token':>16} |")
    print(f"|{'-' * 60}|{'-' * 9}|{'-' * 10}|{'-' * 18}|")
    for name, seconds, n_chunks, n_tokens in rows:
        print(f"| {name:58} | {seconds:7.2f} | {seconds / n_chunks * 1e6:8.2f} | {seconds / n_tokens * 1e6:16.2f} |")


if __name__ == "__main__":
    main()
