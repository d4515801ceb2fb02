"""Screenshot a scene.html in headless Chromium at a given animation time (docs/img figures).

    python tools/scene_screenshot.py RESULTS/scene.html OUT.png [--t 1.0] [--size 800x500]
"""

from __future__ import annotations

import argparse
import io
import tempfile
from pathlib import Path

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--no-first-run"]


def shoot(scene: Path, out: Path, t: float = 0.0, size=(800, 500)) -> Path:
    from PIL import Image
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
        ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                                                   viewport={"width": size[0], "height": size[1]})
        try:
            page = ctx.new_page()
            page.goto(Path(scene).resolve().as_uri())
            page.wait_for_function("window.viewer && window.viewer.animator && window.viewer.animator.duration > 0",
                                   timeout=120000)
            page.evaluate(f"(() => {{ const a = window.viewer.animator; a.pause(); a.seek({t}); }})()")
            page.wait_for_timeout(1500)
            png = page.screenshot()
        finally:
            ctx.close()
    img = Image.open(io.BytesIO(png)).convert("RGB")
    img = img.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
    img.save(out, optimize=True)
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", type=Path, help="scene.html")
    ap.add_argument("out", type=Path, help="PNG to write")
    ap.add_argument("--t", type=float, default=0.0, help="animation time [s]")
    ap.add_argument("--size", default="800x500", help="viewport WIDTHxHEIGHT [px]")
    a = ap.parse_args()
    w, h = (int(x) for x in a.size.split("x"))
    print(shoot(a.scene, a.out, a.t, (w, h)))
