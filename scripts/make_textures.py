"""Make the small grayscale PNG textures used by the arenas under ``scenes/``.

Two kinds of texture, all 128x128, 8-bit grayscale ("L") PNG:

* ``photo_<name>.png`` -- real photographs taken from the sample images bundled
  inside the scikit-image wheel (``skimage.data``; they load with no network),
  converted to grayscale, centre-cropped to a square and resized to 128x128.
* ``digit_1.png`` ... ``digit_4.png`` -- a large dark digit on a light
  background, standing for the blocks "1" to "4" of the paper's Fig. 16. The
  digits are drawn as thick strokes with Pillow's ImageDraw (no font file, so
  no FreeType version enters the output), at 4x size and box-filtered down.

Plain-coloured walls need no texture: their colour comes from the MJCF material.

The output is deterministic: the same bytes on every run with the same Pillow
(all image arithmetic is Pillow's fixed-point 8-bit code; PNGs are written with
a fixed compression level and no metadata). ``SOURCES.md`` is written next to the
PNGs and names the source and licence of every file.

Needs scikit-image (image data) and Pillow (image processing, PNG writing)::

    python scripts/make_textures.py            # writes scenes/textures/
    python scripts/make_textures.py --out DIR
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import PIL
from PIL import Image, ImageDraw

SIZE = 128
REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "soiam_jax" / "scenes" / "textures"

# name in skimage.data -> licence / provenance, copied from that function's
# docstring in scikit-image 0.26.0 (skimage/data/README.txt states no licences;
# the docstrings do).
PHOTOS: dict[str, str] = {
    "camera": 'No copyright restrictions. CC0 by the photographer (Lav Varshney).',
    "astronaut": (
        "Photograph of Eileen Collins, downloaded from the NASA Great Images database "
        "<https://flic.kr/p/r9qvLn>. No known copyright restrictions, released into the "
        "public domain."
    ),
    "coffee": (
        "Courtesy of Pikolo Espresso Bar. No copyright restrictions. CC0 by the "
        "photographer (Rachel Michetti)."
    ),
    "chelsea": "No copyright restrictions. CC0 by the photographer (Stefan van der Walt).",
    "rocket": (
        "Launch photo of DSCOVR on Falcon 9, downloaded from SpaceX Photos "
        "<https://www.flickr.com/photos/spacexphotos/16511594820/>. Captured by SpaceX "
        "and released in the public domain."
    ),
    "brick": (
        "Downloaded from CC0Textures <https://cc0textures.com/view.php?tex=Bricks25> and "
        "licensed under the Creative Commons CC0 License."
    ),
    "grass": (
        "Downloaded from DeviantArt "
        "<https://www.deviantart.com/linolafett/art/Grass-01-434853879> and licensed "
        "under the Creative Commons CC0 License."
    ),
    "gravel": (
        "Downloaded from CC0Textures <https://cc0textures.com/view.php?tex=Gravel04> and "
        "licensed under the Creative Commons CC0 License."
    ),
    "coins": (
        "Greek coins from Pompeii, downloaded from the Brooklyn Museum Collection "
        "<https://www.brooklynmuseum.org/opencollection/archives/image/51611>. "
        "No known copyright restrictions."
    ),
    "hubble_deep_field": (
        "Hubble eXtreme Deep Field, downloaded from HubbleSite "
        "<http://hubblesite.org/newscenter/archive/releases/2012/37/image/a/>. Captured by "
        "NASA and may be freely used in the public domain "
        "<http://www.nasa.gov/audience/formedia/features/MP_Photo_Guidelines.html>."
    ),
    "immunohistochemistry": (
        "IHC staining of colonic glands, acquired at the Center for Microscopy And "
        "Molecular Imaging (CMMI). No known copyright restrictions."
    ),
}
# (skimage.data.clock() is also public domain but its centre crop is a featureless
# blur; moon() and page() state no licence, so they are not used.)

BACKGROUND = 232  # light paper
INK = 24  # dark digit
SUPER = 4  # supersampling factor for the digit strokes
STROKE = 56  # stroke width at the supersampled size (14 px at 128x128)


# --------------------------------------------------------------------------- photos


def _to_gray_u8(arr: np.ndarray) -> Image.Image:
    """A uint8 gray or RGB(A) array as a Pillow "L" image (ITU-R 601 luma)."""
    arr = np.asarray(arr)
    if arr.dtype != np.uint8:
        raise TypeError(f"expected uint8 image, got {arr.dtype}")
    if arr.ndim == 2:
        return Image.fromarray(arr).convert("L")
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        return Image.fromarray(np.ascontiguousarray(arr[..., :3])).convert("L")
    raise ValueError(f"unsupported image shape {arr.shape}")


def _square_128(img: Image.Image) -> Image.Image:
    """Centre-crop to a square, then resize to SIZE x SIZE (Lanczos, 8-bit)."""
    w, h = img.size
    s = min(w, h)
    left, top = (w - s) // 2, (h - s) // 2
    img = img.crop((left, top, left + s, top + s))
    return img.resize((SIZE, SIZE), Image.Resampling.LANCZOS)


def photo_texture(name: str) -> Image.Image:
    import skimage.data

    return _square_128(_to_gray_u8(getattr(skimage.data, name)()))


# --------------------------------------------------------------------------- digits


def _polyline(draw: ImageDraw.ImageDraw, pts, w: int = STROKE) -> None:
    """A thick polyline with round ends and joints."""
    draw.line(pts, fill=INK, width=w)
    for x, y in pts:
        draw.ellipse((x - w / 2, y - w / 2, x + w / 2, y + w / 2), fill=INK)


def _arc(draw: ImageDraw.ImageDraw, cx, cy, r, start, end, w: int = STROKE):
    """A thick arc centred on radius r, angles in degrees clockwise from 3 o'clock
    (image y points down). Round ends. Returns the two end points."""
    R = r + w / 2
    draw.arc((cx - R, cy - R, cx + R, cy + R), start, end, fill=INK, width=w)
    ends = []
    for a in (start, end):
        x, y = cx + r * math.cos(math.radians(a)), cy + r * math.sin(math.radians(a))
        draw.ellipse((x - w / 2, y - w / 2, x + w / 2, y + w / 2), fill=INK)
        ends.append((x, y))
    return ends


def digit_texture(d: int) -> Image.Image:
    """A large dark digit ``d`` (1..4) on a light background, 128x128 "L"."""
    n = SIZE * SUPER  # 512: digit spans y 72..440, x ~136..392
    img = Image.new("L", (n, n), BACKGROUND)
    dr = ImageDraw.Draw(img)
    if d == 1:
        _polyline(dr, [(180, 150), (272, 72), (272, 440)])
        _polyline(dr, [(176, 440), (368, 440)])
    elif d == 2:
        # top bowl from 9 o'clock over the top to ~40 deg past 3 o'clock, then a
        # diagonal down to the bottom-left corner and the base line.
        _, (ex, ey) = _arc(dr, 256, 172, 100, 180, 400)
        _polyline(dr, [(ex, ey), (152, 440), (368, 440)])
    elif d == 3:
        _arc(dr, 256, 162, 86, 200, 450)  # upper bowl, ends at its bottom (256, 248)
        _arc(dr, 256, 346, 98, 270, 520)  # lower bowl, starts at its top (256, 248)
    elif d == 4:
        _polyline(dr, [(316, 440), (316, 72), (136, 332), (392, 332)])
    else:
        raise ValueError(f"digit must be 1..4, got {d}")
    return img.resize((SIZE, SIZE), Image.Resampling.BOX)


# --------------------------------------------------------------------------- output


def _save_png(img: Image.Image, path: Path) -> None:
    assert img.mode == "L" and img.size == (SIZE, SIZE), (img.mode, img.size)
    # Fixed compression, no optimize pass and no metadata chunks: same bytes each run.
    img.save(path, format="PNG", compress_level=9, optimize=False)


def _sources_md(entries: list[tuple[str, str, str]], skimage_version: str) -> str:
    lines = [
        "# Texture sources",
        "",
        "Written by `scripts/make_textures.py` (do not edit by hand; rerun the script).",
        f"Made with scikit-image {skimage_version} and Pillow {PIL.__version__}.",
        "Every file is 128x128 8-bit grayscale PNG. Photographs: grayscale (ITU-R 601 luma),",
        "centre-cropped to a square, resized with Lanczos. Licences are copied from the",
        "docstrings of the `skimage.data` functions (the wheel's `skimage/data/README.txt`",
        "states none; scikit-image's own code is BSD-3-Clause).",
        "",
        "| file | source | licence |",
        "|---|---|---|",
    ]
    for fname, src, lic in entries:
        lines.append(f"| `{fname}` | {src} | {lic} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT,
                    help="output folder (default: soiam_jax/scenes/textures in the repository)")
    args = ap.parse_args(argv)

    import skimage

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    entries: list[tuple[str, str, str]] = []

    for name, lic in PHOTOS.items():
        fname = f"photo_{name}.png"
        _save_png(photo_texture(name), out / fname)
        entries.append((fname, f"`skimage.data.{name}()`, scikit-image {skimage.__version__}", lic))
    for d in range(1, 5):
        fname = f"digit_{d}.png"
        _save_png(digit_texture(d), out / fname)
        entries.append((
            fname,
            f'digit "{d}" (paper Fig. 16 block) drawn as strokes by `scripts/make_textures.py` '
            "with Pillow ImageDraw; no external image or font",
            "Part of this project (MIT).",
        ))

    for fname, _, _ in entries:
        p = out / fname
        print(f"wrote {p} ({p.stat().st_size} bytes)")
    md = out / "SOURCES.md"
    md.write_text(_sources_md(entries, skimage.__version__), encoding="utf-8")
    print(f"wrote {md}")
    total = sum((out / f).stat().st_size for f, _, _ in entries)
    print(f"{len(entries)} PNGs, {total} bytes in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
