#!/usr/bin/env bash
# The prepared GPU check: on a machine with an NVIDIA GPU, run the sweep benchmarks on the GPU and
# the golden scenes across drivers, and write the timings and the cross-driver FLIP into OUT, all
# within 8 minutes.
#
#   bench/device.sh [--bundle BUNDLE] [OUT]      (OUT: $OUT when set, else bench/out/device)
#
# With --bundle (a dist/vkvol-bundle-*.tar.xz, or the folder it unpacks to) nothing needs to be
# installed or built: the bundle's runner, Vulkan loader and Python packages run on the
# machine's CPython 3.12 (docs/bundle.md has the exact call and what it carries). Without it,
# the checkout's build is used (built here when missing, which needs cmake, ninja and the Debian
# -dev packages) with a Python that has the pipeline's requirements (.venv, else python3).
#
# The loader is pointed at the NVIDIA driver (VK_DRIVER_FILES, unless already set): its ICD file
# where the driver installed one, else one written into OUT naming libGLX_nvidia.so.0, plus
# lavapipe's where Mesa is installed. With lavapipe, golden/ holds golden.md: every example scene
# on both drivers and their FLIP. Without it (the GPU machines have no Mesa), golden/ holds the
# FLIP of the GPU's renders of scenes/cases against their goldens, rendered on lavapipe.
#
# VKVOL_BENCH_GPU (default NVIDIA) is the runner's --device for "the GPU"; a dry run of the
# script's own logic on a machine without one: VKVOL_BENCH_GPU=llvmpipe bench/device.sh /tmp/dry
# (VKVOL_BENCH_LAVAPIPE=0 as well takes the path of a machine without Mesa).
#
# Every step has a time limit taken from what is left of the 8 minutes; a step that fails or
# runs out of time is logged and the next one runs, so OUT always holds what was measured:
# device.log, devices.json, golden/, processes-gpu/, throughput-gpu/, throughput-lavapipe/ (with
# lavapipe) and gain-gpu/ (each a sweeps.md: one process against 64, throughput, the Pareto gain
# on the GPU) and summary.md.
set -uo pipefail
cd "$(dirname "$0")/.."
bundle=
if [[ ${1:-} == --bundle ]]; then
  bundle=${2:?--bundle needs a bundle archive or folder}
  shift 2
fi
out=${1:-${OUT:-bench/out/device}}
mkdir -p "$out"
out=$(cd "$out" && pwd)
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

if [[ -n $bundle ]]; then
  if [[ -f $bundle ]]; then
    rm -rf "$out/bundle" && mkdir -p "$out/bundle"
    # tar needs the xz program for .tar.xz; Python's tarfile reads it with its own lzma.
    if ! tar -C "$out/bundle" -xf "$bundle" 2>"$out/unpack.log" &&
      ! "${VKVOL_PYTHON:-python3}" -c 'import sys, tarfile
tarfile.open(sys.argv[1]).extractall(sys.argv[2], filter="data")' "$bundle" "$out/bundle" \
        2>>"$out/unpack.log"; then
      log "cannot unpack the bundle $bundle: $(tail -n 1 "$out/unpack.log")"
      exit 2
    fi
    bundle=$(echo "$out"/bundle/vkvol-*-linux-x86_64)
  fi
  if [[ ! -x $bundle/vkvol ]]; then
    log "$bundle: not a vkvol bundle (no vkvol entry script in it)"
    exit 2
  fi
  bundle=$(cd "$bundle" && pwd)
  runner=$bundle/bin/vkvol-runner
  python=("$bundle/vkvol" --python) # the bench scripts with the bundle's packages
  vkvol=("$bundle/vkvol")
  # The first call unpacks the wheels (a few seconds).
  if ! "${vkvol[@]}" --version >"$out/python.log" 2>&1; then
    log "the bundle cannot run here: $(tail -n 1 "$out/python.log")"
    exit 2
  fi
else
  python=(.venv/bin/python)
  if ! "${python[@]}" -c "import vkvol" >/dev/null 2>&1; then
    python=(python3)
  fi
  vkvol=("${python[@]}" -m vkvol)
  export PYTHONPATH="$PWD/pipeline${PYTHONPATH:+:$PYTHONPATH}"
  if ! "${python[@]}" -c "import numpy, OpenEXR, flip_evaluator, pydantic, rich, matplotlib, OpenImageIO" \
    >"$out/python.log" 2>&1; then
    log "no Python with the pipeline's requirements (.venv or python3): $(tail -n 1 "$out/python.log")"
    exit 2
  fi
fi
[[ $runner == /* ]] || runner=$PWD/$runner
export VKVOL_RUNNER=$runner

# The Vulkan drivers: the NVIDIA driver's ICD file, else one naming its library, and lavapipe's.
lavapipe=
for icd in /usr/share/vulkan/icd.d/lvp_icd*.json; do
  [[ -f $icd && ${VKVOL_BENCH_LAVAPIPE:-1} != 0 ]] && lavapipe=$icd && break
done
if [[ -z ${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-} ]]; then
  nvidia=
  for icd in /usr/share/vulkan/icd.d/nvidia_icd*.json /etc/vulkan/icd.d/nvidia_icd*.json \
    /usr/local/share/vulkan/icd.d/nvidia_icd*.json; do
    [[ -f $icd ]] && nvidia=$icd && break
  done
  if [[ -z $nvidia ]] && /sbin/ldconfig -p 2>/dev/null | grep -q 'libGLX_nvidia\.so\.0 '; then
    nvidia=$out/nvidia_icd.json
    printf '{"file_format_version": "1.0.0", "ICD": {"library_path": "libGLX_nvidia.so.0", "api_version": "1.3.0"}}\n' \
      >"$nvidia"
  fi
  drivers=$nvidia${lavapipe:+${nvidia:+:}$lavapipe}
  if [[ -n $drivers ]]; then
    export VK_DRIVER_FILES=$drivers
  fi
fi
log "VK_DRIVER_FILES=${VK_DRIVER_FILES:-${VK_ICD_FILENAMES:-(the loader searches its default folders)}}"

log "GPU: $(nvidia-smi -L 2>/dev/null | head -n 1 || echo 'nvidia-smi not found')"
if [[ -z $bundle && ! -x $runner ]]; then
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

# The quick parts first, the Pareto gain last, with what is left. Its fp64 references need numba
# (about 1.5 min where the Python has it); the bundle has none, so from a bundle the step runs
# only where this checkout's bench/out/sweeps/gain/*-references came along (docs/bundle.md).
if [[ -n $lavapipe ]]; then
  step golden 120 "${python[@]}" bench/golden.py --device-a "$gpu" --device-b llvmpipe --size 256 \
    --out "$out/golden"
else
  log "no lavapipe here (the bundle carries no Mesa): the GPU's renders of scenes/cases are" \
    "compared with their goldens, rendered on lavapipe"
  mkdir -p "$out/golden"
  step golden 120 "${vkvol[@]}" validate scenes/cases --device "$gpu" --no-validation-layers \
    --json "$out/golden/validate.json" --out "$out/golden/review"
  "${python[@]}" bench/golden.py --device-a "$gpu" --from-validate "$out/golden/validate.json" \
    --out "$out/golden" >>"$out/golden.log" 2>&1
fi
step processes-gpu 90 "${python[@]}" bench/sweeps.py --device "$gpu" --only processes \
  --out "$out/processes-gpu"
step throughput-gpu 60 "${python[@]}" bench/sweeps.py --device "$gpu" --repeat 5 --only throughput \
  --out "$out/throughput-gpu"
if [[ -n $lavapipe ]]; then
  step throughput-lavapipe 90 "${python[@]}" bench/sweeps.py --device llvmpipe --repeat 3 \
    --only throughput --out "$out/throughput-lavapipe"
fi
mkdir -p "$out/gain-gpu/gain"
for cached in bench/out/sweeps/gain/*-references; do
  [[ -d $cached ]] && cp -rT "$cached" "$out/gain-gpu/gain/$(basename "$cached")"
done
step gain-gpu 400 "${python[@]}" bench/sweeps.py --device "$gpu" --repeat 5 --only gain \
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
