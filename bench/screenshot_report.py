"""Screenshots of each section of a study report in a real browser (headless Chromium).

    python bench/screenshot_report.py DIR/report.html OUTDIR [--chromium PATH] [--width 1200]

The report is split at its section headings (``<h2 id=...>``); each section, with the
report's head (styles) and title, is written as its own page next to the report and rendered
by ``chromium --headless --screenshot``; the white space below the content is trimmed. One PNG
per section, ``OUTDIR/NN_<id>.png``, to be looked at before a report is called done.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile


def sections(text: str):
    head_end = text.index("<h2 ")
    head = text[:head_end]
    parts = re.split(r"(?=<h2 id=')", text[head_end:])
    for p in parts:
        m = re.match(r"<h2 id='([^']+)'", p)
        if m:
            yield m.group(1), head + p.replace("</body></html>", "") + "</body></html>"


def trim(path: str) -> None:
    import matplotlib.image as mpimg
    import numpy as np

    img = mpimg.imread(path)
    rows = np.where((img[..., :3] < 0.98).any(axis=(1, 2)))[0]
    if len(rows):
        mpimg.imsave(path, img[: min(len(img), rows[-1] + 20)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("report")
    ap.add_argument("out")
    ap.add_argument("--chromium", default=shutil.which("chromium") or shutil.which("chromium-browser") or "chromium")
    ap.add_argument("--width", type=int, default=1200)
    ap.add_argument("--height", type=int, default=6000)
    a = ap.parse_args(argv)
    if not os.path.exists(a.report):
        print(f"error: no report {a.report!r}", file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    with open(a.report, encoding="utf-8") as f:
        text = f.read()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (sid, page) in enumerate(sections(text)):
            src = os.path.join(tmp, f"{sid}.html")
            with open(src, "w", encoding="utf-8") as f:
                f.write(page)
            png = os.path.abspath(os.path.join(a.out, f"{i:02d}_{sid}.png"))
            subprocess.run([a.chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                            f"--window-size={a.width},{a.height}", f"--screenshot={png}", "file://" + src],
                           check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
            trim(png)
            print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
