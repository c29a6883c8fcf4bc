#!/usr/bin/env bash
# Opens a report's page and every figure in headless Chromium (Debian's `chromium`, installed
# when missing) and saves screenshots under DIR/screenshots/; fails if one is blank, or if a
# curves figure lacks the first method's colour.
#   bash tools/screenshot-report.sh experiments/reproduce-quick/report
set -euo pipefail
dir=${1:?usage: tools/screenshot-report.sh REPORT_DIR}
bash "$(dirname "$0")/../scripts/install-deps.sh" test chromium python3-pil
mkdir -p "$dir/screenshots"
for page in "$dir"/index.html "$dir"/*.svg; do
  name=$(basename "${page%.*}")
  png="$dir/screenshots/$name.png"
  size=$(/usr/bin/python3 -c "import re,sys; t=open(sys.argv[1]).read(400); m=re.search(r'width=\"(\d+)\" height=\"(\d+)\"', t); print(f'{m[1]},{m[2]}' if m else '1400,2400')" "$page")
  # --no-sandbox: Chromium refuses to run as root otherwise (CI runs as root).
  chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size="$size" \
    --screenshot="$png" "file://$(realpath "$page")" > /dev/null 2>&1
  /usr/bin/python3 - "$png" "$name" <<'PY'
import sys
from PIL import Image
path = sys.argv[1]
image = Image.open(path).convert("RGB")
pixels = list(image.getdata())
counts = {}
for p in pixels:
    counts[p] = counts.get(p, 0) + 1
background = max(counts.values()) / len(pixels)
# The first method's colour in tools/report.py, within antialiasing distance.
curve = sum(n for (r, g, b), n in counts.items() if abs(r - 0x1f) + abs(g - 0x4f) + abs(b - 0xbf) < 60)
print(f"{path}: {image.width}x{image.height}, {100 * (1 - background):.1f}% drawn, {len(counts)} colours, {curve} curve pixels")
curves_expected = sys.argv[2].startswith(("curves-", "ablation-"))
if background > 0.985 or (curves_expected and curve == 0):
    sys.exit(f"{path}: the screenshot looks blank or has no curve")
PY
done
