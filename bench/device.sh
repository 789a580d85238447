#!/usr/bin/env bash
# The prepared GPU check: on a machine with an NVIDIA GPU, build if needed, then run
# the sweep benchmarks on the GPU and the golden scenes on the GPU and on lavapipe, and write the
# timings and the cross-driver FLIP into OUT, all within 8 minutes.
#
#   bench/device.sh [OUT]          (OUT: $OUT when set, else bench/out/device)
#
# VKVOL_BENCH_GPU (default NVIDIA) is the runner's --device for "the GPU"; a dry run of the
# script's own logic on a machine without one: VKVOL_BENCH_GPU=llvmpipe bench/device.sh /tmp/dry
#
# Every step has a time limit taken from what is left of the 8 minutes; a step that fails or
# runs out of time is logged and the next one runs, so OUT always holds what was measured:
# device.log, devices.json, golden/golden.md (cross-driver FLIP and GPU times per scene),
# processes-gpu/, throughput-gpu/, throughput-lavapipe/ and gain-gpu/ (each a sweeps.md: one
# process against 64, throughput on the GPU and on lavapipe side by side, the Pareto gain on the
# GPU) and summary.md.
# Needs what `make` needs (the runner built, or cmake, ninja and the Debian -dev packages to
# build it) and a Python with the pipeline's requirements (.venv, else python3).
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-${OUT:-bench/out/device}}
mkdir -p "$out"
deadline=$((SECONDS + 480 - 15)) # 8 minutes, less a margin for the summary
runner=build/runner/vkvol-runner

log() { echo "[device.sh $(date +%T) +${SECONDS}s] $*" | tee -a "$out/device.log"; }

# step NAME LIMIT_S COMMAND...: run with the smaller of LIMIT_S and the time left.
step() {
  local name=$1 limit=$2
  shift 2
  local left=$((deadline - SECONDS))
  ((limit > left)) && limit=$left
  if ((limit < 20)); then
    log "skipped $name: out of time"
    return 1
  fi
  log "start $name (limit ${limit} s): $*"
  local status=0
  timeout --kill-after=5 "$limit" "$@" >"$out/$name.log" 2>&1 || status=$?
  if ((status == 0)); then
    log "done $name"
  else
    log "FAILED $name (exit $status; 124 = out of time): see $out/$name.log"
    tail -n 5 "$out/$name.log" | sed 's/^/    /' | tee -a "$out/device.log"
  fi
  return $status
}

python=.venv/bin/python
if ! "$python" -c "import vkvol" >/dev/null 2>&1; then
  python=python3
fi
export PYTHONPATH="$PWD/pipeline${PYTHONPATH:+:$PYTHONPATH}"
if ! "$python" -c "import numpy, OpenEXR, flip_evaluator, pydantic, rich, matplotlib, OpenImageIO" \
  >"$out/python.log" 2>&1; then
  log "no Python with the pipeline's requirements (.venv or python3): $(tail -n 1 "$out/python.log")"
  exit 2
fi

log "GPU: $(nvidia-smi -L 2>/dev/null | head -n 1 || echo 'nvidia-smi not found')"
if [[ ! -x $runner ]]; then
  step build 240 bash -c "cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release && cmake --build build" ||
    exit 3
fi
gpu=${VKVOL_BENCH_GPU:-NVIDIA} # the runner's --device: a name substring
step devices 30 "$runner" devices --json || exit 3
cp "$out/devices.log" "$out/devices.json"
if ! "$runner" devices --select "$gpu" >>"$out/device.log" 2>&1; then
  log "the runner sees no device '$gpu': $(cat "$out/devices.json")"
  exit 3
fi

# The quick parts first, the Pareto gain (fp64 references: about 1.5 min of numpy unless this
# checkout's bench/out/sweeps/gain/*-references came along) last, with what is left.
step golden 120 "$python" bench/golden.py --device-a "$gpu" --device-b llvmpipe --size 256 \
  --out "$out/golden"
step processes-gpu 90 "$python" bench/sweeps.py --device "$gpu" --only processes \
  --out "$out/processes-gpu"
step throughput-gpu 60 "$python" bench/sweeps.py --device "$gpu" --repeat 5 --only throughput \
  --out "$out/throughput-gpu"
step throughput-lavapipe 90 "$python" bench/sweeps.py --device llvmpipe --repeat 3 --only throughput \
  --out "$out/throughput-lavapipe"
mkdir -p "$out/gain-gpu/gain"
for cached in bench/out/sweeps/gain/*-references; do
  [[ -d $cached ]] && cp -rT "$cached" "$out/gain-gpu/gain/$(basename "$cached")"
done
step gain-gpu 400 "$python" bench/sweeps.py --device "$gpu" --repeat 5 --only gain \
  --out "$out/gain-gpu"

{
  echo "# bench/device.sh on $(nvidia-smi -L 2>/dev/null | head -n 1 || echo 'an unnamed GPU')"
  echo
  echo "Run $(date -u +%FT%TZ), ${SECONDS} s in all."
  for part in golden/golden.md processes-gpu/sweeps.md throughput-gpu/sweeps.md \
    throughput-lavapipe/sweeps.md gain-gpu/sweeps.md; do
    if [[ -f $out/$part ]]; then
      echo
      echo "## $part"
      echo
      cat "$out/$part"
    else
      echo
      echo "## $part: not measured (see device.log)"
    fi
  done
} >"$out/summary.md"
log "summary: $out/summary.md"
