"""The fast paths of the dataset builder's per-garment steps (issue 25) give what their plain
definitions give: compact_text's quote splitting = its character loop, count_tokens' string
methods = TOKEN_RE.findall, print_gsl's batched curve samples = geometry.samples per edge, its
number texts = round()'s, quantize's plain-float curve re-expression = geometry's NumPy one, and
TokenCounter's piece counts = len(tokenizer.encode(text).ids) (tokenizers trained here)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gslc import geometry
from gslc.codec.fidelity import TOKEN_RE, count_tokens
from gslc.dataset.tokens import GPT2_PATTERN, LLAMA3_PATTERN, QWEN2_PATTERN, TokenCounter, ascii_regex
from gslc.document import _curve_samples, _num, compact_by_characters, compact_text, print_gsl
from gslc.ir import Line
from gslc.quantize import _re_expressed
from gslc.testing import garments
from gslc.testing.hostile import hostile_documents

# characters that make or break the fast paths: quotes, backslashes, digits, dots, signs,
# punctuation, ASCII and Unicode whitespace, a non-ASCII digit, letters
TRICKY = st.text(st.sampled_from('"""\\0123456789..-{}[]:, \n\t\u00a0\u2003\x1c\u0663\u00e9ae'), max_size=80)


@given(st.one_of(TRICKY, hostile_documents(2)))
def test_compact_text_drops_exactly_the_whitespace_outside_strings(text):
    assert compact_text(text) == compact_by_characters(text)


@given(st.one_of(TRICKY, hostile_documents(2)))
def test_count_tokens_is_the_number_of_lexical_tokens(text):
    assert count_tokens(text) == len(TOKEN_RE.findall(text))


@settings(max_examples=25)
@given(garments(), st.sampled_from(("left side", 'a "quoted" label', "ünï 12.5 {x}", "tab\t", None)))
def test_printed_samples_are_geometry_samples_and_counts_hold_for_any_label(g, label):
    from dataclasses import replace

    if label is not None:  # labels with spaces, quotes, digits and punctuation inside strings
        g = replace(g, panels=tuple(replace(p, label=label) for p in g.panels))
    text = print_gsl(g)
    doc = json.loads(text)
    m = g.meta
    batched = iter(_curve_samples(g.panels, m))
    for p, pd in zip(g.panels, doc["panels"]):
        n = len(p.vertices)
        for i, (e, ed) in enumerate(zip(p.edges, pd["edges"])):
            if isinstance(e, Line):
                assert "samples" not in ed
                continue
            expected = geometry.samples(e, p.vertices[i], p.vertices[(i + 1) % n], m.samples) * m.scale
            assert next(batched).tobytes() == expected.tobytes()  # the same bits, not only the same text
            assert ed["samples"] == (np.round(expected, 2) + 0.0).tolist()
    assert compact_text(text) == compact_by_characters(text) == print_gsl(g, compact=True)
    assert count_tokens(text) == len(TOKEN_RE.findall(text))


# floats with few significant digits too (ties of the last decimal, k / 2^m), and any at all
DECIMAL_TIES = st.builds(lambda k, m: k / 2 ** m, st.integers(-10 ** 9, 10 ** 9), st.integers(0, 20))


@settings(max_examples=500)
@given(st.one_of(st.floats(), DECIMAL_TIES, st.floats(-1e-4, 1e-4)), st.sampled_from((2, 5)))
def test_number_texts_are_rounded_texts(x, decimals):
    assert _num(x, decimals) == f"{round(x, decimals) + 0.0:.{decimals}f}"
    assert _num(np.float64(x), decimals) == f"{round(np.float64(x), decimals) + 0.0:.{decimals}f}"


CM = st.one_of(st.floats(-300, 300), st.integers(-30000, 30000).map(lambda k: k / 100))


@settings(max_examples=500)
@given(st.lists(CM, min_size=6, max_size=6), st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
       st.tuples(st.floats(-0.005, 0.005), st.floats(-0.005, 0.005)))
def test_re_expressed_controls_are_geometrys(coords, rel, shift):
    """quantize's plain-float re-expression of a control over moved end points gives what
    geometry.to_absolute and to_relative (NumPy, BLAS dot products) give, to the bit (a zero's
    sign aside: q_param makes it 0.0)."""
    p0, p1 = np.array(coords[:2]), np.array(coords[2:4])
    q0, q1 = p0 + shift, np.array(coords[4:]) if coords[4] > 250 else p1 - shift  # (moved a little, or far)
    expected = geometry.to_relative(geometry.to_absolute(rel, p0, p1), q0, q1)
    assert _re_expressed(rel, p0.tolist(), p1.tolist(), q0.tolist(), q1.tolist()) == expected
    assert _re_expressed(rel, p0, p1, q0, q1) == expected  # (NumPy rows, as passes give them)


EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.gsl.json"))


def _tokenizer(path: Path, pre: str, normalizer: str | None = "NFC", post: str | None = None,
               added: tuple[str, ...] = (), truncate: int | None = None, unknown: str = "") -> Path:
    """A BPE tokenizer trained on the examples' GSL: `pre` a Split regex before byte-level
    (or "gpt2": ByteLevel's own regex, "single-word": byte-level alone, "whitespace"); the
    `unknown` characters left out of its vocabulary (BPE drops them: no token)."""
    from tokenizers import Regex, Tokenizer, decoders, models, normalizers, pre_tokenizers, processors, trainers

    tk = Tokenizer(models.BPE())
    if normalizer == "NFC":
        tk.normalizer = normalizers.NFC()
    elif normalizer == "lowercase":
        tk.normalizer = normalizers.Lowercase()
    byte_level = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tk.pre_tokenizer = {"gpt2": pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True),
                        "single-word": byte_level, "whitespace": pre_tokenizers.Whitespace()}.get(pre) or \
        pre_tokenizers.Sequence([pre_tokenizers.Split(Regex(pre), behavior="isolated"), byte_level])
    tk.decoder = decoders.ByteLevel()
    tk.train_from_iterator([f.read_text().translate(dict.fromkeys(map(ord, unknown))) for f in EXAMPLES],
                           trainers.BpeTrainer(
        vocab_size=1000, show_progress=False,
        initial_alphabet=[c for c in pre_tokenizers.ByteLevel.alphabet() if c not in unknown],
        special_tokens=["<s>", "</s>"]))
    if post == "template":
        tk.post_processor = processors.TemplateProcessing(single="<s> $A </s>", special_tokens=[("<s>", 0), ("</s>", 1)])
    elif post == "byte-level":
        tk.post_processor = processors.ByteLevel(trim_offsets=False)
    tk.add_tokens(list(added))
    if truncate is not None:
        tk.enable_truncation(truncate)
    tk.save(str(path))
    return path


# the tokenizers a fast count is for (Qwen2/3's, GPT-2's, Llama 3's splits, and one no model uses
# whose digits bound pieces too, but which is not a known pattern; special tokens added by a
# template; added tokens that occur in GSL) and some it is not for
FAST = {"qwen2": dict(pre=QWEN2_PATTERN, post="byte-level"), "gpt2": dict(pre="gpt2", normalizer=None, added=('"name"',)),
        "llama3": dict(pre=LLAMA3_PATTERN, post="template", added=("<|im_start|>",)),
        "digit-runs": dict(pre=QWEN2_PATTERN.replace(r"|\p{N}|", r"|\p{N}+|")),
        "qwen2-no-7": dict(pre=QWEN2_PATTERN, unknown="7")}  # (digits whose counts differ: 1 and 0)
# those counted by digit runs (tokens._DIGITS_A_PIECE), and the most digits a piece has
BY_DIGITS = {"qwen2": 1, "llama3": 3, "qwen2-no-7": 1}
SLOW = {"single-word": dict(pre="single-word"), "lowercase": dict(pre=QWEN2_PATTERN, normalizer="lowercase"),
        "whitespace": dict(pre="whitespace"), "lookbehind": dict(pre=r"(?<=\d+)\.|[^.]+|\."),
        "truncated": dict(pre=QWEN2_PATTERN, truncate=50)}


@pytest.fixture(scope="module")
def counters(tmp_path_factory):
    from tokenizers import Tokenizer

    folder = tmp_path_factory.mktemp("tokenizers")
    out = {}
    for name, kw in {**FAST, **SLOW}.items():
        path = _tokenizer(folder / f"{name}.json", **kw)
        out[name] = TokenCounter(str(path)), Tokenizer.from_file(str(path))
    return out


def test_token_counter_is_fast_for_regex_byte_level_tokenizers_only(counters):
    assert {name: c.fast for name, (c, _) in counters.items()} == {**dict.fromkeys(FAST, True), **dict.fromkeys(SLOW, False)}
    for name, (c, tk) in counters.items():  # the examples: their canonical and compact layouts
        for f in EXAMPLES:
            for text in (f.read_text(), compact_text(f.read_text())):
                assert c.count(text) == len(tk.encode(text).ids), name
                # counted without encode where the tokenizer allows (gpt2's added token is in the text)
                assert (c.fast and c._fast_count(text) is not None) == (name in ("qwen2", "llama3", "digit-runs", "qwen2-no-7")), name


@settings(max_examples=60)
@given(st.one_of(TRICKY, hostile_documents(2), st.text(max_size=60),
                 st.lists(st.sampled_from(["'s", "'S", "  ", "\n", " \n", "_x", "<|im_start|>", '"name"', "ab", "9", "é"]),
                          max_size=30).map("".join)))
def test_token_counter_counts_what_encode_counts(counters, text):
    for name, (c, tk) in counters.items():
        assert c.count(text) == len(tk.encode(text).ids), (name, text)


# texts of the accepted alphabet that stress the digit runs: runs of 1-7 digits, spaces and
# newlines (indentation) before and after them, a text ending in spaces, starting with a digit,
# all digits, none
DIGIT_TEXTS = st.lists(st.sampled_from(["0", "7", "12", "345", "6789", "1234567", " ", "  ", "   ", "\n", " \n",
                                        "\n      ", ".", "-", ", ", "], [", "'s", "ab", "_x", '"', "\n}"]),
                       max_size=40).map("".join)
DIGIT_EXAMPLES = ["", "7", "1234567", "0000000000", "   ", "\n      0", "\n      ", "a 1  ", "12 \n 3", "9\n\n  ",
                  " 12.50, -3.0\n  ", "[[0.00, 1.5]]", "ab'12's  \n\n7"]


def test_token_counter_counts_by_digit_runs_for_qwen2_and_llama3_only(counters):
    assert {name: c._digits_a_piece for name, (c, _) in counters.items() if c._digits_a_piece} == BY_DIGITS
    # lone digits count alike (one token) but where the vocabulary has no "7" (none: BPE drops it)
    assert {name: c._digit_excess for name, (c, _) in counters.items() if name in BY_DIGITS} == \
        {"qwen2": (), "llama3": (), "qwen2-no-7": (("7", -1),)}
    # why GPT-2's split is not one: its pieces take the space before a number (and the digit-runs
    # one, whose runs do bound pieces, is no pattern a proof was written for)
    assert ascii_regex(GPT2_PATTERN).findall("a 12\n 3") == ["a", " 12", "\n", " 3"]
    for name in BY_DIGITS:
        c, tk = counters[name]
        for text in DIGIT_EXAMPLES:
            assert c._fast_count(text) == len(tk.encode(text).ids), (name, text)


@settings(max_examples=200)
@given(DIGIT_TEXTS)
def test_token_counts_by_digit_runs_are_encodes(counters, text):
    for name in (*BY_DIGITS, "digit-runs"):
        c, tk = counters[name]
        assert c._fast_count(text) == len(tk.encode(text).ids), (name, text)


@settings(max_examples=20)
@given(garments(), st.sampled_from(("left side", "Can't 12", "<|im_start|>", "ünï", None)))
def test_token_counter_counts_printed_garments(counters, g, label):
    from dataclasses import replace

    if label is not None:
        g = replace(g, panels=tuple(replace(p, label=label) for p in g.panels))
    text = print_gsl(g)
    for name, (c, tk) in counters.items():
        for t in (text, compact_text(text)):
            assert c.count(t) == len(tk.encode(t).ids), name


def test_token_counter_refuses_bpe_dropout(tmp_path):
    from tokenizers import Tokenizer, models, pre_tokenizers

    for dropout in (None, 0.1):  # (with dropout, encode's counts vary from call to call)
        tk = Tokenizer(models.BPE(dropout=dropout))
        tk.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
        tk.save(str(tmp_path / "tokenizer.json"))
        assert TokenCounter(str(tmp_path / "tokenizer.json")).fast == (dropout is None)


def test_ascii_regex_keeps_the_known_constructs_and_refuses_the_rest():
    assert ascii_regex(QWEN2_PATTERN).pattern == (r"(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\nA-Za-z0-9]?[A-Za-z]+|[0-9]"
                                                 r"| ?[^\sA-Za-z0-9]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+")
    assert ascii_regex(GPT2_PATTERN) is not None and ascii_regex(LLAMA3_PATTERN) is not None
    for pattern in (r"\p{Lu}+", r"^\s+", r"\s+$", r"(a)|b", r"[[:alpha:]]+", r"\h+", r"[a-z&&[^aeiou]]", r"(?<name>a)",
                    r"\u00e9", "\\", r"\p{N}{1,3}+"):
        assert ascii_regex(pattern) is None, pattern

