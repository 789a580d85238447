"""A page as a real browser shows it: Debian's chromium, headless, loads the page in a frame of
a harness page beside it, waits for every image, and reports what it shows (the images with
whether each decoded and its size, the review sections' statuses, the summary and the text)."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

__all__ = ["page_report"]

_HARNESS = """<!doctype html><html><body>
<pre id="result"></pre>
<script>
// The frame is made here with its listener in place before its source is set: a frame in the
// markup can finish loading a small local page before a script after it listens, and then no
// report would come.
const frame = document.createElement("iframe");
frame.style.width = "1600px";
frame.style.height = "1200px";
frame.addEventListener("load", () => {{
  const page = frame.contentDocument;
  const images = [...page.images];
  Promise.all(images.map(i => i.decode().then(() => true, () => false))).then(decoded => {{
    const report = {{
      summary: (page.getElementById("summary") || {{textContent: ""}}).textContent,
      sections: [...page.querySelectorAll("section.case")].map(s => s.dataset.status),
      images: images.map((i, n) => ({{src: i.getAttribute("src"), loaded: decoded[n],
                                      width: i.naturalWidth, height: i.naturalHeight}})),
      text: page.body.innerText,
    }};
    const marker = "VKVOL" + "-REPORT";  // split, so that the script's own text never matches
    document.getElementById("result").textContent =
      marker + ":" + JSON.stringify(report) + ":END-" + marker;
  }});
}});
frame.src = "{page}";
document.body.prepend(frame);
</script></body></html>
"""


def page_report(page: Path, timeout_s: float = 60.0) -> dict[str, Any]:
    """What chromium shows of `page` (a file beside which the harness is written and removed)."""
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        raise AssertionError("chromium is installed by scripts/setup.sh")
    harness = page.parent / ".browser-harness.html"
    harness.write_text(_HARNESS.format(page=page.name), encoding="utf-8")
    try:
        with tempfile.TemporaryDirectory(prefix="vkvol-chromium-") as profile:
            done = subprocess.run(
                [browser, "--headless=new", "--no-sandbox", "--disable-gpu",
                 "--allow-file-access-from-files", f"--user-data-dir={profile}",
                 "--virtual-time-budget=20000", "--dump-dom", harness.as_uri()],
                capture_output=True, text=True, timeout=timeout_s, check=False,
            )  # fmt: skip
    finally:
        harness.unlink(missing_ok=True)
    found = re.search(r"VKVOL-REPORT:(.*?):END-VKVOL-REPORT", done.stdout, re.DOTALL)
    if found is None:
        raise AssertionError(f"chromium showed no report (exit {done.returncode}): {done.stderr}")
    return json.loads(html.unescape(found.group(1)))
