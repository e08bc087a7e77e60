"""The committed arena textures under scenes/textures (made by scripts/make_textures.py)."""

import hashlib
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

Image = pytest.importorskip("PIL.Image")

REPO = Path(__file__).resolve().parent.parent
TEX = REPO / "soiam_jax" / "scenes" / "textures"
SCRIPT = REPO / "scripts" / "make_textures.py"


def _listed() -> list[str]:
    text = (TEX / "SOURCES.md").read_text(encoding="utf-8")
    return re.findall(r"^\|\s*`([\w.-]+\.png)`\s*\|", text, flags=re.M)


def _pixels(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im)


def test_sources_lists_exactly_the_pngs():
    listed = _listed()
    assert listed, "SOURCES.md lists no PNG"
    assert len(listed) == len(set(listed))
    on_disk = sorted(p.name for p in TEX.glob("*.png"))
    assert sorted(listed) == on_disk
    assert sum(n.startswith("photo_") for n in listed) >= 8
    assert {f"digit_{d}.png" for d in range(1, 5)} <= set(listed)
    # every row names a source and a licence
    text = (TEX / "SOURCES.md").read_text(encoding="utf-8")
    for name in listed:
        row = next(r for r in text.splitlines() if f"`{name}`" in r)
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 3 and all(cells), row


@pytest.mark.parametrize("name", _listed())
def test_png_is_128_gray_8bit_and_not_constant(name):
    path = TEX / name
    assert path.is_file(), path
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.mode == "L"  # 8-bit grayscale
        assert im.size == (128, 128)
    px = _pixels(path)
    assert px.dtype == np.uint8 and px.shape == (128, 128)
    assert px.std() > 10, f"{name} is (nearly) constant: std {px.std():.2f}"


def test_total_size_small():
    total = sum((TEX / n).stat().st_size for n in _listed())
    assert total < 400_000, total


def test_digits_are_dark_on_light_and_differ():
    digits = [_pixels(TEX / f"digit_{d}.png").astype(np.int16) for d in range(1, 5)]
    for d, px in zip(range(1, 5), digits):
        assert np.median(px) > 200, f"digit_{d}: background not light"
        assert px.min() < 50, f"digit_{d}: no dark ink"
        assert 0.05 < (px < 128).mean() < 0.5, f"digit_{d}: ink coverage off"
    for i in range(4):
        for j in range(i + 1, 4):
            diff = np.abs(digits[i] - digits[j])
            assert (diff > 100).mean() > 0.03, f"digit_{i + 1} ~ digit_{j + 1}"


def test_script_reproduces_committed_files(tmp_path):
    pytest.importorskip("skimage")
    out = tmp_path / "tex"
    res = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "SOURCES.md" in res.stdout
    made = sorted(p.name for p in out.glob("*.png"))
    assert made == sorted(_listed())
    # Pixels, not bytes: another zlib build behind Pillow may encode the same image differently.
    pixel_diff = [name for name in made if not np.array_equal(_pixels(out / name), _pixels(TEX / name))]
    assert not pixel_diff, f"pixels differ from the committed files: {pixel_diff}"


def test_script_is_deterministic(tmp_path):
    pytest.importorskip("skimage")
    digests = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        subprocess.run([sys.executable, str(SCRIPT), "--out", str(out)],
                       check=True, capture_output=True, timeout=120)
        digests.append({p.name: hashlib.sha256(p.read_bytes()).hexdigest()
                        for p in sorted(out.iterdir())})
    assert digests[0] == digests[1]
