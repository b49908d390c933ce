"""Procedural textures and shipped photographs for the synthetic world.

Every texture is made from a seeded ``numpy.random.Generator``, so a scene's look is a pure function
of its seed. Photographs come only from files inside installed packages (scikit-image's and
matplotlib's sample images); nothing is downloaded.

Textures are uint8 RGB arrays ``[S, S, 3]``. Instance surfaces get *rich* textures: a base pattern,
random shapes, lines and printed words on top, so that local features (DISK, SIFT) have distinct
structure to match on every instance.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

_PHOTO_FILES = (
    ("skimage", "data/astronaut.png"),
    ("skimage", "data/chelsea.png"),
    ("skimage", "data/coffee.png"),
    ("skimage", "data/rocket.jpg"),
    ("skimage", "data/hubble_deep_field.jpg"),
    ("skimage", "data/motorcycle_left.png"),
    ("skimage", "data/retina.jpg"),
    ("skimage", "data/color.png"),
    ("skimage", "data/brick.png"),
    ("skimage", "data/grass.png"),
    ("skimage", "data/gravel.png"),
    ("skimage", "data/logo.png"),
    ("matplotlib", "mpl-data/sample_data/grace_hopper.jpg"),
    ("matplotlib", "mpl-data/sample_data/Minduka_Present_Blue_Pack.png"),
)

_WORDS = (
    "NAVIGATE", "GAUSS", "SPLAT", "HABITAT", "ROOM", "NORTH", "EXIT", "HOME", "ALPHA", "DELTA",
    "OMEGA", "KITCHEN", "STUDIO", "GARDEN", "OCEAN", "RIVER", "CANYON", "MOUNTAIN", "SUNSET",
    "1987", "42", "2026", "X-7", "B12", "NO. 9", "ZEBRA", "ORBIT", "PIXEL", "VECTOR", "LOTUS",
)

_FONTS = (
    cv2.FONT_HERSHEY_SIMPLEX, cv2.FONT_HERSHEY_DUPLEX, cv2.FONT_HERSHEY_COMPLEX,
    cv2.FONT_HERSHEY_TRIPLEX, cv2.FONT_HERSHEY_SCRIPT_SIMPLEX, cv2.FONT_HERSHEY_PLAIN,
)


@lru_cache(maxsize=None)
def _photo(index: int) -> np.ndarray:
    """One shipped photograph as RGB uint8 [H, W, 3]."""
    package, rel = _PHOTO_FILES[index]
    if package == "skimage":
        import skimage

        root = Path(skimage.__file__).parent
    else:
        import matplotlib

        root = Path(matplotlib.__file__).parent
    path = root / rel
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(f"sample image {path} is missing from the installed {package}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def photo_count() -> int:
    return len(_PHOTO_FILES)


def random_colour(rng: np.random.Generator, saturation=(0.2, 0.9), value=(0.3, 0.95)) -> np.ndarray:
    """An RGB float colour in [0, 1] drawn in HSV space."""
    hsv = np.array(
        [[[rng.uniform(0, 180), rng.uniform(*saturation) * 255, rng.uniform(*value) * 255]]],
        dtype=np.float32,
    ).astype(np.uint8)
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0].astype(np.float64) / 255.0


def value_noise(rng: np.random.Generator, size: int, octaves: int = 5, base_cells: int = 4) -> np.ndarray:
    """Multi-octave smooth noise in [0, 1], float32 [size, size]."""
    total = np.zeros((size, size), np.float32)
    weight_sum = 0.0
    for octave in range(octaves):
        cells = base_cells * 2**octave
        grid = rng.random((cells + 1, cells + 1)).astype(np.float32)
        grid[-1, :] = grid[0, :]  # tile seamlessly
        grid[:, -1] = grid[:, 0]
        layer = cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC)
        weight = 0.5**octave
        total += weight * layer
        weight_sum += weight
    total /= weight_sum
    return (total - total.min()) / max(float(np.ptp(total)), 1e-6)


def _two_tone(mask: np.ndarray, colour_a: np.ndarray, colour_b: np.ndarray) -> np.ndarray:
    mask = mask.astype(np.float32)[..., None]
    return mask * colour_a + (1.0 - mask) * colour_b  # [S, S, 3] float in [0, 1]


def pattern(rng: np.random.Generator, size: int, kind: str | None = None) -> np.ndarray:
    """A base pattern (float RGB in [0, 1], [size, size, 3]) of a named or random kind."""
    kinds = ("noise", "stripes", "checker", "wood", "weave", "dots", "tiles", "marble", "plaid")
    kind = kind or kinds[rng.integers(len(kinds))]
    a, b = random_colour(rng), random_colour(rng)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32) / size
    if kind == "noise":
        return _two_tone(value_noise(rng, size, base_cells=int(rng.integers(2, 8))), a, b)
    if kind == "stripes":
        angle = rng.uniform(0, np.pi)
        freq = rng.uniform(4, 20)
        coord = np.cos(angle) * xx + np.sin(angle) * yy
        return _two_tone((np.sin(2 * np.pi * freq * coord) > rng.uniform(-0.5, 0.5)), a, b)
    if kind == "checker":
        n = int(rng.integers(3, 14))
        return _two_tone(((xx * n).astype(int) + (yy * n).astype(int)) % 2 == 0, a, b)
    if kind == "wood":
        warp = value_noise(rng, size, base_cells=3)
        rings = np.sin(2 * np.pi * (rng.uniform(6, 18) * yy + 3.0 * warp))
        grain = value_noise(rng, size, octaves=3, base_cells=32)
        brown = np.array([rng.uniform(0.35, 0.7), rng.uniform(0.2, 0.45), rng.uniform(0.08, 0.25)])
        return np.clip(brown * (0.75 + 0.2 * rings[..., None] + 0.15 * grain[..., None]), 0, 1)
    if kind == "weave":
        n = rng.uniform(30, 80)
        weave = 0.5 + 0.25 * np.sin(2 * np.pi * n * xx) * np.sin(2 * np.pi * n * yy)
        return np.clip(_two_tone(value_noise(rng, size), a, b) * (0.7 + 0.5 * weave[..., None]), 0, 1)
    if kind == "dots":
        n = rng.uniform(5, 16)
        dist = np.hypot((xx * n) % 1 - 0.5, (yy * n) % 1 - 0.5)
        return _two_tone(dist < rng.uniform(0.15, 0.4), a, b)
    if kind == "tiles":
        n = int(rng.integers(3, 10))
        fx, fy = (xx * n) % 1, (yy * n) % 1
        grout = (fx < 0.06) | (fy < 0.06)
        tile_tint = value_noise(rng, size, octaves=1, base_cells=n)[..., None]
        base = a * (0.8 + 0.4 * tile_tint)
        return np.clip(np.where(grout[..., None], b * 0.5, base), 0, 1)
    if kind == "marble":
        veins = np.abs(np.sin(2 * np.pi * (xx * rng.uniform(1, 4) + 4.0 * value_noise(rng, size))))
        return _two_tone(veins**0.3, a * 0.3 + 0.7, b)
    if kind == "plaid":
        n = rng.uniform(4, 12)
        band_x = (np.sin(2 * np.pi * n * xx) > 0.3).astype(np.float32)
        band_y = (np.sin(2 * np.pi * n * yy) > 0.3).astype(np.float32)
        c = random_colour(rng)
        out = a * (1 - band_x[..., None]) + b * band_x[..., None]
        return np.clip(out * 0.6 + 0.4 * (c * band_y[..., None] + out * (1 - band_y[..., None])), 0, 1)
    raise ValueError(f"unknown texture pattern kind {kind!r}")


def photo_crop(rng: np.random.Generator, size: int, index: int | None = None) -> np.ndarray:
    """A random crop of a shipped photograph, float RGB [size, size, 3]."""
    image = _photo(int(rng.integers(photo_count())) if index is None else index)
    h, w = image.shape[:2]
    side = int(rng.uniform(0.45, 1.0) * min(h, w))
    y0 = int(rng.integers(0, h - side + 1))
    x0 = int(rng.integers(0, w - side + 1))
    crop = image[y0 : y0 + side, x0 : x0 + side]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return cv2.resize(crop, (size, size), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0


def decorate(rng: np.random.Generator, image: np.ndarray, amount: float = 1.0) -> np.ndarray:
    """Draw random shapes, lines and words on a float RGB image; returns a new image."""
    size = image.shape[0]
    canvas = np.ascontiguousarray((image * 255).astype(np.uint8))
    count = int(rng.poisson(6 * amount)) + 1
    for _ in range(count):
        colour = tuple(int(c) for c in (random_colour(rng, value=(0.05, 1.0)) * 255))
        kind = rng.integers(4)
        thickness = int(rng.integers(1, max(2, size // 48)))
        if kind == 0:
            centre = tuple(int(v) for v in rng.integers(0, size, 2))
            axes = tuple(int(v) for v in rng.integers(size // 32 + 1, size // 5, 2))
            cv2.ellipse(canvas, centre, axes, float(rng.uniform(0, 180)), 0, 360, colour,
                        -1 if rng.random() < 0.5 else thickness, cv2.LINE_AA)
        elif kind == 1:
            points = rng.integers(0, size, (int(rng.integers(3, 7)), 2)).astype(np.int32)
            cv2.polylines(canvas, [points], bool(rng.random() < 0.5), colour, thickness, cv2.LINE_AA)
        elif kind == 2:
            p0 = rng.integers(0, size, 2)
            p1 = p0 + rng.integers(size // 16 + 1, size // 4, 2)
            cv2.rectangle(canvas, tuple(int(v) for v in p0), tuple(int(v) for v in p1), colour,
                          -1 if rng.random() < 0.4 else thickness)
        else:
            word = _WORDS[int(rng.integers(len(_WORDS)))]
            scale = size / 256 * rng.uniform(0.5, 1.6)
            origin = (int(rng.integers(0, size * 3 // 4)), int(rng.integers(size // 8, size)))
            font = _FONTS[int(rng.integers(len(_FONTS)))]
            cv2.putText(canvas, word, origin, font, scale, colour, max(1, thickness), cv2.LINE_AA)
    return canvas.astype(np.float32) / 255.0


def to_uint8(image: np.ndarray) -> np.ndarray:
    return np.clip(image * 255.0 + 0.5, 0, 255).astype(np.uint8)


def plain_surface(rng: np.random.Generator, size: int, kind: str | None = None) -> np.ndarray:
    """A structural surface (wall, floor, ceiling, legs): a pattern with mild noise, uint8."""
    base = pattern(rng, size, kind)
    grain = value_noise(rng, size, octaves=4, base_cells=16)[..., None]
    return to_uint8(np.clip(base * (0.85 + 0.3 * grain), 0, 1))


def rich_surface(rng: np.random.Generator, size: int, photo_probability: float = 0.35) -> np.ndarray:
    """A distinctive instance surface: a pattern or a photo crop, decorated, uint8."""
    if rng.random() < photo_probability:
        base = photo_crop(rng, size)
    else:
        base = pattern(rng, size)
    return to_uint8(decorate(rng, base))


def screen_image(rng: np.random.Generator, size: int) -> np.ndarray:
    """What a TV or monitor shows: a photograph with a printed caption, uint8."""
    return to_uint8(decorate(rng, photo_crop(rng, size), amount=0.4))


def foliage(rng: np.random.Generator, size: int) -> np.ndarray:
    """Leafy greens with dark veins, uint8."""
    green = np.array([rng.uniform(0.1, 0.35), rng.uniform(0.35, 0.75), rng.uniform(0.05, 0.3)])
    noise = value_noise(rng, size, octaves=5, base_cells=8)[..., None]
    canvas = np.clip(green * (0.5 + 0.9 * noise), 0, 1)
    canvas = np.ascontiguousarray((canvas * 255).astype(np.uint8))
    for _ in range(int(rng.integers(30, 70))):
        centre = tuple(int(v) for v in rng.integers(0, size, 2))
        axes = (int(rng.integers(size // 40 + 2, size // 10)), int(rng.integers(2, size // 40 + 3)))
        shade = tuple(int(c * 255) for c in np.clip(green * rng.uniform(0.4, 1.5), 0, 1))
        cv2.ellipse(canvas, centre, axes, float(rng.uniform(0, 180)), 0, 360, shade, -1, cv2.LINE_AA)
    return canvas
