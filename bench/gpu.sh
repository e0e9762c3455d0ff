#!/usr/bin/env bash
# GPU run of issue #5: the 3D scaling benchmark (f32) and one validation case on CUDA, gathered in one JSON.
#
#   bash bench/gpu.sh [OUT_JSON]        (default bench/gpu.json; scratch files in a temporary folder)
#
# Environment: PY (default .venv/bin/python, made by `make venv` when missing), SIZES (default
# "3d:1e5 3d:1e6"), BUDGET (s, default 480, for the benchmark), CASE (default capillary_rise),
# TIER (default smoke), VAL_PRECISION (default f64: the validation tolerances were set at f64),
# VALIDATE_TIMEOUT (s per validation run, default 300).
# Exit status: 0 when both parts ran and the validation case passed; 1 otherwise (the JSON is written
# either way, with each part's exit code). Needs a CUDA device: runtime.init raises, and this script
# reports, when Taichi falls back to the CPU.
set -u
cd "$(dirname "$0")/.."
OUT=${1:-bench/gpu.json}
PY=${PY:-.venv/bin/python}
SIZES=${SIZES:-"3d:1e5 3d:1e6"}
BUDGET=${BUDGET:-480}
CASE=${CASE:-capillary_rise}
TIER=${TIER:-smoke}
VAL_PRECISION=${VAL_PRECISION:-f64}
VALIDATE_TIMEOUT=${VALIDATE_TIMEOUT:-300}

if [ ! -x "$PY" ]; then
  make venv >&2 || { echo "gpu.sh: no $PY and make venv failed" >&2; exit 1; }
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader > "$TMP/gpu.txt" 2>/dev/null \
  || echo "nvidia-smi not available" > "$TMP/gpu.txt"
echo "# device: $(cat "$TMP/gpu.txt")" >&2

# 0. is there a GPU backend? (without a GPU, ti.init(arch=gpu) either raises in runtime.init or, as on the
# CPU-only development machine, segfaults while probing Vulkan: both end the script here, with the JSON)
"$PY" -c "
import taichi as ti
from taichi_isph import runtime
b = runtime.init('gpu', 'f32')
f = ti.field(ti.f32, 8)
@ti.kernel
def fill():
    for i in f:
        f[i] = i
fill()
assert f.to_numpy().sum() == 28.0
print('BACKEND=' + b, flush=True)
" >"$TMP/backend.out" 2>"$TMP/backend.err"
BACKEND_RC=$?
BACKEND=$(sed -n 's/^BACKEND=//p' "$TMP/backend.out")
echo "# taichi gpu backend: ${BACKEND:-none} (rc $BACKEND_RC)" >&2
if [ "$BACKEND_RC" -ne 0 ]; then
  "$PY" - "$OUT" "$TMP" "$BACKEND_RC" <<'EOF'
import sys, time
from pathlib import Path

from taichi_isph.io import atomic_write_json

out, tmp, rc = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
err = ((tmp / "backend.out").read_text() + (tmp / "backend.err").read_text()).strip().splitlines()[-5:]
atomic_write_json(out, {"date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "device": (tmp / "gpu.txt").read_text().strip(),
                        "backend": None, "backend_rc": rc, "error": "no usable GPU backend", "stderr_tail": err})
print(f"gpu.sh: no usable GPU backend (rc {rc}); wrote {out}", file=sys.stderr)
EOF
  exit 1
fi

# 1. scaling benchmark on the GPU, f32 (the matvec/copy columns compare against a host NumPy copy)
# shellcheck disable=SC2086
"$PY" bench/engine.py --arch gpu --precision f32 --sizes $SIZES --budget "$BUDGET" \
  --json "$TMP/engine.json" 2>&1 | tee "$TMP/engine.log" >&2
BENCH_RC=${PIPESTATUS[0]}

# 2. one validation case on CUDA (results in a scratch folder, not ./results)
"$PY" -m validation "$CASE" --tier "$TIER" --arch gpu --precision "$VAL_PRECISION" --jobs 1 \
  --timeout "$VALIDATE_TIMEOUT" --results-dir "$TMP/results" 2>&1 | tee "$TMP/validate.log" >&2
VAL_RC=${PIPESTATUS[0]}

"$PY" - "$OUT" "$TMP" "$BENCH_RC" "$VAL_RC" "$CASE" "$TIER" "$VAL_PRECISION" "$BACKEND" <<'EOF'
import json, sys, time
from pathlib import Path

from taichi_isph.io import atomic_write_json

out, tmp, case, tier, prec = sys.argv[1], Path(sys.argv[2]), sys.argv[5], sys.argv[6], sys.argv[7]
bench_rc, val_rc = int(sys.argv[3]), int(sys.argv[4])

def load(p):
    try:
        return json.loads(Path(p).read_text())
    except (OSError, ValueError):
        return None

def tail(p, n=40):
    try:
        return Path(p).read_text().splitlines()[-n:]
    except OSError:
        return []

validation = load(tmp / "results" / case / f"{tier}.json")
atomic_write_json(out, {
    "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "device": (tmp / "gpu.txt").read_text().strip(),
    "backend": sys.argv[8],
    "engine": {"rc": bench_rc, "results": load(tmp / "engine.json"), "log_tail": tail(tmp / "engine.log")},
    "validation": {"case": case, "tier": tier, "arch": "gpu", "precision": prec, "rc": val_rc,
                   "passed": val_rc == 0, "results": validation, "log_tail": tail(tmp / "validate.log")},
})
print(f"gpu.sh: wrote {out} (engine rc {bench_rc}, validation {case}/{tier} rc {val_rc})", file=sys.stderr)
EOF
[ "$BENCH_RC" -eq 0 ] && [ "$VAL_RC" -eq 0 ]
