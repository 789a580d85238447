#!/usr/bin/env bash
# Renders every example scene (scenes/*.toml, scenes/analytic/*.toml, bench/scenes/*.toml) into
# OUT/<path with / as _>/, for comparing two versions of vkvol with scripts/compare_renders.py:
#   scripts/render_examples.sh /tmp/before   (on the old checkout)
#   scripts/render_examples.sh /tmp/after    (on the new one)
#   .venv/bin/python scripts/compare_renders.py /tmp/before /tmp/after
set -euo pipefail
out=${1:?usage: scripts/render_examples.sh OUT}
cd "$(dirname "$0")/.."
status=0
for scene in scenes/*.toml scenes/analytic/*.toml bench/scenes/*.toml; do
  name=$(echo "${scene%.toml}" | tr '/' '_')
  if ! .venv/bin/vkvol render "$scene" --out "$out/$name" >"$out.$name.log" 2>&1; then
    echo "failed: $scene (see $out.$name.log)" >&2
    status=1
  fi
done
exit $status
