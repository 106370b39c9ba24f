#!/usr/bin/env bash
# Run bench/sim.py on a GPU machine that has Python and numpy but no warp-lang and no package
# registry (the `run` device of this workplace). Two halves:
#
#   bench/sim_device.sh prepare     # here: fills the ignored folder device/ (see below)
#   bench/sim_device.sh install     # there: unpacks warp-lang and the small wheels into /tmp/site
#   bench/sim_device.sh bench ARGS  # there: PYTHONPATH=/tmp/site python bench/sim.py ARGS
#   bench/sim_device.sh edit ARGS   # there: the same for bench/edit.py (e.g. 10 --sim --drapable --resolution 1 --device cuda)
#   (a pass's failures again, with a variant: bench ... --failures-of bench/results/REPORT.json --set FIELD=VALUE)
#
# device/ holds: w1/, w2/ (the installed warp-lang version without its examples and tests, xz-compressed and split
# in two parts of < 50 MB, since one call carries at most 64 MiB: carry w1 in one call and w2 in
# the next, each copying its part to /tmp at once), whl/ (lark, shapely, triangle for CPython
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
    rm -rf /tmp/gslc-warp/x && mkdir -p /tmp/gslc-warp/x
    (cd /tmp/gslc-warp/x && unzip -q ../warp_lang-$WARP-*manylinux*x86_64.whl && rm -rf warp/examples warp/tests)
    tar -C /tmp/gslc-warp/x -cf - warp | xz -T2 -9 > /tmp/gslc-warp/warp.tar.xz
    split -n 2 -d /tmp/gslc-warp/warp.tar.xz /tmp/gslc-warp/part
    mv /tmp/gslc-warp/part00 device/w1/ && mv /tmp/gslc-warp/part01 device/w2/
    du -sh device/*
    ;;
  install)
    mkdir -p /tmp/site
    cat /tmp/part00 /tmp/part01 | xz -d | tar -C /tmp/site -xf -
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site device/whl/*.whl
    ;;
  bench)
    shift
    PYTHONPATH=/tmp/site:. PYTHONUNBUFFERED=1 python3 bench/sim.py --garments device/garments \
      --body device/data/mean_all.obj --segmentation device/data/ggg_body_segmentation.json "$@"
    ;;
  edit)
    shift
    PYTHONPATH=/tmp/site:. PYTHONUNBUFFERED=1 python3 bench/edit.py --garments device/garments \
      --body device/data/mean_all.obj --segmentation device/data/ggg_body_segmentation.json "$@"
    ;;
  *)
    sed -n '2,14p' "$0"; exit 2 ;;
esac
