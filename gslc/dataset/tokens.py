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
dataset's pieces repeat: a few hundred distinct ones). Under Qwen2's and Llama 3's splits a text
is cut at its digits instead (str methods; see _DIGITS_A_PIECE), and the regex splits each
distinct stretch between two digits once. Anything else — another normalizer, pre-tokenizer or
model, truncation or padding, a text holding an added token, other characters, a regex construct
not known to mean the same in both engines — is counted by encode itself.
"""
from __future__ import annotations

import json
import re
from functools import lru_cache

# tokenizers' ByteLevel(use_regex=True) pattern (GPT-2's)
GPT2_PATTERN = r"'s|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S)|\s+"
# Qwen2's split (transformers' Qwen2Converter; Qwen2.5 and Qwen3 keep it): the benchmark's and tests'
QWEN2_PATTERN = r"""(?i:'s|'t|'re|'ve|'m|'ll|'d)|[^\r\n\p{L}\p{N}]?\p{L}+|\p{N}| ?[^\s\p{L}\p{N}]+[\r\n]*|\s*[\r\n]+|\s+(?!\S)|\s+"""
# Llama 3's (tiktoken's cl100k_base): Qwen2's with digits in threes
LLAMA3_PATTERN = QWEN2_PATTERN.replace(r"|\p{N}|", r"|\p{N}{1,3}|")
# The splits whose pieces can be found from a text's digits, and the most digits a piece has. On
# the accepted alphabet, in these two patterns: \p{N} (\p{N}{1,3}) is the only alternative that
# can match at a digit (every other begins with a quote, a letter, [^\r\n\p{L}\p{N}],
# [^\s\p{L}\p{N}] or \s); no other can go on into a digit (all its classes exclude [0-9]); and
# \p{N}{1,3} cannot go on past its run. So a digit run starts and ends pieces, and the scan after it
# starts afresh: nothing looks behind, and the one lookahead, \s+(?!\S), sees only the character
# after, which any digit is alike to (\S). The pieces of a stretch between two digits are then those
# of the stretch + "0" but the last ("0"), the last stretch's are its own, and a digit run's are its
# own (for Qwen2 one a digit). GPT-2's ` ?\p{N}+` puts the space before a number in its piece: not
# such a split. A pattern goes here only with its own such argument, by its exact string.
_DIGITS_A_PIECE = {QWEN2_PATTERN: 1, LLAMA3_PATTERN: 3}
_DIGITS = "0123456789"
# the characters a fast count accepts, printable ASCII and newlines: on them \s is [ \n] and . is
# [^\n] in both regex engines
_ACCEPTED = "".join(map(chr, range(0x20, 0x7f))) + "\n"
_ACCEPTED_BYTES = _ACCEPTED.encode("ascii")
_DIGIT_RUN = re.compile("[0-9]+")
_DIGITS_TO_0 = str.maketrans(_DIGITS, "0" * 10)
_IDENTITY_ON_ASCII = {"NFC", "NFD", "NFKC", "NFKD"}
_ESCAPE_CLASSES = {"p{L}": ("A-Za-z", "[A-Za-z]"), "p{N}": ("0-9", "[0-9]")}
_KEPT_ESCAPES = set("sSdDwWrnt")
_KEPT_GROUPS = ("(?:", "(?i:", "(?=", "(?!", "(?<=", "(?<!")
_MAX_CACHED_PIECES = 1 << 16
# checked once per tokenizer against encode (a post-processor adding tokens another way than
# num_special_tokens_to_add says would show here): letters, digits, a contraction, punctuation
# runs, spaces before a word, a digit and at a line's end, a blank line; the second where the
# tokenizer has an added token in the first
_PROBES = ('{\n  "meta": {"name": "Left_front\'s 2", "x": [12.50, -3.0,\n    7]},\n\n  "PANELS": [] \n}\n',
           "Ab 12.5\n  7  ")


class TokenCounter:
    """Counts tokens as `len(tokenizer.encode(text).ids)` (special tokens added, as encode does)."""

    def __init__(self, path: str):
        from tokenizers import Tokenizer

        self.tokenizer = Tokenizer.from_file(path)
        # encode_batch_fast (tokenizers >= 0.20) skips the offsets: a third less time than encode.
        # One text a call: a batch of two goes to Rayon's threads, whose waiting cost 20-40 % more
        # CPU than the encoding (the process pool is the parallelism; see batch._worker_init)
        self._encode = getattr(self.tokenizer, "encode_batch_fast", self.tokenizer.encode_batch)
        pattern = _split_pattern(_configuration(self.tokenizer))
        self._pieces = None if pattern is None else ascii_regex(pattern)
        self._digits_a_piece = _DIGITS_A_PIECE.get(pattern)
        self._special = self.tokenizer.num_special_tokens_to_add(False)
        # encode splits a text at its added tokens first (Qwen's <|im_start|>, ...): such a text is encode's
        self._added = tuple(t.content for t in self.tokenizer.get_added_tokens_decoder().values())
        if self._pieces is not None:
            from tokenizers import pre_tokenizers

            byte_level = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
            (mapped, _), = byte_level.pre_tokenize_str(_ACCEPTED)
            bpe, to_bytes = self.tokenizer.model, str.maketrans(_ACCEPTED, mapped)
            self._piece_counts = _Memo(lambda piece: len(bpe.tokenize(piece.translate(to_bytes))))
            self._stretch_counts = _Memo(self._before_digit)  # (a stretch: the text between two digits)
            self._run_counts = _Memo(self._pieces_count)  # (a digit run)
            # a lone digit's count, and those digits' that count otherwise (none for a vocabulary
            # holding every byte): a text's digits are then counted by its stretches alone
            self._digit_count = self._piece_counts["0"]
            self._digit_excess = tuple((d, n - self._digit_count) for d in _DIGITS
                                       if (n := self._piece_counts[d]) != self._digit_count)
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
        # only _ACCEPTED: isascii is O(1) on CPython's ASCII strings, and deleting the accepted
        # bytes from its bytes is a C loop ~7x faster than replace("\n", "").isprintable()
        if not (text.isascii() and not text.encode("ascii").translate(None, _ACCEPTED_BYTES)):
            return None
        if any(map(text.__contains__, self._added)):
            return None
        for memo in (self._piece_counts, self._stretch_counts, self._run_counts):
            if len(memo) > _MAX_CACHED_PIECES:
                memo.clear()
        n = self._pieces_count(text) if self._digits_a_piece is None else self._count_by_digits(text)
        return None if n is None else self._special + n

    def _pieces_count(self, text: str) -> int | None:
        """The tokens of the split's pieces of `text`, or None where encode is to count it."""
        pieces = self._pieces.findall(text)
        # characters between the pieces (a pattern that does not cover the text; encode's
        # "isolated" split keeps them as pieces of their own) or an empty piece: encode counts it
        if len("".join(pieces)) != len(text) or "" in pieces:
            return None
        return sum(map(self._piece_counts.__getitem__, pieces))

    def _count_by_digits(self, text: str) -> int | None:
        """_pieces_count(text) where digits bound pieces (_DIGITS_A_PIECE), from the text split at
        every digit by C-speed str methods: each distinct stretch between two digits is split
        once, and a digit run's pieces are its own."""
        stretches = text.translate(_DIGITS_TO_0).split("0")
        if self._digits_a_piece == 1:  # one digit a piece: as many as the stretches less one
            digits = (len(stretches) - 1) * self._digit_count + sum(text.count(d) * n for d, n in self._digit_excess)
        else:
            digits = _total(_DIGIT_RUN.findall(text), self._run_counts)
        last = self._pieces_count(stretches.pop())  # the stretch the text's end follows
        counts = (digits, last, _total(stretches, self._stretch_counts))
        return None if None in counts else sum(counts)

    def _before_digit(self, stretch: str) -> int | None:
        """The tokens of `stretch`'s pieces where a digit follows it: those of stretch + "0" but "0"."""
        n = self._pieces_count(stretch + "0")
        return None if n is None else n - self._digit_count


def _total(keys: list[str], memo: dict) -> int | None:
    """The sum of memo[key] over the keys, or None where one is None: summed as they come, which
    is faster than counting the keys first (a Counter) and summing over the distinct ones."""
    try:
        return sum(map(memo.__getitem__, keys))
    except TypeError:  # (a None among the counts)
        return None


class _Memo(dict):
    """key → count(key), asked once."""

    def __init__(self, count):
        super().__init__()
        self._count = count

    def __missing__(self, key: str):
        n = self[key] = self._count(key)
        return n


def _configuration(tk) -> dict:
    """The parts of a tokenizer's tokenizer.json a fast count depends on, in its keys — not the
    vocabulary and merges (tens of MB of JSON for a real model's)."""
    def state(part):
        return None if part is None else json.loads(part.__getstate__())

    return dict(truncation=tk.truncation, padding=tk.padding, normalizer=state(tk.normalizer),
                pre_tokenizer=state(tk.pre_tokenizer),
                model=dict(type=type(tk.model).__name__, dropout=getattr(tk.model, "dropout", None)))


def _split_pattern(config: dict) -> str | None:
    """The pre-tokenizer's split regex (Oniguruma's), or None where this tokenizer is not one a
    fast count is exact for."""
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
        return GPT2_PATTERN
    if pre.get("type") == "Sequence" and len(pre.get("pretokenizers", [])) == 2:
        split, byte_level = pre["pretokenizers"]
        if not (split.get("type") == "Split" and split.get("behavior") == "Isolated" and not split.get("invert")
                and isinstance(split.get("pattern"), dict) and isinstance(split["pattern"].get("Regex"), str)
                and byte_level.get("type") == "ByteLevel" and byte_level.get("use_regex") is False
                and byte_level.get("add_prefix_space") is False):
            return None
        return split["pattern"]["Regex"]
    return None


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
