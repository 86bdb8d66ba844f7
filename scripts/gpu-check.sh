#!/usr/bin/env bash
# The GPU check: builds shadel (unless SHADEL_BIN names a built binary) and runs
# benches/gpu_check.toml (every method at 1920×1080 and 1280×720: frame time, rays, memory and
# equal-time error) on the first GPU among the Vulkan devices, writing summary.json (one JSON
# file, the device named) and report.md into --out (default out/gpu-check). Meant to take at most
# 8 minutes on one recent NVIDIA GPU; it says so when it takes longer.
#
#   bash scripts/gpu-check.sh [--tiny] [--out DIR]
#
# --tiny: the suite's [quick] table on lavapipe (the CPU device), in well under a minute: what CI
# runs so that the check cannot rot. Without it, a machine with no GPU is refused: absolute
# milliseconds are quoted only from a GPU.
set -euo pipefail
cd "$(dirname "$0")/.."
tiny=0
out=out/gpu-check
while [ $# -gt 0 ]; do
  case "$1" in
    --tiny) tiny=1 ;;
    --out)
      [ $# -ge 2 ] || { echo "gpu-check: --out needs a folder" >&2; exit 2; }
      out="$2"; shift ;;
    -h | --help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "gpu-check: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done
bin="${SHADEL_BIN:-}"
if [ -z "$bin" ]; then
  [ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
  command -v cargo >/dev/null || bash scripts/setup.sh
  [ -x "$HOME/.cargo/bin/cargo" ] && export PATH="$HOME/.cargo/bin:$PATH"
  cargo build --release --locked -p shadel-tools
  bin=target/release/shadel
fi
[ -x "$bin" ] || { echo "gpu-check: $bin is not an executable" >&2; exit 2; }
args=()
if [ "$tiny" = 1 ]; then
  export SHADEL_DEVICE=llvmpipe
  args+=(--quick)
else
  # The first device of GPU type (`shadel info` lists them in the loader's order).
  gpu=$("$bin" info | awk '/^device [0-9]+:/ { sub(/^device [0-9]+: /, ""); name = $0 }
                          /^  type: (discrete|integrated|virtual)/ { print name; exit }')
  if [ -z "$gpu" ]; then
    echo "gpu-check: no GPU among the Vulkan devices (shadel info); --tiny runs the check on lavapipe" >&2
    exit 1
  fi
  export SHADEL_DEVICE="$gpu"
  echo "gpu-check: on $gpu"
fi
start=$(date +%s)
"$bin" bench benches/gpu_check.toml "${args[@]}" --out "$out"
took=$(($(date +%s) - start))
echo "gpu-check: $out/summary.json and $out/report.md in $took s"
if [ "$tiny" = 0 ] && [ "$took" -gt 480 ]; then
  echo "gpu-check: took $took s, more than the 8 minutes it is sized for" >&2
fi
