"""A dataset row's token counts: len(tokenizer.encode(text).ids) of a Hugging Face tokenizer.json,
for the canonical and the compact layout of every garment.

The tokenizers library (0.23) takes 5-7 ms to encode one 11 KB GSL document under a Qwen-style
tokenizer (NFC, a regex split into ~6,000 pieces — every digit its own —, byte-level BPE of each),
a third of it the NFC normalizer's alignment bookkeeping and most of the rest per-piece work, not
merges (the same text as one BPE word takes ~2.7 ms); and a row counts two texts. For
the tokenizers most VLMs use (a regex `Split` or GPT-2's byte-level regex, then byte-level BPE) a
text of printable ASCII and newlines — any document gslc prints, unless a name needs more — is
counted here instead, exactly: NFC/NFD/NFKC/NFKD leave ASCII unchanged; the split regex, whose
\\p{L} and \\p{N} mean [A-Za-z] and [0-9] on that alphabet, is run by Python's `re`; each distinct
piece's byte-level form is tokenized once by the tokenizer's own BPE model and its count kept (a
dataset's pieces repeat: a few hundred distinct ones). Anything else — another normalizer,
pre-tokenizer or model, truncation or padding, a text holding an added token, other characters,
a regex construct not known to mean the same in both engines — is counted by encode itself.
"""
from __future__ import annotations

import json
import re
from functools import lru_cache

# tokenizers' ByteLevel(use_regex=True) pattern (GPT-2's)
GPT2_PATTERN = r"'s|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S)|\s+"
# Qwen2's split (transformers' Qwen2Converter; Qwen2.5 and Qwen3 keep it): the benchmark's and tests'
QWEN2_PATTERN = r"""(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+"""
_IDENTITY_ON_ASCII = {"NFC", "NFD", "NFKC", "NFKD"}
_ESCAPE_CLASSES = {"p{L}": ("A-Za-z", "[A-Za-z]"), "p{N}": ("0-9", "[0-9]")}
_KEPT_ESCAPES = set("sSdDwWrnt")
_KEPT_GROUPS = ("(?:", "(?i:", "(?=", "(?!", "(?<=", "(?<!")
_MAX_CACHED_PIECES = 1 << 16
# checked once per tokenizer against encode (a post-processor adding tokens another way than
# num_special_tokens_to_add says would show here): letters, digits, a contraction, punctuation
# runs, spaces before a word and at a line's end, a blank line; the second where the tokenizer
# has an added token in the first
_PROBES = ('{\n  "meta": {"name": "Left_front\'s 2", "x": [12.50, -3.0]},\n\n  "PANELS": [] \n}\n',
           "Ab 12.5\n")


class TokenCounter:
    """Counts tokens as `len(tokenizer.encode(text).ids)` (special tokens added, as encode does)."""

    def __init__(self, path: str):
        from tokenizers import Tokenizer

        self.tokenizer = Tokenizer.from_file(path)
        # encode_batch_fast (tokenizers >= 0.20) skips the offsets: a third less time than encode.
        # One text a call: a batch of two goes to Rayon's threads, whose waiting cost 20-40 % more
        # CPU than the encoding (the process pool is the parallelism; see batch._worker_init)
        self._encode = getattr(self.tokenizer, "encode_batch_fast", self.tokenizer.encode_batch)
        self._pieces = _pieces_regex(_configuration(self.tokenizer))
        self._special = self.tokenizer.num_special_tokens_to_add(False)
        # encode splits a text at its added tokens first (Qwen's <|im_start|>, ...): such a text is encode's
        self._added = tuple(t.content for t in self.tokenizer.get_added_tokens_decoder().values())
        if self._pieces is not None:
            from tokenizers import pre_tokenizers

            ascii_chars = "".join(map(chr, range(0x20, 0x7f))) + "\n"
            byte_level = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
            (mapped, _), = byte_level.pre_tokenize_str(ascii_chars)
            self._piece_counts = _PieceCounts(self.tokenizer.model, str.maketrans(ascii_chars, mapped))
            probes = [(n, p) for p in _PROBES if (n := self._fast_count(p)) is not None]
            if not probes or any(n != len(self._encode([p])[0]) for n, p in probes):
                self._pieces = None

    @property
    def fast(self) -> bool:
        """Whether texts of the accepted alphabet are counted without encode."""
        return self._pieces is not None

    def count(self, text: str) -> int:
        n = self._fast_count(text) if self._pieces is not None else None
        return len(self._encode([text])[0]) if n is None else n

    def _fast_count(self, text: str) -> int | None:
        # the characters a fast count accepts, printable ASCII and newlines: on them \s is [ \n]
        # and . is [^\n] in both regex engines (isascii is O(1) on CPython's ASCII strings)
        if not (text.isascii() and text.replace("\n", "").isprintable()):
            return None
        if any(map(text.__contains__, self._added)):
            return None
        pieces = self._pieces.findall(text)
        # characters between the pieces (a pattern that does not cover the text; encode's
        # "isolated" split keeps them as pieces of their own) or an empty piece: encode counts it
        if len("".join(pieces)) != len(text) or "" in pieces:
            return None
        if len(self._piece_counts) > _MAX_CACHED_PIECES:
            self._piece_counts.clear()
        return self._special + sum(map(self._piece_counts.__getitem__, pieces))


class _PieceCounts(dict):
    """piece → the number of tokens the BPE model makes of its byte-level form, asked once."""

    def __init__(self, bpe, byte_level: dict):
        super().__init__()
        self._bpe, self._byte_level = bpe, byte_level

    def __missing__(self, piece: str) -> int:
        n = self[piece] = len(self._bpe.tokenize(piece.translate(self._byte_level)))
        return n


def _configuration(tk) -> dict:
    """The parts of a tokenizer's tokenizer.json a fast count depends on, in its keys — not the
    vocabulary and merges (tens of MB of JSON for a real model's)."""
    def state(part):
        return None if part is None else json.loads(part.__getstate__())

    return dict(truncation=tk.truncation, padding=tk.padding, normalizer=state(tk.normalizer),
                pre_tokenizer=state(tk.pre_tokenizer),
                model=dict(type=type(tk.model).__name__, dropout=getattr(tk.model, "dropout", None)))


def _pieces_regex(config: dict) -> re.Pattern | None:
    """The pre-tokenizer's split as a Python regex for the accepted alphabet, or None where this
    tokenizer is not one a fast count is exact for."""
    if config.get("truncation") is not None or config.get("padding") is not None:
        return None
    model = config.get("model") or {}
    if model.get("type") != "BPE" or model.get("dropout") is not None:  # (dropout: a count varies call to call)
        return None
    normalizer = config.get("normalizer")
    steps = [] if normalizer is None else normalizer.get("normalizers", [normalizer]) \
        if normalizer.get("type") == "Sequence" else [normalizer]
    if any(not isinstance(s, dict) or s.get("type") not in _IDENTITY_ON_ASCII for s in steps):
        return None
    pre = config.get("pre_tokenizer") or {}
    if pre.get("type") == "ByteLevel" and pre.get("use_regex", True) and not pre.get("add_prefix_space", True):
        pattern = GPT2_PATTERN
    elif pre.get("type") == "Sequence" and len(pre.get("pretokenizers", [])) == 2:
        split, byte_level = pre["pretokenizers"]
        if not (split.get("type") == "Split" and split.get("behavior") == "Isolated" and not split.get("invert")
                and isinstance(split.get("pattern"), dict) and isinstance(split["pattern"].get("Regex"), str)
                and byte_level.get("type") == "ByteLevel" and byte_level.get("use_regex") is False
                and byte_level.get("add_prefix_space") is False):
            return None
        pattern = split["pattern"]["Regex"]
    else:
        return None
    return ascii_regex(pattern)


@lru_cache(maxsize=16)
def ascii_regex(pattern: str) -> re.Pattern | None:
    """An Oniguruma pattern (the tokenizers library's) as a Python regex matching the same on
    printable ASCII and newlines, or None where it uses a construct not known to: \\p{L} and
    \\p{N} become [A-Za-z] and [0-9], \\s \\S \\d \\D \\w \\W \\r \\n \\t and escaped punctuation
    are kept, as are non-capturing, case-insensitive and lookaround groups; anchors, other
    escapes and groups, nested and POSIX classes, an interval's `+` and capturing groups (findall
    would return their text) are refused."""
    out, i, depth = [], 0, 0  # depth: inside a character class
    while i < len(pattern):
        c = pattern[i]
        if c == "\\":
            nxt = pattern[i + 1:i + 2]
            name = pattern[i + 1:i + 5]
            if name in _ESCAPE_CLASSES:
                out.append(_ESCAPE_CLASSES[name][0 if depth else 1])
                i += 5
                continue
            if not nxt or (nxt.isalnum() and nxt not in _KEPT_ESCAPES) or not nxt.isascii():
                return None
            out.append(c + nxt)
            i += 2
            continue
        if depth:
            if c == "[" or pattern.startswith("&&", i):
                return None  # a nested class, a POSIX bracket, an intersection
            if c == "]":
                depth = 0
            out.append(c)
            i += 1
            continue
        if c == "[":
            depth = 1
            out.append(c)
            i += 1
            if pattern[i:i + 1] == "^":
                out.append("^")
                i += 1
            if pattern[i:i + 1] == "]":  # a literal ] first in the class
                out.append("\\]")
                i += 1
            continue
        if c == "(":
            group = next((g for g in _KEPT_GROUPS if pattern.startswith(g, i)), None)
            if group is None:
                return None
            out.append(group)
            i += len(group)
            continue
        if c in "^$" or pattern.startswith("}+", i):  # (a{1,3}+: possessive in Python, (a{1,3})+ in Oniguruma)
            return None
        out.append(c)
        i += 1
    try:
        compiled = re.compile("".join(out))
    except re.error:
        return None
    return compiled if compiled.groups == 0 else None
