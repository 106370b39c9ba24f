"""Constrained decoding of a GSL document, runnable without a model.

A mock language model (random logits) writes a garment under the exported grammar: llguidance's
LLMatcher masks every token the grammar forbids, and gslc.stream vetoes what the grammar cannot
see (ids, counts, stitch references, side vs t_z, ...): at such a diagnostic the generation rolls
back to the token that decided it and samples again. The result is a document the full reader
(gslc.parse) accepts. A random garment is not a sensible one (the geometry passes of `gslc lint`
will say so); swap MockLM for a real model's logits and keep the loop (docs/grammar.md).

    .venv/bin/python examples/constrained_decoding.py [SEED]
"""
from __future__ import annotations

import codecs
import sys
import time

import llguidance as llg
import numpy as np
from llguidance.numpy import allocate_token_bitmask, apply_token_bitmask_inplace, fill_next_token_bitmask

from gslc.grammar.export import export
from gslc.parse import parse
from gslc.stream import StreamValidator


class ByteTokenizer:
    """256 byte tokens and an end-of-sequence token: what llguidance needs to know of a vocabulary."""
    eos_token_id, bos_token_id = 256, None
    tokens = [bytes([i]) for i in range(256)] + [b"<eos>"]
    special_token_ids = [256]

    def __call__(self, s: bytes):
        return list(s)


class MockLM:
    """Random logits, tilted towards closing numbers, strings and lists so documents stay short."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)
        self.bias = np.zeros(257, np.float32)
        for ch, b in {'"': 4.0, "]": 3.0, "}": 3.0, ",": 3.0, ".": 3.0, "-": -2.0}.items():
            self.bias[ord(ch)] = b
        self.bias[128:256] = -5.0  # few non-ASCII bytes in names

    def logits(self, tokens: list[int]) -> np.ndarray:
        return self.rng.standard_normal(257).astype(np.float32) + self.bias


# The prompt fixes the garment family: the model continues after the meta object.
PROMPT = '{"meta":{"version":"1.0","scale":1.00,"w_ref":10.00,"samples":2,"panel_count":2,"stitch_count":1},'


def generate(seed: int = 0, max_tokens: int = 100_000):
    """Sample until end of sequence. Backtracking: a diagnostic bans the first byte of the token
    that decided it, at that position, and rolls back there; a position with every byte banned
    rolls back one more byte (and bans that one)."""
    grammar = llg.grammar_from("lark", export("lark", samples=2, max_panels=2, max_stitches=1, whitespace="none"))
    tokenizer = llg.LLTokenizer(llg.TokenizerWrapper(ByteTokenizer()))
    matcher = llg.LLMatcher(tokenizer, grammar)
    assert not matcher.is_error(), matcher.get_error()
    lm, mask = MockLM(seed), allocate_token_bitmask(1, tokenizer.vocab_size)
    data = bytearray(PROMPT.encode())  # the document so far (byte tokens: one byte per token)
    assert matcher.consume_tokens(list(data))
    banned: dict[int, set[int]] = {}
    rollbacks = steps = 0

    def back_to(n: int) -> StreamValidator:
        """Roll the matcher and the text back to n bytes; a fresh validator fed that text."""
        assert matcher.rollback(len(data) - n)
        del data[n:]
        for k in [k for k in banned if k > n]:
            del banned[k]
        v = StreamValidator()
        v.feed(data.decode())
        return v

    validator = back_to(len(data))
    decoder = codecs.getincrementaldecoder("utf-8")()
    while steps < max_tokens:
        steps += 1
        fill_next_token_bitmask(matcher, mask)
        logits = lm.logits(list(data))[None, :]
        apply_token_bitmask_inplace(logits, mask)
        logits[0, list(banned.get(len(data), ()))] = -np.inf
        if not np.isfinite(logits).any():  # a dead end: undo the byte before it too
            last = data[-1]
            validator, decoder = back_to(len(data) - 1), codecs.getincrementaldecoder("utf-8")()
            banned.setdefault(len(data), set()).add(last)
            rollbacks += 1
            continue
        p = np.exp(logits[0] - logits[0].max())
        token = int(lm.rng.choice(len(p), p=p / p.sum()))
        assert matcher.consume_token(token)
        if token == tokenizer.eos_token:
            break
        data.append(token)
        new = validator.feed(decoder.decode(bytes([token])))
        if new:
            at = len(validator.text[:new[0].span.start].encode())
            bad = data[at]
            validator, decoder = back_to(at), codecs.getincrementaldecoder("utf-8")()
            banned.setdefault(at, set()).add(bad)
            rollbacks += 1
    return validator.finish(), steps, rollbacks


def main(seed: int = 0) -> int:
    t = time.perf_counter()
    result, steps, rollbacks = generate(seed)
    dt = time.perf_counter() - t
    print(result.text)
    errors = [d for d in result.diagnostics if d.severity.value == "error"]
    print(f"{steps} tokens sampled, {rollbacks} rollbacks, {dt:.2f} s; gslc.parse: "
          f"{'ok' if result.ok else 'NOT ok'}, {len(errors)} error(s), "
          f"{len(result.diagnostics) - len(errors)} other diagnostic(s) "
          f"({', '.join(sorted({d.code for d in result.diagnostics})) or 'none'})", file=sys.stderr)
    return 0 if result.ok else 1


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:])))
