#!/usr/bin/env bash
# Run bench/sim.py on a GPU machine that has Python and numpy but no warp-lang and no package
# registry (the `run` device of this workplace). Two halves:
#
#   bench/sim_device.sh prepare     # here: fills the ignored folder device/ (see below)
#   bench/sim_device.sh install     # there: unpacks warp-lang and the small wheels into /tmp/site
#   bench/sim_device.sh bench ARGS  # there: PYTHONPATH=/tmp/site python bench/sim.py ARGS
#   bench/sim_device.sh pass        # there: install, then one full pass of the working tree's solver (below)
#   bench/sim_device.sh edit ARGS   # there: the same for bench/edit.py (e.g. 10 --sim --drapable --resolution 1 --device cuda)
#   (a pass's failures again, with a variant: bench ... --failures-of bench/results/REPORT.json --set FIELD=VALUE)
#
# device/ holds: w1/, w2/, w3/ (the installed warp-lang version's wheel cut in three parts of ~50 MB, since one
# call carries at most 64 MiB: carry w1 in one call, w2 in the next and w3 in the third, each copying its part to
# /tmp at once; the machine must stay warm between them), whl/ (lark, shapely, triangle for CPython
# 3.12), garments/ (the 164 shared specs as GSL documents) and data/ (mean_all.obj and its segmentation).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
case "${1:-}" in
  prepare)
    mkdir -p device/whl device/garments device/data device/w1 device/w2 /tmp/gslc-warp
    cp ../shared/data/garmentcode/bodies/mean_all.obj ../shared/data/garmentcode/bodies/ggg_body_segmentation.json device/data/
    $PY - <<'EOF'
import json
from pathlib import Path
from gslc.codec.garmentcode import encode
from gslc.document import print_gsl
shared = Path("../shared/data/garmentcode")
specs = sorted(shared.glob("sampled/*/*_specification.json")) + sorted(shared.glob("patterns/*_specification.json"))
for p in specs:
    g, _ = encode(json.loads(p.read_text()))
    if g is not None:
        Path("device/garments", p.name.removesuffix("_specification.json") + ".gsl.json").write_text(print_gsl(g))
print(len(specs), "garments encoded")
EOF
    for pkg in "lark==$($PY -c 'import lark; print(lark.__version__)')" \
               "shapely==$($PY -c 'import shapely; print(shapely.__version__)')" \
               "triangle==$($PY -m pip show triangle | sed -n 's/^Version: //p')"; do
      $PY -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
        -d device/whl "$pkg"
    done
    WARP=$($PY -c "import warp; print(warp.config.version)")
    $PY -m pip download -q --no-deps --only-binary=:all: --platform manylinux_2_28_x86_64 --platform manylinux_2_34_x86_64 "warp-lang==$WARP" -d /tmp/gslc-warp
    # the wheel as it is, cut in three (< 64 MiB each, what one call carries): seconds, where xz -9 took > 5 minutes
    rm -f device/w*/part*
    split -n 3 -d /tmp/gslc-warp/warp_lang-$WARP-*manylinux*x86_64.whl /tmp/gslc-warp/part
    for k in 0 1 2; do mkdir -p device/w$((k + 1)) && mv /tmp/gslc-warp/part0$k device/w$((k + 1))/; done
    basename /tmp/gslc-warp/warp_lang-$WARP-*manylinux*x86_64.whl > device/whl/WARP_WHEEL
    du -sh device/*
    ;;
  install)
    mkdir -p /tmp/site
    cat /tmp/part00 /tmp/part01 /tmp/part02 > "/tmp/$(cat device/whl/WARP_WHEEL)"
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site \
      device/whl/*.whl "/tmp/$(cat device/whl/WARP_WHEEL)"
    ;;
  bench)
    shift
    PYTHONPATH=/tmp/site:. PYTHONUNBUFFERED=1 python3 bench/sim.py --garments device/garments \
      --body device/data/mean_all.obj --segmentation device/data/ggg_body_segmentation.json "$@"
    ;;
  pass)
    # One call, everything under $OUT (at most 8 files come back, 16 MiB each), in stages chosen by
    # the environment (each stage's seconds: 0 skips it):
    #   BATCHED_S (400)   the 164 at the protocol in batches of 82 (refilled), SimConfig overrides SET
    #                     applied (e.g. SET=untangle_frames=5); the failing garments' draped meshes come
    #                     back as failures.tar.xz.* (cat them; bench/render_failures.py draws them), and
    #                     the report stays in /tmp/gslc-pass/ for a later call's VARIANTS
    #   SECOND            overrides for all 164 again (second.json), to compare two settings in one call
    #   VARIANTS          ';'-separated override sets, each run on the failures of the last batched
    #                     report (variant_K.json; VARIANT_S seconds each)
    #   PROFILE_S (0)     bench/sim_profile.py: where one garment's frame goes (PROFILE_ARGS, e.g. --batch 82: a batch's)
    #   RENDER_S (0)      bench/render.py on the GPU's EGL (carry .gl and device/rwhl)
    #   SEQUENTIAL_S (120) one garment at a time on every third of the 164 (name order), latency median
    # pass.log holds the machine, the commit and every stage's output.
    : "${OUT:?set OUT}"
    [ -d /tmp/site/warp ] || "$0" install
    mkdir -p /tmp/gslc-pass
    LOG="$OUT/pass.log"
    { nvidia-smi -L; echo "commit $(cat device/whl/COMMIT)"; echo "SET=${SET:-} SECOND=${SECOND:-} VARIANTS=${VARIANTS:-}"; date -u; } > "$LOG"
    if [ "${BATCHED_S:-400}" != 0 ]; then
      timeout "${BATCHED_S:-400}" "$0" bench --device cuda --resolution 1 --mode batched --batch 82 ${SET:+--set $SET} \
        --json "$OUT/batched.json" --save-failures /tmp/failures >> "$LOG" 2>&1 || echo "batched: exit $?" >> "$LOG"
      cp "$OUT/batched.json" /tmp/gslc-pass/batched.json || true
      tar cf - -C /tmp failures 2>/dev/null | xz -6 -T0 | split -b 15M -d - "$OUT/failures.tar.xz." || true
    fi
    if [ -n "${SECOND:-}" ]; then
      timeout "${SECOND_S:-300}" "$0" bench --device cuda --resolution 1 --mode batched --batch 82 \
        --set $SECOND --json "$OUT/second.json" >> "$LOG" 2>&1 || echo "second: exit $?" >> "$LOG"
    fi
    k=0
    IFS=';' read -ra variants <<< "${VARIANTS:-}"
    for variant in "${variants[@]}"; do
      k=$((k + 1))
      echo "variant $k: $variant" >> "$LOG"
      timeout "${VARIANT_S:-120}" "$0" bench --device cuda --resolution 1 --mode batched --batch 82 \
        --failures-of /tmp/gslc-pass/batched.json --set $variant --json "$OUT/variant_$k.json" >> "$LOG" 2>&1 \
        || echo "variant $k: exit $?" >> "$LOG"
    done
    if [ "${PROFILE_S:-0}" != 0 ]; then
      PYTHONPATH=/tmp/site:. timeout "$PROFILE_S" python3 bench/sim_profile.py --device cuda --garments device/garments \
        --body device/data/mean_all.obj --segmentation device/data/ggg_body_segmentation.json ${PROFILE_ARGS:-} >> "$LOG" 2>&1 \
        || echo "profile: exit $?" >> "$LOG"
    fi
    if [ "${RENDER_S:-0}" != 0 ]; then
      for f in .gl/*.deb; do dpkg -x "$f" /; done; ldconfig
      python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site device/rwhl/*.whl
      PYTHONPATH=/tmp/site:. __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json \
        timeout "$RENDER_S" python3 bench/render.py --body device/data/mean_all.obj >> "$LOG" 2>&1 \
        || echo "render: exit $?" >> "$LOG"
    fi
    if [ "${SEQUENTIAL_S:-120}" != 0 ]; then
      timeout "${SEQUENTIAL_S:-120}" "$0" bench --device cuda --resolution 1 --mode sequential ${SET:+--set $SET} \
        --only $(ls device/garments | sed 's/.gsl.json$//' | awk 'NR % 3 == 1') \
        --json "$OUT/sequential.json" >> "$LOG" 2>&1 || echo "sequential: exit $?" >> "$LOG"
    fi
    grep -A3 "^| garments\|^| part\|^| size" "$LOG" || tail -n 20 "$LOG"
    ;;
  edit)
    shift
    PYTHONPATH=/tmp/site:. PYTHONUNBUFFERED=1 python3 bench/edit.py --garments device/garments \
      --body device/data/mean_all.obj --segmentation device/data/ggg_body_segmentation.json "$@"
    ;;
  *)
    sed -n '2,14p' "$0"; exit 2 ;;
esac
