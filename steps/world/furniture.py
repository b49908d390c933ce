"""Shape families of the six IIN goal categories and of non-goal clutter.

Each builder takes a seeded generator and returns an :class:`ObjectModel` in its local frame: the
object stands on y = 0, is centred on x = z = 0 and faces +z (its back is at -z). Instances of one
category share a shape family but draw their own sizes, proportions and textures; the scene makes
exact copies (the chairs of a set, twin beds, paired plants) by placing one model several times.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import cv2
import numpy as np

from . import textures as tex
from .mesh import Primitive, bounds_of, box, ellipsoid, frustum

CLUTTER_CATEGORIES = ("table", "desk", "cabinet", "shelf", "rug", "picture", "lamp", "vase", "box", "book", "bottle",
                      "bowl", "basket", "bin", "cushion", "pillow", "laptop", "keyboard")

RICH_TEXTURE = 512  # pixels, surfaces that make an instance recognisable
PLAIN_TEXTURE = 256  # pixels, legs, frames and other secondary parts
SMALL_TEXTURE = 128  # pixels, small clutter


@dataclass
class ObjectModel:
    category: str
    raw_label: str  # the annotation label written to .semantic.txt
    parts: list[Primitive]
    textures: list[np.ndarray]  # uint8 [S, S, 3] each; Primitive.material indexes this list
    placement: str  # "wall" (back against a wall), "free", "floor_flat", "wall_mount", "support" or "top"
    support_height: float = 0.0  # for tables/cabinets: height of the top other objects stand on
    mount_height: tuple[float, float] = (0.0, 0.0)  # for wall-mounted objects: bottom height range
    extras: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Centre the footprint on the origin so that placement can reason with width and depth.
        low, high = bounds_of(self.parts)
        shift = np.array([(low[0] + high[0]) / 2, 0.0, (low[2] + high[2]) / 2], np.float32)
        for p in self.parts:
            p.positions = p.positions - shift
        # Faces looking straight down from the object's base (onto the floor or a support) are
        # never seen; they are dropped so that the surface area is that of the visible shell.
        if self.placement != "wall_mount":
            for p in self.parts:
                tri = p.positions[p.indices.astype(np.int64)]  # [F, 3, 3]
                hidden = (tri[..., 1].max(axis=1) <= 1e-4) & (p.normals[p.indices[:, 0].astype(np.int64), 1] < -0.99)
                if hidden.any() and not hidden.all():
                    p.indices = p.indices[~hidden]
        # Spots where the scene lays other objects (pillows, cushions) move with the parts.
        for key, spots in self.extras.items():
            if key.endswith("_spots"):
                self.extras[key] = [tuple(float(v) for v in np.asarray(spot) - shift) for spot in spots]

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return bounds_of(self.parts)

    @property
    def footprint(self) -> tuple[float, float]:
        """(width along x, depth along z) in metres."""
        low, high = self.bounds
        return float(high[0] - low[0]), float(high[2] - low[2])


def _small(image: np.ndarray) -> np.ndarray:
    """A small clutter texture, softened: at 128 px the drawn strokes are a pixel wide, which
    JPEG (the .glb's image format) blurs anyway, and unevenly."""
    return cv2.GaussianBlur(image, (0, 0), 1.2)


def _legs(rng, width, depth, height, thickness, inset, material, round_legs: bool) -> list[Primitive]:
    legs = []
    for sx in (-1, 1):
        for sz in (-1, 1):
            x = sx * (width / 2 - inset - thickness / 2)
            z = sz * (depth / 2 - inset - thickness / 2)
            if round_legs:
                legs.append(frustum(thickness / 2, thickness / 2 * 0.8, height, (x, 0.0, z), material, segments=10, uv_scale=0.3))
            else:
                legs.append(box((thickness, height, thickness), (x, height / 2, z), material, uv_scale=0.3))
    return legs


def build_chair(rng: np.random.Generator) -> ObjectModel:
    w = rng.uniform(0.40, 0.58)
    d = rng.uniform(0.40, 0.55)
    seat_h = rng.uniform(0.42, 0.50)
    seat_t = rng.uniform(0.04, 0.09)
    back_h = rng.uniform(0.30, 0.55)
    back_t = rng.uniform(0.03, 0.08)
    leg_t = rng.uniform(0.03, 0.06)
    textures = [tex.rich_surface(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE, "wood" if rng.random() < 0.6 else None)]
    scale = max(w, d)
    parts = [box((w, seat_t, d), (0, seat_h - seat_t / 2, 0), 0, uv_scale=scale)]
    parts += _legs(rng, w, d, seat_h - seat_t, leg_t, 0.01, 1, bool(rng.random() < 0.4))
    parts.append(box((w, back_h, back_t), (0, seat_h + back_h / 2, -d / 2 + back_t / 2), 0, uv_scale=scale))
    if rng.random() < 0.3:  # armrests
        for sx in (-1, 1):
            parts.append(box((0.05, 0.04, d * 0.9), (sx * (w / 2 - 0.025), seat_h + 0.22, 0), 1, uv_scale=0.5))
            parts.append(box((0.04, 0.22, 0.04), (sx * (w / 2 - 0.025), seat_h + 0.11, d * 0.35), 1, uv_scale=0.5))
    return ObjectModel("chair", "chair", parts, textures, "free")


def build_sofa(rng: np.random.Generator) -> ObjectModel:
    w = rng.uniform(1.4, 2.4)
    d = rng.uniform(0.80, 1.00)
    base_h = rng.uniform(0.20, 0.30)
    seat_h = rng.uniform(0.40, 0.48)
    back_h = rng.uniform(0.70, 0.95)
    arm_w = rng.uniform(0.10, 0.25)
    arm_h = rng.uniform(0.55, 0.70)
    back_t = rng.uniform(0.18, 0.28)
    n_cushions = int(rng.integers(2, 4))
    textures = [tex.rich_surface(rng, RICH_TEXTURE), tex.rich_surface(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE)]
    parts = [
        # The base's top and the bottoms resting on it are hidden (left out, as for beds).
        box((w, base_h, d), (0, base_h / 2, 0), 2, uv_scale=w, faces="+x-x+z-z"),
        box((w, back_h - base_h, back_t), (0, base_h + (back_h - base_h) / 2, -d / 2 + back_t / 2), 0, uv_scale=w, faces="+x-x+y+z-z"),
    ]
    for sx in (-1, 1):
        parts.append(box((arm_w, arm_h - base_h, d), (sx * (w / 2 - arm_w / 2), base_h + (arm_h - base_h) / 2, 0), 0, uv_scale=w,
                         faces="+x-x+y+z-z"))
    inner = w - 2 * arm_w
    cushion_w = inner / n_cushions
    for i in range(n_cushions):
        x = -inner / 2 + cushion_w * (i + 0.5)
        parts.append(box((cushion_w * 0.98, seat_h - base_h, d - back_t), (x, base_h + (seat_h - base_h) / 2, back_t / 2), 1,
                         uv_scale=inner / 2, faces="+x-x+y+z-z"))
    # Cushions (annotated objects of their own) lean on the back, one per seat at most.
    spots = [(-inner / 2 + cushion_w * (i + 0.5), seat_h, -d / 2 + back_t + 0.07) for i in range(n_cushions)]
    return ObjectModel("sofa", "sofa", parts, textures, "wall", extras={"cushion_spots": spots})


def build_bed(rng: np.random.Generator) -> ObjectModel:
    w = rng.choice([0.95, 1.2, 1.4, 1.6, 1.8]) + rng.uniform(-0.05, 0.05)
    length = rng.uniform(1.95, 2.2)
    frame_h = rng.uniform(0.20, 0.35)
    mattress_t = rng.uniform(0.18, 0.28)
    head_h = rng.uniform(0.8, 1.3)
    textures = [tex.rich_surface(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE, "wood"), tex.rich_surface(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE)]
    top = frame_h + mattress_t
    parts = [
        # Faces nothing can see (under the mattress and the blanket) are left out, so that the
        # surface area (which sets the goal images' frame-coverage bound) is that of the visible shell.
        box((w, frame_h, length), (0, frame_h / 2, 0), 1, uv_scale=1.0, faces="+x-x+z-z"),
        box((w, mattress_t, length), (0, frame_h + mattress_t / 2, 0), 3, uv_scale=1.0, faces="+x-x+y+z-z"),
        box((w + 0.06, head_h, 0.07), (0, head_h / 2, -length / 2 - 0.035), 2, uv_scale=w),
        # blanket over the lower two thirds of the mattress
        box((w + 0.02, 0.05, length * 0.65), (0, top + 0.025, length / 2 - length * 0.325), 0, uv_scale=w, faces="+x-x+y+z-z"),
    ]
    # Pillows are annotated objects of their own (as in HM3D): the scene lays them on these spots.
    n_pillows = 1 if w < 1.1 else 2
    spots = [((0.0 if n_pillows == 1 else (i - 0.5) * w / 2), top, -length / 2 + 0.3) for i in range(n_pillows)]
    return ObjectModel("bed", "bed", parts, textures, "wall", support_height=top + 0.05,
                       extras={"pillow_spots": spots, "pillow_width": min(0.6, w - 0.2)})


def build_toilet(rng: np.random.Generator) -> ObjectModel:
    bowl_r = rng.uniform(0.17, 0.22)
    bowl_h = rng.uniform(0.36, 0.42)
    tank_w = rng.uniform(0.36, 0.48)
    tank_h = rng.uniform(0.30, 0.42)
    tank_d = rng.uniform(0.15, 0.22)
    ceramic = tex.random_colour(rng, saturation=(0.0, 0.35), value=(0.75, 1.0))
    body = tex.to_uint8(tex.decorate(rng, np.ones((RICH_TEXTURE, RICH_TEXTURE, 3), np.float32) * ceramic, amount=1.5))
    textures = [body, tex.rich_surface(rng, RICH_TEXTURE)]
    back = -bowl_r - tank_d
    parts = [
        frustum(bowl_r * 0.6, bowl_r, bowl_h, (0, 0, 0.05), 0, segments=20, uv_scale=0.6),
        frustum(bowl_r * 1.02, bowl_r * 1.02, 0.03, (0, bowl_h, 0.05), 1, segments=20, uv_scale=0.6),  # seat
        box((tank_w * 0.7, bowl_h, 0.2), (0, bowl_h / 2, back + tank_d + 0.05), 0, uv_scale=0.6),
        box((tank_w, tank_h, tank_d), (0, bowl_h + 0.05 + tank_h / 2, back + tank_d / 2), 0, uv_scale=0.6),
        box((tank_w + 0.02, 0.03, tank_d + 0.02), (0, bowl_h + 0.05 + tank_h + 0.015, back + tank_d / 2), 1, uv_scale=0.6),
    ]
    return ObjectModel("toilet", "toilet", parts, textures, "wall")


def build_tv_monitor(rng: np.random.Generator, kind: str | None = None) -> ObjectModel:
    """A TV on a pedestal (stands on a cabinet), a wall-mounted TV, or a desk monitor."""
    kind = kind or str(rng.choice(["stand", "wall", "monitor"]))
    if kind == "monitor":
        w = rng.uniform(0.45, 0.70)
    else:
        w = rng.uniform(0.8, 1.5)
    h = w * rng.uniform(0.52, 0.62)
    t = rng.uniform(0.03, 0.07)
    bezel = rng.uniform(0.01, 0.04)
    frame = tex.plain_surface(rng, PLAIN_TEXTURE, "noise")
    frame = (frame.astype(np.float32) * rng.uniform(0.1, 0.4)).astype(np.uint8)  # dark plastic
    textures = [tex.screen_image(rng, RICH_TEXTURE), frame]
    bottom = 0.0 if kind == "wall" else (rng.uniform(0.08, 0.2) if kind == "monitor" else rng.uniform(0.05, 0.12))
    parts = [box((w, h, t), (0, bottom + h / 2, 0), 1, uv_scale=0.5)]
    # The screen: a quad just in front of the bezel, the image spanning it once (u across, v down).
    sw, sh = w - 2 * bezel, h - 2 * bezel
    y0, y1 = bottom + bezel, bottom + bezel + sh
    z = t / 2 + 0.002
    screen = Primitive(
        np.array([[-sw / 2, y0, z], [sw / 2, y0, z], [sw / 2, y1, z], [-sw / 2, y1, z]], np.float32),
        np.tile(np.array([[0, 0, 1]], np.float32), (4, 1)),
        np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        0,
    )
    parts.append(screen)
    if kind != "wall":
        parts.append(box((0.05, bottom + 0.02, 0.05), (0, (bottom + 0.02) / 2, -0.01), 1, uv_scale=0.3))
        parts.append(box((w * 0.35, 0.02, 0.2), (0, 0.01, 0.0), 1, uv_scale=0.3))
    placement = "wall_mount" if kind == "wall" else "support"
    model = ObjectModel("tv_monitor", "tv" if kind != "monitor" else "monitor", parts, textures, placement,
                        mount_height=(1.0, 1.4), extras={"kind": kind})
    return model


def build_plant(rng: np.random.Generator) -> ObjectModel:
    pot_r = rng.uniform(0.12, 0.25)
    pot_h = rng.uniform(0.2, 0.45)
    total_h = rng.uniform(0.6, 1.6)
    textures = [tex.rich_surface(rng, RICH_TEXTURE), tex.foliage(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE, "wood")]
    parts = [frustum(pot_r * 0.75, pot_r, pot_h, (0, 0, 0), 0, segments=18, uv_scale=2 * math.pi * pot_r)]
    style = rng.integers(2)
    if style == 0:  # bush: a cluster of leafy blobs
        for _ in range(int(rng.integers(4, 8))):
            r = rng.uniform(0.12, 0.3) * (total_h / 1.2)
            cx, cz = rng.normal(0, pot_r * 0.6, 2)
            cy = rng.uniform(pot_h + r * 0.6, max(pot_h + r * 0.7, total_h - r))
            parts.append(ellipsoid((r, r * rng.uniform(0.7, 1.2), r), (cx, cy, cz), 1, rings=8, segments=12, uv_scale=0.4))
    else:  # tree: trunk and a crown
        trunk_h = total_h * rng.uniform(0.45, 0.65)
        parts.append(frustum(0.03, 0.02, trunk_h - pot_h, (0, pot_h, 0), 2, segments=8, uv_scale=0.3))
        crown = (total_h - trunk_h) * 0.6 + 0.1
        parts.append(ellipsoid((crown * rng.uniform(0.7, 1.1), crown, crown * rng.uniform(0.7, 1.1)), (0, trunk_h + crown * 0.8, 0), 1, rings=10, segments=14, uv_scale=0.4))
    return ObjectModel("plant", "plant", parts, textures, "free")


def build_table(rng: np.random.Generator, kind: str | None = None, min_length: float = 0.0) -> ObjectModel:
    """A dining table (at least ``min_length`` metres long) or a coffee table."""
    kind = kind or str(rng.choice(["dining", "coffee"]))
    if kind == "dining":
        w, d, h = max(rng.uniform(1.0, 1.8), min_length), rng.uniform(0.8, 1.0), rng.uniform(0.72, 0.78)
    else:
        w, d, h = rng.uniform(0.8, 1.3), rng.uniform(0.45, 0.7), rng.uniform(0.35, 0.48)
    top_t = rng.uniform(0.03, 0.06)
    textures = [tex.plain_surface(rng, RICH_TEXTURE, "wood" if rng.random() < 0.6 else "marble"), tex.plain_surface(rng, PLAIN_TEXTURE)]
    parts = [box((w, top_t, d), (0, h - top_t / 2, 0), 0, uv_scale=max(w, d))]
    parts += _legs(rng, w, d, h - top_t, rng.uniform(0.04, 0.07), 0.04, 1, bool(rng.random() < 0.5))
    return ObjectModel("table", f"{kind} table", parts, textures, "free", support_height=h, extras={"kind": kind})


def build_desk(rng: np.random.Generator) -> ObjectModel:
    w, d, h = rng.uniform(1.0, 1.5), rng.uniform(0.55, 0.75), rng.uniform(0.72, 0.76)
    textures = [tex.plain_surface(rng, RICH_TEXTURE, "wood"), tex.plain_surface(rng, PLAIN_TEXTURE)]
    parts = [box((w, 0.04, d), (0, h - 0.02, 0), 0, uv_scale=w)]
    parts.append(box((0.4, h - 0.04, d - 0.04), (w / 2 - 0.21, (h - 0.04) / 2, 0), 1, uv_scale=0.5))  # drawers
    parts.append(box((0.04, h - 0.04, d - 0.04), (-w / 2 + 0.02, (h - 0.04) / 2, 0), 1, uv_scale=0.5))
    return ObjectModel("desk", "desk", parts, textures, "wall", support_height=h)


def build_cabinet(rng: np.random.Generator) -> ObjectModel:
    w, d, h = rng.uniform(0.6, 1.6), rng.uniform(0.35, 0.55), rng.uniform(0.45, 0.95)
    textures = [tex.plain_surface(rng, RICH_TEXTURE, str(rng.choice(["wood", "noise", "tiles"])))]
    parts = [box((w, h, d), (0, h / 2, 0), 0, uv_scale=max(w, h))]
    return ObjectModel("cabinet", "cabinet", parts, textures, "wall", support_height=h)


def build_shelf(rng: np.random.Generator) -> ObjectModel:
    w, d, h = rng.uniform(0.6, 1.2), rng.uniform(0.25, 0.4), rng.uniform(1.2, 2.0)
    n_boards = int(rng.integers(3, 6))
    textures = [tex.plain_surface(rng, PLAIN_TEXTURE, "wood"), tex.rich_surface(rng, RICH_TEXTURE, photo_probability=0.0)]
    parts = [
        box((0.03, h, d), (-w / 2 + 0.015, h / 2, 0), 0, uv_scale=0.5),
        box((0.03, h, d), (w / 2 - 0.015, h / 2, 0), 0, uv_scale=0.5),
        box((w, h, 0.02), (0, h / 2, -d / 2 + 0.01), 0, uv_scale=0.5),
    ]
    spacing = h / n_boards
    for i in range(n_boards + 1):
        y = min(i * spacing, h - 0.01)
        parts.append(box((w - 0.06, 0.02, d), (0, y + 0.01, 0), 0, uv_scale=0.5))
        if i < n_boards and rng.random() < 0.8:  # a row of books
            x = -w / 2 + 0.04
            while x < w / 2 - 0.08:
                bw = rng.uniform(0.02, 0.06)
                bh = rng.uniform(0.5, 0.85) * spacing
                parts.append(box((bw, bh, d * 0.8), (x + bw / 2, y + 0.02 + bh / 2, 0.0), 1, uv_scale=rng.uniform(0.2, 0.6)))
                x += bw + 0.003
    return ObjectModel("shelf", "shelf", parts, textures, "wall")


def build_rug(rng: np.random.Generator) -> ObjectModel:
    w, d = rng.uniform(1.0, 2.5), rng.uniform(0.8, 2.0)
    textures = [tex.rich_surface(rng, RICH_TEXTURE, photo_probability=0.1)]
    parts = [box((w, 0.01, d), (0, 0.005, 0), 0, uv_scale=max(w, d), faces="+y+x-x+z-z")]
    return ObjectModel("rug", "rug", parts, textures, "floor_flat")


def build_picture(rng: np.random.Generator) -> ObjectModel:
    w, h = rng.uniform(0.4, 1.1), rng.uniform(0.3, 0.8)
    textures = [tex.screen_image(rng, RICH_TEXTURE), tex.plain_surface(rng, PLAIN_TEXTURE, "wood")]
    parts = [box((w + 0.06, h + 0.06, 0.03), (0, (h + 0.06) / 2, 0), 1, uv_scale=0.3)]
    z = 0.017
    parts.append(Primitive(
        np.array([[-w / 2, 0.03, z], [w / 2, 0.03, z], [w / 2, 0.03 + h, z], [-w / 2, 0.03 + h, z]], np.float32),
        np.tile(np.array([[0, 0, 1]], np.float32), (4, 1)),
        np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        0,
    ))
    return ObjectModel("picture", "picture", parts, textures, "wall_mount", mount_height=(1.2, 1.7))


# ----------------------------------------------------------------------------- small clutter
# Small annotated things (HM3D annotates hundreds per floor): on tables, desks, cabinets and
# shelves ("top": the scene sets them on a support's top), on sofas and beds (cushions, pillows),
# or standing on the floor against a wall ("wall").


def build_lamp(rng: np.random.Generator, kind: str | None = None) -> ObjectModel:
    """A table lamp (stands on a support) or a floor lamp."""
    kind = kind or str(rng.choice(["table", "floor"]))
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE, photo_probability=0.0)), _small(tex.plain_surface(rng, SMALL_TEXTURE))]
    if kind == "table":
        base_r, stem_h = rng.uniform(0.06, 0.1), rng.uniform(0.2, 0.35)
        shade_r, shade_h = rng.uniform(0.1, 0.18), rng.uniform(0.15, 0.25)
    else:
        base_r, stem_h = rng.uniform(0.12, 0.18), rng.uniform(1.1, 1.5)
        shade_r, shade_h = rng.uniform(0.16, 0.25), rng.uniform(0.2, 0.3)
    parts = [
        frustum(base_r, base_r * 0.8, 0.03, (0, 0, 0), 1, segments=14, uv_scale=0.3),
        frustum(0.012, 0.012, stem_h, (0, 0.03, 0), 1, segments=6, uv_scale=0.3),
        frustum(shade_r, shade_r * rng.uniform(0.55, 0.8), shade_h, (0, 0.03 + stem_h - 0.03, 0), 0, segments=16,
                caps=False, uv_scale=2 * math.pi * shade_r),
    ]
    return ObjectModel("lamp", f"{kind} lamp" if kind == "floor" else "lamp", parts, textures,
                       "top" if kind == "table" else "wall", extras={"kind": kind})


def build_vase(rng: np.random.Generator) -> ObjectModel:
    r, h = rng.uniform(0.05, 0.11), rng.uniform(0.15, 0.4)
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE))]
    parts = [frustum(r * rng.uniform(0.6, 0.9), r, h * 0.7, (0, 0, 0), 0, segments=14, uv_scale=2 * math.pi * r),
             frustum(r, r * rng.uniform(0.4, 0.7), h * 0.3, (0, h * 0.7, 0), 0, segments=14, caps=False, uv_scale=2 * math.pi * r)]
    return ObjectModel("vase", "vase", parts, textures, "top")


def build_box(rng: np.random.Generator, large: bool | None = None) -> ObjectModel:
    large = bool(rng.random() < 0.4) if large is None else large
    size = (rng.uniform(0.3, 0.6), rng.uniform(0.25, 0.5), rng.uniform(0.3, 0.5)) if large else \
        (rng.uniform(0.1, 0.3), rng.uniform(0.06, 0.2), rng.uniform(0.1, 0.25))
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE))]
    parts = [box(size, (0, size[1] / 2, 0), 0, uv_scale=max(size))]
    return ObjectModel("box", "box", parts, textures, "wall" if large else "top")


def build_books(rng: np.random.Generator) -> ObjectModel:
    """A stack of a few books lying flat."""
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE, photo_probability=0.0))]
    parts, y = [], 0.0
    for _ in range(int(rng.integers(2, 6))):
        w, d, t = rng.uniform(0.15, 0.3), rng.uniform(0.12, 0.22), rng.uniform(0.02, 0.05)
        parts.append(box((w, t, d), (rng.uniform(-0.02, 0.02), y + t / 2, rng.uniform(-0.02, 0.02)), 0, uv_scale=rng.uniform(0.2, 0.5)))
        y += t
    return ObjectModel("book", "books", parts, textures, "top")


def build_bottle(rng: np.random.Generator) -> ObjectModel:
    r, h = rng.uniform(0.03, 0.05), rng.uniform(0.18, 0.32)
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE))]
    parts = [frustum(r, r, h * 0.65, (0, 0, 0), 0, segments=10, uv_scale=2 * math.pi * r),
             frustum(r, r * 0.35, h * 0.35, (0, h * 0.65, 0), 0, segments=10, uv_scale=2 * math.pi * r)]
    return ObjectModel("bottle", "bottle", parts, textures, "top")


def build_bowl(rng: np.random.Generator) -> ObjectModel:
    r = rng.uniform(0.08, 0.16)
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE))]
    parts = [frustum(r * 0.55, r, r * 0.6, (0, 0, 0), 0, segments=16, uv_scale=2 * math.pi * r)]
    return ObjectModel("bowl", "bowl", parts, textures, "top")


def build_basket(rng: np.random.Generator) -> ObjectModel:
    """A basket or a waste bin standing on the floor."""
    kind = str(rng.choice(["basket", "trash can"]))
    r, h = rng.uniform(0.12, 0.25), rng.uniform(0.25, 0.5)
    textures = [_small(tex.plain_surface(rng, SMALL_TEXTURE, "weave" if kind == "basket" else None))]
    parts = [frustum(r * 0.8, r, h, (0, 0, 0), 0, segments=16, uv_scale=2 * math.pi * r)]
    return ObjectModel("basket" if kind == "basket" else "bin", kind, parts, textures, "wall")


def build_cushion(rng: np.random.Generator) -> ObjectModel:
    """A cushion propped against a sofa's back (local +z faces the room)."""
    w, h, t = rng.uniform(0.32, 0.48), rng.uniform(0.3, 0.42), rng.uniform(0.1, 0.16)
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE))]
    parts = [ellipsoid((w / 2, h / 2, t / 2), (0, h / 2, 0), 0, rings=6, segments=10, uv_scale=0.3)]
    return ObjectModel("cushion", "cushion", parts, textures, "top")


def build_pillow(rng: np.random.Generator, width: float = 0.55) -> ObjectModel:
    w, t, d = min(width, rng.uniform(0.45, 0.65)), rng.uniform(0.1, 0.16), rng.uniform(0.3, 0.4)
    textures = [_small(tex.rich_surface(rng, SMALL_TEXTURE, photo_probability=0.0))]
    parts = [ellipsoid((w / 2, t / 2, d / 2), (0, t / 2, 0), 0, rings=6, segments=12, uv_scale=0.4)]
    return ObjectModel("pillow", "pillow", parts, textures, "top")


def build_laptop(rng: np.random.Generator) -> ObjectModel:
    w, d = rng.uniform(0.3, 0.38), rng.uniform(0.21, 0.26)
    textures = [_small(tex.screen_image(rng, SMALL_TEXTURE)), _small(tex.plain_surface(rng, SMALL_TEXTURE, "noise"))]
    parts = [box((w, 0.02, d), (0, 0.01, 0), 1, uv_scale=0.3),
             box((w, d * 0.95, 0.012), (0, 0.02 + d * 0.95 / 2, -d / 2), 0, uv_scale=max(w, d))]
    return ObjectModel("laptop", "laptop", parts, textures, "top")


def build_keyboard(rng: np.random.Generator) -> ObjectModel:
    w, d = rng.uniform(0.35, 0.45), rng.uniform(0.12, 0.16)
    textures = [_small(tex.plain_surface(rng, SMALL_TEXTURE, str(rng.choice(["checker", "tiles"]))))]
    parts = [box((w, 0.025, d), (0, 0.0125, 0), 0, uv_scale=0.08)]
    return ObjectModel("keyboard", "keyboard", parts, textures, "top")


def build_nightstand(rng: np.random.Generator) -> ObjectModel:
    w, d, h = rng.uniform(0.4, 0.55), rng.uniform(0.35, 0.45), rng.uniform(0.45, 0.6)
    textures = [tex.plain_surface(rng, PLAIN_TEXTURE, str(rng.choice(["wood", "noise"])))]
    parts = [box((w, h, d), (0, h / 2, 0), 0, uv_scale=max(w, h))]
    return ObjectModel("cabinet", "nightstand", parts, textures, "wall", support_height=h)


# What stands on a support's top and on the floor, drawn uniformly (repeats allowed).
TOP_CLUTTER = ("lamp", "vase", "box", "book", "bottle", "bowl")
FLOOR_CLUTTER = ("basket", "floor_lamp", "large_box")


BUILDERS: dict[str, Callable[[np.random.Generator], ObjectModel]] = {
    "chair": build_chair,
    "sofa": build_sofa,
    "plant": build_plant,
    "bed": build_bed,
    "toilet": build_toilet,
    "tv_monitor": build_tv_monitor,
    "table": build_table,
    "desk": build_desk,
    "cabinet": build_cabinet,
    "shelf": build_shelf,
    "rug": build_rug,
    "picture": build_picture,
    "lamp": lambda rng: build_lamp(rng, "table"),
    "floor_lamp": lambda rng: build_lamp(rng, "floor"),
    "vase": build_vase,
    "box": lambda rng: build_box(rng, False),
    "large_box": lambda rng: build_box(rng, True),
    "book": build_books,
    "bottle": build_bottle,
    "bowl": build_bowl,
    "basket": build_basket,
    "cushion": build_cushion,
    "pillow": build_pillow,
    "laptop": build_laptop,
    "keyboard": build_keyboard,
    "nightstand": build_nightstand,
}
