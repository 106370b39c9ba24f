"""Images → GSL with a Hugging Face vision-language model, grammar-constrained (`gslc predict`).

The paper's product: a Qwen-VL model fine-tuned on image–GSL pairs, prompted with a front and a
back view and the one instruction `PROMPT` (after the images, in the processor's chat template),
writes a GSL document. `Predictor` loads a `save_pretrained` folder with `AutoProcessor` and
`AutoModelForImageTextToText` and generates with `model.generate`:

- constrained (default): a maintained engine — llguidance (`LLMatcher`) or xgrammar
  (`GrammarMatcher`) — masks the logits at every step with gslc's own exported grammar
  (`gslc.grammar.export`, the canonical layout by default, so no token is spent choosing
  whitespace), and every token also goes through `gslc.stream.StreamValidator` of the same
  layout: `Prediction.disagreements` lists any token the two judge differently (none, by
  construction; the tests check it);
- unconstrained: the same pipeline reports whether the raw output was valid (the paper's strict
  rate) and whether repair made it valid (repaired rate).

Afterwards: a document the token budget cut off is closed by `gslc.repair.complete_prefix`
(GSL955, GSL612), then linted, repaired (`repair_parsed`), decoded to a GarmentCode
specification and drawn (`gslc.render.pattern`); with a `Simulation`, the garment is lowered and
draped (`gslc.sim`, `drape_prediction`). Nothing here downloads: the model folder is local.
Import cost: torch and transformers are imported when a Predictor is made.
"""
from __future__ import annotations

import codecs
import importlib
import json
import os
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .diagnostics import Diagnostic, DiagnosticError, Severity, make
from .grammar.export import WHITESPACE, export
from .ir import Garment
from .lint import lint_text
from .repair import complete_prefix, repair_parsed
from .stream import StreamValidator

PROMPT = "Generate the garment specification JSON according to the input images."
# what the outputs need that nothing before them imports: matplotlib with its font list is 0.8 s
# of CPU, which the first garment of a process would pay after generation (warm_up)
OUTPUT_MODULES = ("gslc.codec.garmentcode", "gslc.render.pattern", "matplotlib.figure",
                  "matplotlib.backends.backend_agg", "matplotlib.textpath")
ENGINES = ("llguidance", "xgrammar")
DEFAULT_MAX_NEW_TOKENS = 16384  # the shared garments: p90 9,800 tokens canonical with Qwen's BPE
MODEL_EXTRA = "pip install 'gslc[model]'"


def _require(module: str, why: str):
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise DiagnosticError([make("GSL954", f"{why} needs the Python package {module.split('.')[0]!r} ({e})", (),
                                    help=f"install the model extra: {MODEL_EXTRA}")]) from None


def load_image(source, what: str = "image"):
    """An RGB PIL image from a path or a PIL image; GSL951 when it cannot be read."""
    from PIL import Image, UnidentifiedImageError

    if isinstance(source, Image.Image):
        return source.convert("RGB")
    try:
        with Image.open(source) as im:
            im.load()
            return im.convert("RGB")
    except (OSError, UnidentifiedImageError, ValueError) as e:
        raise DiagnosticError([make("GSL951", f"{what} {str(source)!r} cannot be read: {e}", (),
                                    help="give a PNG or JPEG file of the garment")]) from None


def messages(n_images: int, text: str | None = None) -> list[dict]:
    """The paper's single-turn conversation (TRL's conversational format): the images, then the
    instruction; with `text`, the assistant's answer too (a training row)."""
    user = [{"type": "image"} for _ in range(n_images)] + [{"type": "text", "text": PROMPT}]
    out = [{"role": "user", "content": user}]
    if text is not None:
        out.append({"role": "assistant", "content": [{"type": "text", "text": text}]})
    return out


# ------------------------------------------------------------------------------ engines

class _LLGuidance:
    """llguidance: `LLMatcher` over the model's tokenizer, bitmasks from llguidance.torch."""

    def __init__(self, tokenizer, vocab_size: int, grammar: str):
        llg = _require("llguidance", "constrained decoding with llguidance")
        self._hf, self._torch = importlib.import_module("llguidance.hf"), importlib.import_module("llguidance.torch")
        self._llg = llg
        self.tok = self._hf.from_tokenizer(tokenizer, n_vocab=vocab_size)
        self.grammar = llg.grammar_from("lark", grammar)
        self.vocab_size = vocab_size

    def matcher(self) -> "_LLGMatcher":
        return _LLGMatcher(self)

    def token_bytes(self, t: int) -> bytes:
        return self.tok.decode_bytes([t])


class _LLGMatcher:
    def __init__(self, eng: _LLGuidance):
        self.eng, self.m = eng, eng._llg.LLMatcher(eng.tok, eng.grammar, log_level=0)
        self.mask = eng._torch.allocate_token_bitmask(1, eng.vocab_size)

    def consume(self, t: int) -> bool:
        return self.m.consume_token(t)

    def apply(self, scores) -> None:
        self.eng._torch.fill_next_token_bitmask(self.m, self.mask, 0)
        self.eng._torch.apply_token_bitmask_inplace(scores, self.mask.to(scores.device))


class _XGrammar:
    """xgrammar: `GrammarCompiler` over the tokenizer, one `GrammarMatcher` per generation."""

    def __init__(self, tokenizer, vocab_size: int, grammar: str):
        xgr = _require("xgrammar", "constrained decoding with xgrammar")
        self.xgr = xgr
        self.info = xgr.TokenizerInfo.from_huggingface(tokenizer, vocab_size=vocab_size,
                                                       stop_token_ids=[tokenizer.eos_token_id])
        self.compiled = xgr.GrammarCompiler(self.info).compile_grammar(xgr.Grammar.from_lark(grammar))
        self.vocab_size = vocab_size
        self._bytes = self.info.decoded_vocab  # a property that builds the whole list: read it once

    def matcher(self) -> "_XGRMatcher":
        return _XGRMatcher(self)

    def token_bytes(self, t: int) -> bytes:
        return self._bytes[t]


class _XGRMatcher:
    def __init__(self, eng: _XGrammar):
        self.eng, self.m = eng, eng.xgr.GrammarMatcher(eng.compiled)
        self.mask = eng.xgr.allocate_token_bitmask(1, eng.vocab_size)

    def consume(self, t: int) -> bool:
        return self.m.accept_token(t)

    def apply(self, scores) -> None:
        self.m.fill_next_token_bitmask(self.mask)
        self.eng.xgr.apply_token_bitmask_inplace(scores, self.mask.to(scores.device))


def _engine(name: str, tokenizer, vocab_size: int, grammar: str):
    """The engine by name; `auto`: llguidance, else xgrammar (GSL954 when neither is installed)."""
    if name == "auto":
        for cls in (_LLGuidance, _XGrammar):
            try:
                return cls(tokenizer, vocab_size, grammar)
            except DiagnosticError as e:
                if e.diagnostics[0].code != "GSL954":
                    raise
        raise DiagnosticError([make("GSL954", "constrained decoding needs a grammar engine: neither llguidance "
                                              "nor xgrammar is installed", (),
                                    help=f"install the model extra ({MODEL_EXTRA}), or pass --no-constrained")])
    if name not in ENGINES:
        raise ValueError(f"engine must be auto or one of {', '.join(ENGINES)}")
    return (_LLGuidance if name == "llguidance" else _XGrammar)(tokenizer, vocab_size, grammar)


class _Constraint:
    """A transformers logits processor: the engine masks each step's logits; the token sampled
    at the step before is given to the engine and, as text, to the stream validator."""

    def __init__(self, matcher, prompt_len: int, on_token):
        self.matcher, self.prompt_len, self.on_token = matcher, prompt_len, on_token

    def __call__(self, input_ids, scores):
        if input_ids.shape[1] > self.prompt_len:
            self.on_token(int(input_ids[0, -1]))
        self.matcher.apply(scores)
        return scores


# ------------------------------------------------------------------------------ results

@dataclass
class Prediction:
    """One garment predicted from its images."""

    raw: str  # what the model wrote (special tokens removed)
    text: str | None  # the GSL document: `raw`, closed by completion when cut off; None when `raw` begins none
    garment: Garment | None  # the repaired garment when repair succeeds, else the one read from `text`
    diagnostics: list[Diagnostic] = field(default_factory=list)  # GSL955/GSL612, then lint of `text`
    changes: list[Diagnostic] = field(default_factory=list)  # what repair changed
    repaired_text: str | None = None  # canonical text of the repair, when it has no error left
    strict: bool = False  # the raw output is a GSL document without errors, as written
    repaired: bool = False  # ... or becomes one through repair
    tokens: int = 0  # tokens generated
    budget_hit: bool = False  # generation stopped at max_new_tokens with the document open
    constrained: bool = True
    disagreements: list[str] = field(default_factory=list)  # tokens engine and StreamValidator judged differently
    seconds: dict = field(default_factory=dict)  # generate, post (decode + repair + lint), sim
    drape: Any = None  # with a Simulation: the gslc.sim.DrapeResult (a `crashes` one when nothing could drape)
    draped_mesh: Any = None  # ... and the lowered BoxMesh at its draped positions, when the solver ran

    @property
    def valid(self) -> bool:
        return self.strict or self.repaired

    def report(self) -> dict:
        """The JSON report `gslc predict` writes beside the outputs."""
        return {"strict": self.strict, "repaired": self.repaired, "tokens": self.tokens,
                "budget_hit": self.budget_hit, "constrained": self.constrained,
                "disagreements": self.disagreements, "seconds": self.seconds,
                "drape": None if self.drape is None else {"label": self.drape.label, "frames": self.drape.frames},
                "diagnostics": [d.to_json() for d in self.diagnostics],
                "changes": [d.to_json() for d in self.changes]}


def finish(raw: str, *, budget_hit: bool = False, filename: str | None = None) -> Prediction:
    """Everything after generation: close a cut document, lint, repair, choose the garment."""
    t0 = time.perf_counter()
    notes, text = [], raw
    first = lint_text(raw, filename)
    strict = first.parsed.garment is not None and not first.has_errors
    if first.parsed.document is None:
        if budget_hit:
            notes.append(make("GSL955", "the token budget ended the document before it closed", (),
                              help="raise --max-new-tokens"))
        closed, note = complete_prefix(raw)
        if closed is not None:  # else not even the start of a document: the lint of `raw` says why
            notes.append(note)
        text = closed
    result = lint_text(text, filename) if text is not None and text is not raw else first
    rep = repair_parsed(result.parsed) if text is not None else None  # the parse lint made, not a second one
    garment = rep.garment if rep is not None and rep.ok else result.garment
    diags = [replace(d, file=filename) for d in notes] + result.diagnostics
    return Prediction(raw, text, garment, diags, rep.changes if rep else [], rep.text if rep else None,
                      strict, bool(rep and rep.ok), budget_hit=budget_hit,
                      seconds={"post": round(time.perf_counter() - t0, 4)})


# ------------------------------------------------------------------------------ the drape (--sim)

SIM_EXTRA = "pip install 'gslc[sim]'"


@dataclass(frozen=True)
class Simulation:
    """How a prediction is draped: gslc.sim's body, Warp device and protocol (SimConfig), the
    lowering resolution in cm and a frame limit (None: the protocol's). `simulation()` makes a
    checked one; `gslc predict --sim` makes it from `gslc sim`'s flags."""

    body: Any
    device: str
    config: Any
    resolution: float = 1.0
    max_frames: int | None = None


def drape_error(e: Exception) -> DiagnosticError:
    """Why a drape cannot be set up, coded GSL956: warp-lang missing (ImportError), a device that
    is not there, a body or segmentation file that cannot be read, flags that do not go together
    (OSError, ValueError). A body file that is not a mesh keeps its own GSL912."""
    if isinstance(e, DiagnosticError):
        return e
    if isinstance(e, ImportError):
        message, help = f"draping needs warp-lang ({e})", f"install the simulation extra: {SIM_EXTRA}"
    elif isinstance(e, OSError):
        message = f"cannot read {e.filename or 'the body'}: {e.strerror or e}"
        help = "give an existing body mesh (--body) and segmentation (--segmentation)"
    else:
        message, help = str(e), "drape on a device that is there (--device cpu), or fix the flags the message names"
    return DiagnosticError([make("GSL956", message, (), help=help)])


def simulation(body=None, *, device: str = "cpu", config=None, resolution: float = 1.0,
               max_frames: int | None = None) -> Simulation:
    """Checked drape settings for `Predictor.predict(..., sim=...)`. `body`: a gslc.sim.Body, a
    mesh file in metres with y up (`gslc.sim.load_body` reads others), or None for the procedural
    mannequin; `config`: a gslc.sim.SimConfig, None for the protocol's. Raises DiagnosticError
    (`drape_error`) before any generation, instead of after it."""
    try:
        from . import sim

        dev = sim.resolve_device(device)
        body = sim.mannequin() if body is None else body if isinstance(body, sim.Body) else sim.load_body(body)
    except (ImportError, OSError, ValueError) as e:
        raise drape_error(e) from None
    return Simulation(body, dev, config or sim.SimConfig(), resolution, max_frames)


def drape_prediction(pred: Prediction, sim: Simulation, name: str = "garment") -> Prediction:
    """`pred` with its garment lowered and draped (`drape`, `draped_mesh`, seconds["sim"]). Only a
    valid garment (strict or repaired) is draped, as `gslc sim` drapes only valid documents;
    otherwise, or when it cannot be lowered, `drape` is a `crashes` result that says why."""
    from .boxmesh import BoxMesh
    from .lower import lower
    from .sim import drape_many

    t0 = time.perf_counter()
    if pred.garment is None or not pred.valid:
        mesh = ValueError("no valid garment to drape, even after repair (the report's diagnostics say why)")
    else:
        try:
            mesh = lower(pred.garment, sim.resolution, merge=False)
        except ValueError as e:  # LoweringError is one: drape_many reports it as a crash
            mesh = e
    result = drape_many([mesh], sim.body, sim.config, sim.device, [name], max_frames=sim.max_frames)[0]
    draped = replace(mesh, vertices=result.vertices) \
        if isinstance(mesh, BoxMesh) and result.vertices is not None else None
    return replace(pred, drape=result, draped_mesh=draped,
                   seconds={**pred.seconds, "sim": round(time.perf_counter() - t0, 4)})


# ------------------------------------------------------------------------------ the model

def default_device() -> str:
    """Where a Predictor puts the model without `device`: cuda when torch has it, else cpu."""
    return "cuda" if _require("torch", "gslc predict").cuda.is_available() else "cpu"


def _model_error(code: str, folder, why: str) -> DiagnosticError:
    return DiagnosticError([make(code, f"{folder}: {why}", (),
                                 help="give the folder a vision-language model's save_pretrained() wrote "
                                      "(config.json, weights, tokenizer and processor files)")])


class Predictor:
    """A model folder loaded once, for any number of garments (`predict`)."""

    def __init__(self, model_dir, *, device: str | None = None, dtype: str = "auto", constrained: bool = True,
                 engine: str = "auto", whitespace: str = "canonical"):
        if whitespace not in WHITESPACE:
            raise ValueError(f"whitespace must be one of {', '.join(WHITESPACE)}")
        torch = _require("torch", "gslc predict")
        transformers = _require("transformers", "gslc predict")
        _require("torchvision", "the Qwen-VL image processors")
        folder = Path(model_dir)
        if not (folder / "config.json").is_file():
            raise _model_error("GSL952", folder, "no config.json: not a save_pretrained() model folder")
        warm_up()  # the outputs' imports, while the processor and the weights load
        try:
            processor = transformers.AutoProcessor.from_pretrained(folder)
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise _model_error("GSL952", folder, f"no processor can be loaded ({str(e).splitlines()[0]})") from None
        if getattr(processor, "image_processor", None) is None:
            raise _model_error("GSL953", folder, f"the processor is a {type(processor).__name__} with no image "
                                                 "processor: a text-only model")
        try:
            model = transformers.AutoModelForImageTextToText.from_pretrained(folder, dtype=dtype)
        except ValueError as e:  # a configuration the image-text-to-text auto class does not map
            raise _model_error("GSL953", folder, f"not an image-text-to-text model ({str(e).splitlines()[0]})") from None
        except (OSError, RuntimeError, KeyError) as e:
            raise _model_error("GSL952", folder, f"the weights do not load ({str(e).splitlines()[0]})") from None
        self.device = device or default_device()
        self.torch, self.processor, self.model = torch, processor, model.to(self.device).eval()
        self.tokenizer = processor.tokenizer
        self.constrained, self.whitespace = constrained, whitespace
        vocab = model.get_output_embeddings().weight.shape[0]
        self.engine = _engine(engine, self.tokenizer, vocab, export("lark", whitespace=whitespace)) \
            if constrained else None

    def prompt_inputs(self, images: list) -> Any:
        prompt = self.processor.apply_chat_template(messages(len(images)), add_generation_prompt=True, tokenize=False)
        return self.processor(text=[prompt], images=images, return_tensors="pt").to(self.device)

    def predict(self, front, back=None, *, max_new_tokens: int = DEFAULT_MAX_NEW_TOKENS, do_sample: bool = False,
                temperature: float = 1.0, seed: int | None = None, filename: str | None = None,
                sim: Simulation | bool | None = None) -> Prediction:
        """One garment from its front (and back) view: paths or PIL images. `sim`: drape the
        result too (a `Simulation`, or True for the mannequin on this predictor's device)."""
        if sim is True:  # checked before generating: a drape that cannot run fails now, not after
            sim = simulation(device=self.device)
        images = [load_image(front, "front image")] + ([load_image(back, "back image")] if back is not None else [])
        inputs = self.prompt_inputs(images)
        prompt_len = inputs["input_ids"].shape[1]
        eos = self.tokenizer.eos_token_id
        validator = StreamValidator(filename, whitespace=self.whitespace)
        disagreements: list[str] = []
        kwargs: dict = {}
        if self.engine is not None:
            matcher = self.engine.matcher()
            utf8 = codecs.getincrementaldecoder("utf-8")(errors="replace")

            def on_token(t: int) -> None:
                if t == eos:
                    engine_ok, gslc_ok, what = matcher.consume(t), validator.complete, "end of document"
                else:
                    engine_ok = matcher.consume(t)
                    chunk = utf8.decode(self.engine.token_bytes(t))
                    validator.feed(chunk)
                    gslc_ok, what = validator.syntax_ok, repr(chunk)
                if engine_ok != gslc_ok and len(disagreements) < 20:
                    disagreements.append(f"token {t} ({what}) at offset {validator.offset}: "
                                         f"engine {'accepts' if engine_ok else 'refuses'}, "
                                         f"gslc {'accepts' if gslc_ok else 'refuses'}")
            kwargs["logits_processor"] = [_Constraint(matcher, prompt_len, on_token)]
        if seed is not None:
            self.torch.manual_seed(seed)
        t0 = time.perf_counter()
        with self.torch.no_grad():
            out = self.model.generate(**inputs, max_new_tokens=max_new_tokens, do_sample=do_sample,
                                      temperature=temperature if do_sample else None, top_p=None, top_k=None,
                                      eos_token_id=eos, pad_token_id=self.tokenizer.pad_token_id or eos, **kwargs)
        generated = out[0, prompt_len:].tolist()
        seconds = time.perf_counter() - t0
        if self.engine is not None and generated:
            kwargs["logits_processor"][0].on_token(generated[-1])  # the last token is sampled after the last mask
        ended = bool(generated) and generated[-1] == eos
        raw = self.tokenizer.decode(generated, skip_special_tokens=True)
        pred = finish(raw, budget_hit=not ended and len(generated) >= max_new_tokens, filename=filename)
        pred = replace(pred, tokens=len(generated), constrained=self.engine is not None,
                       disagreements=disagreements, seconds={"generate": round(seconds, 4), **pred.seconds})
        if sim:
            name = Path(filename).name.removesuffix(".gsl.json") if filename else "garment"
            pred = drape_prediction(pred, sim, name)
        return pred


def predict(front, back=None, *, model, **options) -> Prediction:
    """One-off prediction: `model` is a folder (loaded here) or a `Predictor`."""
    generate_keys = ("max_new_tokens", "do_sample", "temperature", "seed", "filename", "sim")
    gen = {k: options.pop(k) for k in generate_keys if k in options}
    predictor = model if isinstance(model, Predictor) else Predictor(model, **options)
    return predictor.predict(front, back, **gen)


_warming: threading.Thread | None = None


def warm_up() -> threading.Thread:
    """Import OUTPUT_MODULES in a background thread (once per process), so that their cost overlaps
    the model's loading instead of following the first generation; `garment_outputs` waits for
    it, and so does a fork (a child must not inherit a half-held import lock)."""
    global _warming
    if _warming is None:
        import PIL.Image  # noqa: F401  (here first: the processor imports it too, in the loading thread)

        _warming = threading.Thread(target=_import_output_modules, name="gslc-predict-warm-up")
        _warming.start()
    return _warming


def _import_output_modules() -> None:
    for name in OUTPUT_MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001  garment_outputs imports it again, where a failure is reported
            return


def _wait_for_warm_up() -> None:
    if _warming is not None and _warming is not threading.current_thread():
        _warming.join()


os.register_at_fork(before=_wait_for_warm_up)


def garment_outputs(pred: Prediction, name: str, dpi: float = 100) -> dict[str, bytes]:
    """The files of one prediction, by suffix: the GSL document, its repair (when repair changed
    it into a valid garment), the GarmentCode specification, the JSON report (lint, repair,
    rates, timings) and the 2D pattern picture; when it was draped, the drape's report as
    `gslc sim` writes it (.sim.json) and the draped mesh (.obj, when the solver ran)."""
    _wait_for_warm_up()
    out = {".gsl.json": (pred.text or pred.raw).encode("utf-8"),
           ".report.json": (json.dumps(pred.report(), indent=2) + "\n").encode("utf-8")}
    r = pred.drape
    if r is not None:
        out[".sim.json"] = (json.dumps(r.to_dict(), indent=1) + "\n").encode()
        if pred.draped_mesh is not None:
            from .lower.export import mesh_bytes

            out[".obj"] = mesh_bytes(pred.draped_mesh, "obj", f"gslc predict --sim: {r.label}, {r.frames} frames on {r.device}")
    if pred.repaired_text is not None and pred.repaired_text != pred.text:
        out[".repaired.gsl.json"] = pred.repaired_text.encode("utf-8")
    if pred.garment is not None:
        from .codec.garmentcode import garment_to_spec
        from .render._common import figure_bytes
        from .render.pattern import pattern_figure

        spec = garment_to_spec(pred.garment)
        out["_specification.json"] = (json.dumps(spec, indent=2) + "\n").encode("utf-8")
        errors = [d for d in pred.diagnostics if d.severity is Severity.ERROR] if not pred.repaired else []
        try:
            fig, _ = pattern_figure(pred.garment, errors, title=name)
            out[".pattern.png"] = figure_bytes(fig, "png", dpi)
        except DiagnosticError as e:  # a garment too large to draw (GSL911): the report says so
            pred.diagnostics.extend(e.diagnostics)
            out[".report.json"] = (json.dumps(pred.report(), indent=2) + "\n").encode("utf-8")
    return out


__all__ = ["PROMPT", "Prediction", "Predictor", "Simulation", "default_device", "drape_error", "drape_prediction", "finish",
           "garment_outputs", "load_image", "messages", "predict", "simulation", "warm_up"]
