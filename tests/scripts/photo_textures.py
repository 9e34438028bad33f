#!/usr/bin/env python3
"""Ground texture images from real photographs, for `vtm-experiment --appearance`.

scikit-image ships two CC0 photographs, `skimage.data.grass()` and
`skimage.data.gravel()` (512 x 512, grey). This script tints each with the
mean colour of its surface in the renderer's built-in look, keeping the
photograph's light and shade, halves it to 256 x 256 and writes PNGs beside
tests/worlds/looks/photo.toml, the look file that names them.

    python3 -m venv /tmp/skv && /tmp/skv/bin/pip install scikit-image pooch
    /tmp/skv/bin/python tests/scripts/photo_textures.py
"""

import pathlib

import numpy as np
import skimage.data
import skimage.io
import skimage.transform

# Mean grass and gravel colours of the built-in look (vtm_world's
# DEFAULT_GRASS_RGB, DEFAULT_GRAVEL_RGB).
GRASS_RGB = np.array([0x46, 0x78, 0x2E], dtype=float)
GRAVEL_RGB = np.array([0xA8, 0x98, 0x7C], dtype=float)

OUT = pathlib.Path(__file__).resolve().parents[1] / "worlds" / "looks"


def tinted(grey: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """`rgb` times the photograph's brightness relative to its mean."""
    small = skimage.transform.resize(grey.astype(float), (256, 256), anti_aliasing=True)
    rel = small / small.mean()
    return np.clip(rel[..., None] * rgb[None, None, :], 0, 255).astype(np.uint8)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    for name, photo, rgb in [
        ("grass-photo.png", skimage.data.grass(), GRASS_RGB),
        ("gravel-photo.png", skimage.data.gravel(), GRAVEL_RGB),
    ]:
        img = tinted(photo, rgb)
        skimage.io.imsave(OUT / name, img, check_contrast=False)
        print(f"{OUT / name}: mean {img.reshape(-1, 3).mean(0).round(1)}, sd {img.reshape(-1, 3).std(0).round(1)}")


if __name__ == "__main__":
    main()
