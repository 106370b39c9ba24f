"""gslc.predict and `gslc predict` on a tiny randomly initialised Qwen2-VL built here.

Nothing is downloaded: the model (2 layers, hidden size 64, a 2-block vision tower) comes from a
config, the tokenizer is a byte-level BPE trained here with `tokenizers` on the bundled garments
(with the special tokens the Qwen2-VL processor needs), both saved with save_pretrained, and the
real loading code reads that folder. A random model writes garbage, so the tests assert what the
constraint guarantees: every token the engine lets through is accepted by gslc's stream
validator (the two never disagree), the document is closed whatever the budget, every output is
written; unconstrained, the garbage is reported with codes, never a crash."""
from __future__ import annotations

import json
import math
import random
import shutil
import sys

import pytest

torch = pytest.importorskip("torch", reason="the model extra: pip install -e '.[model]'")
transformers = pytest.importorskip("transformers", reason="the model extra: pip install -e '.[model]'")
pytest.importorskip("torchvision", reason="the model extra: pip install -e '.[model]'")

from PIL import Image  # noqa: E402
from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers  # noqa: E402

from conftest import example_paths  # noqa: E402
from gslc.cli import main  # noqa: E402
from gslc.diagnostics import DiagnosticError  # noqa: E402
from gslc.parse import parse  # noqa: E402
from gslc.predict import PROMPT, Predictor, finish, garment_outputs, messages  # noqa: E402
from gslc.stream import StreamValidator  # noqa: E402

SPECIAL = ["<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>",
           "<|image_pad|>", "<|video_pad|>"]
# Qwen2-VL's chat template, reduced to what the paper's prompt uses (images and text parts), with
# the {% generation %} markers TRL's assistant-only loss reads
CHAT_TEMPLATE = (
    "{% macro parts(content) %}{% if content is string %}{{ content }}{% else %}{% for part in content %}"
    "{% if part['type'] == 'image' %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif part['type'] == 'text' %}{{ part['text'] }}{% endif %}{% endfor %}{% endif %}{% endmacro %}"
    "{% for message in messages %}<|im_start|>{{ message['role'] }}\n"
    "{% if message['role'] == 'assistant' %}{% generation %}{{ parts(message['content']) }}<|im_end|>"
    "{% endgeneration %}\n{% else %}{{ parts(message['content']) }}<|im_end|>\n{% endif %}"
    "{% endfor %}{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}")
BUDGET = 60  # tokens: the tiny model runs at tens of milliseconds a token on a loaded 2-core CPU


def bpe_tokenizer():
    texts = [p.read_text() for p in example_paths()] + [PROMPT, "user assistant system"]
    tk = Tokenizer(models.BPE())
    tk.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=False)
    tk.decoder = decoders.ByteLevel()
    tk.train_from_iterator(texts, trainers.BpeTrainer(vocab_size=400, special_tokens=SPECIAL, show_progress=False,
                                                      initial_alphabet=pre_tokenizers.ByteLevel.alphabet()))
    return transformers.PreTrainedTokenizerFast(tokenizer_object=tk, eos_token="<|im_end|>", pad_token="<|endoftext|>")


def text_config(tok) -> dict:
    return dict(vocab_size=len(tok), hidden_size=64, intermediate_size=128, num_hidden_layers=2,
                num_attention_heads=4, num_key_value_heads=2, max_position_embeddings=4096,
                rope_parameters={"rope_type": "default", "rope_theta": 10000.0, "mrope_section": [2, 3, 3]},
                bos_token_id=None, eos_token_id=tok.eos_token_id, pad_token_id=tok.pad_token_id)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    """A save_pretrained() folder of a tiny random Qwen2-VL with its processor."""
    tok = bpe_tokenizer()
    processor = transformers.Qwen2VLProcessor(
        image_processor=transformers.Qwen2VLImageProcessor(min_pixels=56 * 56, max_pixels=112 * 112),
        video_processor=transformers.Qwen2VLVideoProcessor(), tokenizer=tok, chat_template=CHAT_TEMPLATE)
    ids = {t: tok.convert_tokens_to_ids(t) for t in SPECIAL}
    config = transformers.Qwen2VLConfig(
        text_config=text_config(tok),
        vision_config=dict(depth=2, embed_dim=32, hidden_size=64, num_heads=2, mlp_ratio=2, patch_size=14,
                           spatial_merge_size=2, temporal_patch_size=2),
        image_token_id=ids["<|image_pad|>"], video_token_id=ids["<|video_pad|>"],
        vision_start_token_id=ids["<|vision_start|>"], vision_end_token_id=ids["<|vision_end|>"])
    torch.manual_seed(0)
    folder = tmp_path_factory.mktemp("tiny-qwen2-vl")
    transformers.Qwen2VLForConditionalGeneration(config).save_pretrained(folder)
    processor.save_pretrained(folder)
    return folder


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """A front and a back view: the pattern pictures of a bundled garment, as PNG files."""
    from gslc.render.pattern import render_pattern

    folder = tmp_path_factory.mktemp("views")
    g = parse(example_paths()[0].read_text()).garment
    front, back = folder / "dress_render_front.png", folder / "dress_render_back.png"
    render_pattern(g, front, dpi=20)
    Image.open(front).transpose(Image.Transpose.FLIP_LEFT_RIGHT).save(back)
    return front, back


@pytest.fixture(scope="module")
def predictors(model_dir):
    return {}


def predictor(predictors, model_dir, **options) -> Predictor:
    key = tuple(sorted(options.items()))
    if key not in predictors:
        predictors[key] = Predictor(model_dir, device="cpu", **options)
    return predictors[key]


# ------------------------------------------------------------------------------ constrained

@pytest.mark.parametrize("engine", ["llguidance", "xgrammar"])
def test_constrained_output_is_a_closed_document_the_validator_accepts(engine, predictors, model_dir, images):
    """Under either engine: no token on which the engine and gslc's validator disagree, every
    prefix of the output accepted by a fresh validator of the canonical layout, and a closed
    JSON document however the budget ends it (GSL955 + GSL612 when it had to be completed)."""
    p = predictor(predictors, model_dir, engine=engine)
    pred = p.predict(*images, max_new_tokens=BUDGET)
    assert pred.constrained and pred.tokens <= BUDGET and pred.disagreements == []
    v = StreamValidator(whitespace="canonical")
    rng = random.Random(1)
    i = 0
    while i < len(pred.raw):
        k = rng.randint(1, 9)
        v.feed(pred.raw[i:i + k])
        assert v.syntax_ok, (engine, pred.raw[:i + k][-40:])
        i += k
    assert pred.raw.startswith('{\n  "meta": {"version": "1.0", ')  # forced by the grammar, token by token
    assert parse(pred.text).document is not None  # closed
    codes = [d.code for d in pred.diagnostics]
    assert pred.budget_hit == ("GSL955" in codes) and (v.complete or "GSL612" in codes)
    files = garment_outputs(pred, "garment")
    assert json.loads(files[".report.json"])["tokens"] == pred.tokens
    assert files[".gsl.json"].decode() == pred.text


def test_the_grammar_and_the_layout_options_reach_the_engine(predictors, model_dir, images):
    """With the compact layout the output has no newline before the budget ends; greedy decoding
    is deterministic (the same output twice)."""
    p = predictor(predictors, model_dir, engine="llguidance", whitespace="none")
    a = p.predict(*images, max_new_tokens=30)
    b = p.predict(*images, max_new_tokens=30)
    assert a.raw == b.raw and a.raw.startswith('{"meta":{"version":"1.0",') and "\n" not in a.raw
    assert a.disagreements == []


# ------------------------------------------------------------------------------ unconstrained

def test_unconstrained_garbage_is_reported_with_codes(predictors, model_dir, images):
    p = predictor(predictors, model_dir, constrained=False)
    pred = p.predict(*images, max_new_tokens=40)
    assert not pred.constrained and not pred.strict and not pred.repaired
    assert pred.diagnostics and all(d.code.startswith("GSL") for d in pred.diagnostics)
    files = garment_outputs(pred, "g")
    assert files[".gsl.json"] and json.loads(files[".report.json"])["strict"] is False


def test_finish_on_real_documents_writes_every_output():
    """The post-generation pipeline on a real garment: valid as written (strict), all four
    outputs; cut short, it is completed, still decoded, and the rates say so."""
    text = example_paths()[0].read_text()
    whole = finish(text)
    assert whole.strict and whole.repaired and whole.text == text
    files = garment_outputs(whole, "dress")
    assert set(files) == {".gsl.json", "_specification.json", ".report.json", ".pattern.png"}
    assert files[".pattern.png"].startswith(b"\x89PNG")
    spec = json.loads(files["_specification.json"])
    assert set(spec["pattern"]["panels"]) == {p.name for p in whole.garment.panels}
    cut = finish(text[:len(text) * 2 // 3], budget_hit=True)
    assert not cut.strict and [d.code for d in cut.diagnostics][:2] == ["GSL955", "GSL612"]
    assert cut.garment is not None and 0 < len(cut.garment.panels) <= len(whole.garment.panels)
    assert ".repaired.gsl.json" not in garment_outputs(cut, "cut") or cut.repaired
    shirt = next(p for p in example_paths() if p.name == "rand_51JWFTSYE7.gsl.json").read_text()
    last = finish(shirt[:shirt.rindex('{"stitch_id"') + 20], budget_hit=True)  # cut in its last stitch
    files = garment_outputs(last, "shirt")
    closed = parse(files[".gsl.json"].decode())  # the completion alone is a valid garment: no repair file
    assert last.repaired and not last.strict and ".repaired.gsl.json" not in files
    assert closed.ok and len(closed.garment.stitches) == len(parse(shirt).garment.stitches) - 1
    miscounted = finish(shirt.replace('"stitch_count": 6', '"stitch_count": 7', 1))  # GSL201: repair rewrites it
    assert not miscounted.strict and miscounted.repaired
    assert garment_outputs(miscounted, "shirt")[".repaired.gsl.json"].decode() == shirt


def test_a_predictor_warms_the_outputs_imports_up_while_it_loads(predictors, model_dir):
    """The outputs' modules (matplotlib: most of the first garment's post-generation time) are
    imported by one background thread a Predictor starts, once per process."""
    import gslc.predict
    from gslc.predict import OUTPUT_MODULES, warm_up

    predictor(predictors, model_dir, engine="xgrammar")
    thread = gslc.predict._warming  # started by the Predictor, not by this test
    assert thread is not None and warm_up() is thread and thread.name == "gslc-predict-warm-up"
    thread.join(timeout=60)
    assert not thread.is_alive() and all(m in sys.modules for m in OUTPUT_MODULES)


def test_the_prompt_is_the_papers_after_the_images(model_dir):
    processor = transformers.AutoProcessor.from_pretrained(model_dir)
    prompt = processor.apply_chat_template(messages(2), add_generation_prompt=True, tokenize=False)
    assert prompt.index("<|image_pad|>") < prompt.rindex("<|image_pad|>") < prompt.index(PROMPT)
    assert prompt.endswith("<|im_start|>assistant\n")


# ------------------------------------------------------------------------------ command line

def test_cli_single_pair_and_folder_batch(model_dir, images, tmp_path, capsys):
    front, back = images
    out = tmp_path / "out"
    rc = main(["predict", str(front), "--back", str(back), "--model", str(model_dir), "-o", str(out),
               "--max-new-tokens", "25", "--engine", "xgrammar", "-q"])
    err = capsys.readouterr().err
    assert "predict: 1 input(s): 1 written" in err and (out / "dress_render.gsl.json").is_file()
    report = json.loads((out / "dress_render.report.json").read_text())
    assert report["tokens"] <= 25 and rc == (0 if report["strict"] or report["repaired"] else 1)
    folder = tmp_path / "views"
    (folder / "b").mkdir(parents=True)
    for sub in ("", "b"):
        shutil.copy(front, folder / sub / "x_front.png")
        shutil.copy(back, folder / sub / "x_back.png")
    rc = main(["predict", str(folder), "--model", str(model_dir), "-o", str(tmp_path / "batch"),
               "--max-new-tokens", "10", "--engine", "xgrammar", "-q"])
    assert "2 input(s): 2 written" in capsys.readouterr().err
    assert {p.relative_to(tmp_path / "batch").as_posix() for p in (tmp_path / "batch").rglob("*.gsl.json")} == \
        {"x.gsl.json", "b/x.gsl.json"}


# ------------------------------------------------------------------------------ bad inputs

def test_missing_and_corrupt_images_are_gsl951(predictors, model_dir, images, tmp_path, capsys):
    p = predictor(predictors, model_dir, engine="xgrammar")
    bad = tmp_path / "broken_front.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    for front in (tmp_path / "missing.png", bad):
        with pytest.raises(DiagnosticError) as e:
            p.predict(front, images[1], max_new_tokens=5)
        assert e.value.diagnostics[0].code == "GSL951"
    shutil.copy(images[1], tmp_path / "broken_back.png")
    assert main(["predict", str(bad), "--model", str(model_dir), "-o", str(tmp_path / "o"), "-q",
                 "--engine", "xgrammar"]) == 1
    assert "GSL951" in capsys.readouterr().err


def test_bad_model_folders_are_coded_usage_errors(model_dir, images, tmp_path, capsys):
    no_processor = tmp_path / "weights-only"
    no_processor.mkdir()
    for f in ("config.json", "model.safetensors"):
        shutil.copy(model_dir / f, no_processor / f)
    tok = bpe_tokenizer()
    text_only = tmp_path / "text-only"
    transformers.Qwen2ForCausalLM(transformers.Qwen2Config(**{**text_config(tok), "rope_parameters": None})
                                  ).save_pretrained(text_only)
    tok.save_pretrained(text_only)
    for folder, code in ((tmp_path / "nowhere", "GSL952"), (no_processor, "GSL952"), (text_only, "GSL953")):
        with pytest.raises(DiagnosticError) as e:
            Predictor(folder)
        assert e.value.diagnostics[0].code == code, folder
        assert main(["predict", str(images[0]), "--model", str(folder), "-o", str(tmp_path / "o")]) == 2
        assert code in capsys.readouterr().err


def test_no_grammar_engine_installed_names_the_extra(model_dir, monkeypatch):
    """Without llguidance and xgrammar (their imports fail as for packages not installed)."""
    for name in ("llguidance", "llguidance.hf", "llguidance.torch", "xgrammar"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(DiagnosticError) as e:
        Predictor(model_dir, engine="auto")
    d = e.value.diagnostics[0]
    assert d.code == "GSL954" and "gslc[model]" in d.help
    with pytest.raises(DiagnosticError) as e:
        Predictor(model_dir, engine="xgrammar")
    assert "xgrammar" in e.value.diagnostics[0].message
    assert Predictor(model_dir, constrained=False).engine is None  # unconstrained needs no engine


# ------------------------------------------------------------------------------ training recipe

def test_one_training_step_on_the_trl_export_layout(model_dir, images, tmp_path):
    """examples/train/train.py, LoRA and assistant-only loss, one step on two rows written in
    `gslc dataset export --format trl`'s layout (gslc.dataset.export.record); the prompt's tokens
    carry no loss; the merged output folder is one `Predictor` loads."""
    import importlib.util

    from conftest import ROOT
    from gslc.dataset.export import record

    data = tmp_path / "export"
    (data / "images").mkdir(parents=True)
    for view, src in zip(("front", "back"), images):
        shutil.copy(src, data / "images" / f"{view}.png")
    docs = [p.read_text() for p in example_paths()[:2]]
    (data / "train.jsonl").write_text("".join(json.dumps(record("trl", d, ["images/front.png", "images/back.png"])) + "\n"
                                              for d in docs))
    spec = importlib.util.spec_from_file_location("train_recipe", ROOT / "examples" / "train" / "train.py")
    recipe = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(recipe)
    out = tmp_path / "trained"
    trainer = recipe.main(["--dataset_name", str(data), "--model_name_or_path", str(model_dir),
                           "--output_dir", str(out), "--max_steps", "1", "--per_device_train_batch_size", "2",
                           "--use_peft", "--lora_r", "4", "--lora_alpha", "8", "--lora_target_modules", "q_proj", "v_proj",
                           "--assistant_only_loss", "true", "--max_length", "4096", "--eval_strategy", "no",
                           "--save_strategy", "no", "--report_to", "none", "--use_cpu", "--dtype", "float32"])
    losses = [h["train_loss"] for h in trainer.state.log_history if "train_loss" in h]
    vocab = trainer.model.config.text_config.vocab_size
    assert trainer.state.global_step == 1 and len(losses) == 1
    assert abs(losses[0] - math.log(vocab)) < 1.5  # a random model: about uniform over the vocabulary
    batch = trainer.data_collator([trainer.train_dataset[0]])
    labels, ids = batch["labels"][0], batch["input_ids"][0]
    answer = (labels != -100).nonzero().flatten()
    prompt_end = int((ids == trainer.processing_class.tokenizer.convert_tokens_to_ids("<|im_start|>")).nonzero()[-1])
    assert 0 < len(answer) < len(ids) and int(answer[0]) > prompt_end  # the loss is on the GSL answer only
    assert Predictor(out, constrained=False).model.config.model_type == "qwen2_vl"


# ------------------------------------------------------------------------------ --sim: the drape

SIM_FLAGS = ["--resolution", "4", "--frames", "5"]  # coarse and short: seconds on the CPU


def test_a_valid_prediction_drapes_and_writes_the_drape_report():
    """A real garment through the post-generation pipeline and the drape (the API): the solver
    runs the frames asked for, the report is `gslc sim`'s, the mesh has its vertices; a
    prediction that is no garment is a `crashes` drape that says why, never an exception."""
    pytest.importorskip("warp", reason="the sim extra: pip install -e '.[sim]'")
    from gslc.predict import drape_prediction, simulation
    from gslc.sim import LABELS

    sim = simulation(device="cpu", resolution=4, max_frames=5)
    shirt = next(p for p in example_paths() if p.name == "rand_51JWFTSYE7.gsl.json").read_text()
    pred = drape_prediction(finish(shirt), sim, "shirt")
    files = garment_outputs(pred, "shirt")
    report = json.loads(files[".sim.json"])
    assert report["name"] == "shirt" and report["label"] in LABELS and report["frames"] == 5
    assert report["n_vertices"] == pred.draped_mesh.n_vertices == files[".obj"].decode().count("\nv ") > 0
    assert json.loads(files[".report.json"])["drape"] == {"label": report["label"], "frames": 5}
    assert pred.seconds["sim"] > 0
    garbage = drape_prediction(finish('{"meta": {"version": "1.0"}, "panels": ['), sim)
    assert garbage.drape.label == "crashes" and "no valid garment" in garbage.drape.detail
    assert ".obj" not in garment_outputs(garbage, "g") and ".sim.json" in garment_outputs(garbage, "g")


def test_cli_sim_writes_the_drape_beside_the_outputs(model_dir, images, tmp_path, capsys):
    """`gslc predict --sim` with the tiny model: its garbage is no garment to drape, so the drape
    report says `crashes` with 0 frames, the run exits 1 and counts it; the Python API's sim=True
    drapes on the predictor's device the same way."""
    pytest.importorskip("warp", reason="the sim extra: pip install -e '.[sim]'")
    from gslc.sim import LABELS

    front, back = images
    out = tmp_path / "out"
    rc = main(["predict", str(front), "--back", str(back), "--model", str(model_dir), "-o", str(out),
               "--max-new-tokens", "20", "--engine", "xgrammar", "-q", "--sim", *SIM_FLAGS])
    err = capsys.readouterr().err
    drape = json.loads((out / "dress_render.sim.json").read_text())
    report = json.loads((out / "dress_render.report.json").read_text())
    assert drape["label"] in LABELS and drape["frames"] == 0 and drape["device"] == "cpu"
    assert report["drape"] == {"label": drape["label"], "frames": 0} and not report["repaired"]
    assert rc == 1 and "draped 0/1" in err and "Traceback" not in err
    pred = Predictor(model_dir, device="cpu", engine="xgrammar").predict(front, back, max_new_tokens=10, sim=True)
    assert pred.drape.label == "crashes" and pred.drape.device == "cpu"


def test_sim_bad_inputs_are_coded_usage_errors_before_the_model_loads(model_dir, images, tmp_path, capsys,
                                                                      monkeypatch):
    """A missing body, a file that is no mesh, --pass-through-arms without --segmentation, no CUDA
    for --device cuda, no warp-lang: exit 2 with GSL956 (GSL912 for the non-mesh), nothing written,
    and no model loaded (the model folder here does not exist: its GSL952 never shows)."""
    pytest.importorskip("warp", reason="the sim extra: pip install -e '.[sim]'")
    import gslc
    from gslc.predict import simulation
    from gslc.sim import available_devices

    not_a_mesh = tmp_path / "body.obj"
    not_a_mesh.write_text("this is not a mesh\n")
    cases = [(["--body", str(tmp_path / "nobody.obj")], "GSL956"), (["--body", str(not_a_mesh)], "GSL912"),
             (["--body", str(not_a_mesh), "--pass-through-arms"], "GSL956")]
    if not any(d.startswith("cuda") for d in available_devices()):
        cases.append((["--device", "cuda"], "GSL956"))
    out = tmp_path / "out"
    for flags, code in cases:
        rc = main(["predict", str(images[0]), "--model", str(tmp_path / "no-model"), "-o", str(out), "--sim", *flags])
        err = capsys.readouterr().err
        assert rc == 2 and f"error[{code}]" in err, (flags, err)
        assert "GSL952" not in err and "Traceback" not in err and not out.exists()
    with pytest.raises(DiagnosticError) as e:
        simulation(tmp_path / "nobody.obj")
    assert e.value.diagnostics[0].code == "GSL956"
    monkeypatch.setitem(sys.modules, "warp", None)  # as if warp-lang were not installed
    monkeypatch.setitem(sys.modules, "gslc.sim", None)
    monkeypatch.delattr(gslc, "sim")
    assert main(["predict", str(images[0]), "--model", str(model_dir), "-o", str(out), "--sim"]) == 2
    err = capsys.readouterr().err
    assert "error[GSL956]" in err and "gslc[sim]" in err and not out.exists()
