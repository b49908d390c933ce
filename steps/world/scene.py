"""A whole synthetic scene: floor plan, structure meshes and furnished rooms with object ids.

Object ids follow HM3D: every annotated thing (each room's walls, floor and ceiling, and every
piece of furniture) has a positive integer id, written as the pixel value of the semantic sensor;
id 0 is void.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy import ndimage

from . import textures as tex
from ..datasets.iin import GOAL_CATEGORIES
from .furniture import BUILDERS, FLOOR_CLUTTER, TOP_CLUTTER, ObjectModel, build_pillow, build_table, build_tv_monitor
from .layout import FloorPlan, Room, Wall, generate_floor_plan
from .mesh import Primitive, bounds_of, box, surface_area, transformed

WALL_THICKNESS = 0.10  # metres
DOOR_HEIGHT = 2.10  # metres
PLACEMENT_CELL = 0.05  # metres, the grid that keeps furniture apart and the floor connected
MAX_CUT_OFF = 0.01  # share of the free floor one placement may cut off the main free region
REACH = 0.75  # metres around a goal object's footprint that must touch the main free floor
# What must stay within reach: goal objects and what goal objects (TVs, monitors) stand on.
KEEP_REACHABLE = (*GOAL_CATEGORIES, "table", "desk", "cabinet")
NARROW = 0.2  # metres: channels of agent-centre floor narrower than this (gaps under ~0.55 m) do not count
MAX_STRAY_M2 = 0.15  # m^2 of floor behind such channels one placement may add
TABLE_LAYOUT_ATTEMPTS = 12  # table spots tried for a dining set (the one seating most chairs wins)


@dataclass(frozen=True)
class SceneParams:
    """Hyper-parameters of one floor, from the ``world.scene`` config section."""

    area_m2: tuple[float, float]  # floor area drawn, m^2
    rooms: tuple[int, int]
    wall_height: float  # metres
    door_width: float  # metres
    chairs_per_dining_table: tuple[int, int]
    clearance: float  # metres of free floor kept between furniture where the agent must pass
    agent_radius: float  # metres
    copy_share: float  # probability that a piece outside a set is an exact copy of an earlier one of its kind
    extra_furniture_per_m2: float  # pieces beyond a room's basics, per m^2 of its floor
    clutter_per_m2: float  # small objects (on tops and on the floor) per m^2 of a room's floor
    key_piece_attempts: int  # random poses tried for a room's key piece before the systematic search
    second_bathroom_probability: float  # floors of 5+ rooms: the second smallest room is a bathroom


@dataclass
class SceneObject:
    object_id: int
    category: str  # a goal category, a clutter category, or wall/floor/ceiling
    raw_label: str
    region_id: int  # index of the room the object stands in
    parts: list[Primitive]  # world frame
    textures: list[np.ndarray]  # uint8 [S, S, 3]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)  # placement origin on the floor
    yaw: float = 0.0
    model_id: int = 0  # the model it was placed from; objects sharing one are exact copies (0: structure)

    @property
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        return bounds_of(self.parts)

    @property
    def is_goal(self) -> bool:
        return self.category in GOAL_CATEGORIES

    @property
    def surface_area(self) -> float:
        return surface_area(self.parts)


@dataclass
class Scene:
    scene_id: str
    plan: FloorPlan
    objects: list[SceneObject] = field(default_factory=list)
    wall_height: float = 2.6
    stats: dict = field(default_factory=dict)  # what the furnisher did and what it could not (see generate_scene)

    def goal_objects(self) -> list[SceneObject]:
        return [o for o in self.objects if o.is_goal]

    def categories(self) -> set[str]:
        return {o.category for o in self.objects}

# ----------------------------------------------------------------------------- structure

def _wall_boxes(wall: Wall, height: float) -> list[tuple[tuple, tuple]]:
    """(size, centre) boxes of one wall segment with its door gaps and lintels."""
    t = WALL_THICKNESS
    spans, cursor = [], wall.start - t / 2
    lintels = []
    for door in sorted(wall.doors, key=lambda d: d.centre):
        a, b = door.centre - door.width / 2, door.centre + door.width / 2
        spans.append((cursor, a))
        lintels.append((a, b))
        cursor = b
    spans.append((cursor, wall.end + t / 2))
    boxes = []
    for a, b in spans:
        if b - a > 1e-3:
            boxes.append(((b - a, height, (a + b) / 2), (0.0, height / 2)))
    for a, b in lintels:
        boxes.append(((b - a, height - DOOR_HEIGHT, (a + b) / 2), (DOOR_HEIGHT, (height + DOOR_HEIGHT) / 2)))
    out = []
    for (length, h, mid), (_, cy) in boxes:
        if wall.axis == "x":
            out.append(((length, h, t), (mid, cy, wall.line)))
        else:
            out.append(((t, h, length), (wall.line, cy, mid)))
    return out


def _structure(rng: np.random.Generator, plan: FloorPlan, height: float, next_id) -> list[SceneObject]:
    objects = []
    for room in plan.rooms:
        wall_tex = tex.plain_surface(rng, 512, str(rng.choice(["noise", "stripes", "tiles", "marble", "dots", "plaid"])))
        wall_tex = tex.to_uint8(tex.decorate(rng, wall_tex.astype(np.float32) / 255.0, amount=0.6))
        floor_tex = tex.plain_surface(rng, 512, str(rng.choice(["wood", "tiles", "checker", "marble", "noise"])))
        ceiling_tex = tex.plain_surface(rng, 256, "noise")
        ceiling_tex = (255 - (255 - ceiling_tex.astype(np.int32)) // 4).astype(np.uint8)  # pale
        cx, cz = (room.x0 + room.x1) / 2, (room.z0 + room.z1) / 2
        floor = box((room.width, 0.02, room.depth), (cx, -0.01, cz), 0, uv_scale=1.5, faces="+y")
        ceiling = box((room.width, 0.02, room.depth), (cx, height + 0.01, cz), 0, uv_scale=2.0, faces="-y")
        objects.append(SceneObject(next_id(), "floor", "floor", room.index, [floor], [floor_tex]))
        objects.append(SceneObject(next_id(), "ceiling", "ceiling", room.index, [ceiling], [ceiling_tex]))
        wall_parts = []
        for wall in plan.walls:
            if wall.room != room.index:
                continue
            for size, centre in _wall_boxes(wall, height):
                wall_parts.append(box(size, centre, 0, uv_scale=1.2))
        if wall_parts:
            objects.append(SceneObject(next_id(), "wall", "wall", room.index, wall_parts, [wall_tex]))
    return objects


# ----------------------------------------------------------------------------- placement

class _Occupancy:
    """Top-down grid of the floor that keeps furniture apart and the free floor connected."""

    def __init__(self, plan: FloorPlan, clearance: float, agent_radius: float):
        self.x0, self.z0, x1, z1 = plan.bounds()
        self.cell = PLACEMENT_CELL
        self.shape = (int(math.ceil((z1 - self.z0) / self.cell)) + 1, int(math.ceil((x1 - self.x0) / self.cell)) + 1)
        self.floor = np.zeros(self.shape, bool)
        margin = WALL_THICKNESS / 2 + 0.02
        self.room_windows = []  # (r0, r1, c0, c1) of each room's floor
        for room in plan.rooms:
            self._fill_rect(self.floor, room.x0 + margin, room.z0 + margin, room.x1 - margin, room.z1 - margin)
            (r0, c0), (r1, c1) = self._index(room.x0 + margin, room.z0 + margin), self._index(room.x1 - margin, room.z1 - margin)
            self.room_windows.append((max(r0, 0), r1 + 1, max(c0, 0), c1 + 1))
        self.occupied = np.zeros(self.shape, bool)
        self._free: np.ndarray | None = None  # free_space(occupied), updated after each placement
        self._cut_off = 0  # free cells already outside the main free region
        self.last_failure = ""  # why the last try_place failed
        self.reach_rings: list[tuple] = []  # goal objects' surroundings, which must keep main free floor
        self.keep_free = np.zeros(self.shape, bool)
        self.door_windows = []  # (r0, r1, c0, c1) just in front of each door, on both sides
        for door in plan.doors:
            for side in (-1, 1):
                near, far = door.line + side * 0.15, door.line + side * 0.45
                if door.axis == "x":
                    (r0, c0), (r1, c1) = self._index(door.centre - 0.25, min(near, far)), self._index(door.centre + 0.25, max(near, far))
                else:
                    (r0, c0), (r1, c1) = self._index(min(near, far), door.centre - 0.25), self._index(max(near, far), door.centre + 0.25)
                self.door_windows.append((max(r0, 0), r1 + 1, max(c0, 0), c1 + 1))
        for door in plan.doors:  # the doorway is floor; the floor on both sides stays empty
            half = door.width / 2
            if door.axis == "x":
                self._fill_rect(self.floor, door.centre - half, door.line - 0.2, door.centre + half, door.line + 0.2)
            else:
                self._fill_rect(self.floor, door.line - 0.2, door.centre - half, door.line + 0.2, door.centre + half)
            half = door.width / 2 + 0.15
            if door.axis == "x":
                self._fill_rect(self.keep_free, door.centre - half, door.line - 0.8, door.centre + half, door.line + 0.8)
            else:
                self._fill_rect(self.keep_free, door.line - 0.8, door.centre - half, door.line + 0.8, door.centre + half)
        # The agent's centre may not come closer than its radius to furniture; passages need room.
        r = int(math.ceil((agent_radius + clearance / 2) / self.cell))
        self.pass_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        # Where the agent's centre may stand (as the navigation grid will have it, roughly): off the
        # walls and ``agent_radius`` from furniture; and the opening that finds its narrow channels.
        a = int(math.ceil(agent_radius / self.cell))
        self.agent_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * a + 1, 2 * a + 1))
        wall = max(1, int(math.ceil((agent_radius - margin) / self.cell)))
        self.agent_floor = cv2.erode(self.floor.astype(np.uint8), np.ones((2 * wall + 1, 2 * wall + 1), np.uint8)).astype(bool)
        k = int(round(NARROW / 2 / self.cell))
        self.narrow_kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
        self._stray: int | None = None

    def _index(self, x: float, z: float) -> tuple[int, int]:
        return int(round((z - self.z0) / self.cell)), int(round((x - self.x0) / self.cell))

    def _fill_rect(self, grid, x0, z0, x1, z1) -> None:
        r0, c0 = self._index(x0, z0)
        r1, c1 = self._index(x1, z1)
        grid[max(r0, 0) : max(r1 + 1, 0), max(c0, 0) : max(c1 + 1, 0)] = True

    def footprint(self, parts: list[Primitive]) -> np.ndarray:
        """Cells under any part that reaches into the agent's height (rugs do not)."""
        mask = np.zeros(self.shape, np.uint8)
        for p in parts:
            low, high = p.bounds()
            if high[1] < 0.05:
                continue
            xz = p.positions[:, [0, 2]]
            pts = np.stack([(xz[:, 0] - self.x0) / self.cell, (xz[:, 1] - self.z0) / self.cell], axis=1)
            hull = cv2.convexHull(np.round(pts).astype(np.int32))
            cv2.fillConvexPoly(mask, hull, 1)
        return mask.astype(bool)

    def free_space(self, occupied: np.ndarray) -> np.ndarray:
        blocked = cv2.dilate(occupied.astype(np.uint8), self.pass_kernel).astype(bool)
        return self.floor & ~blocked

    def snapshot(self) -> tuple:
        return self.occupied.copy(), self._free, self._cut_off, list(self.reach_rings), self._stray

    def restore(self, saved: tuple) -> None:
        occupied, self._free, self._cut_off, rings, self._stray = saved
        self.occupied = occupied.copy()
        self.reach_rings = list(rings)

    def _dilated(self, foot: np.ndarray) -> np.ndarray:
        """``cv2.dilate(foot, pass_kernel)`` computed in a window around the footprint only."""
        rows, cols = np.nonzero(foot)
        r = self.pass_kernel.shape[0] // 2
        r0, r1 = max(int(rows.min()) - r, 0), min(int(rows.max()) + r + 1, self.shape[0])
        c0, c1 = max(int(cols.min()) - r, 0), min(int(cols.max()) + r + 1, self.shape[1])
        out = np.zeros(self.shape, bool)
        out[r0:r1, c0:c1] = cv2.dilate(foot[r0:r1, c0:c1].astype(np.uint8), self.pass_kernel).astype(bool)
        return out

    def _stray_cells(self, occupied: np.ndarray) -> int:
        """Cells where the agent's centre may stand that it reaches only through channels narrower
        than ``NARROW`` (what the discrete-step agent cannot count on passing)."""
        space = self.agent_floor & ~cv2.dilate(occupied.astype(np.uint8), self.agent_kernel).astype(bool)
        labels, count = ndimage.label(space)
        if count == 0:
            return 0
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        main = labels == int(sizes.argmax())
        opened = cv2.morphologyEx(main.astype(np.uint8), cv2.MORPH_OPEN, self.narrow_kernel).astype(bool)
        labels, count = ndimage.label(opened)
        if count == 0:
            return int(main.sum())
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        robust = cv2.dilate((labels == int(sizes.argmax())).astype(np.uint8), self.narrow_kernel).astype(bool)
        return int((main & ~robust).sum())

    def _isolated(self, free: np.ndarray) -> tuple[int, np.ndarray]:
        """(free cells outside the largest free region, that region as bool [R, C])."""
        labels, count = ndimage.label(free)
        if count == 0:
            return 0, np.zeros(self.shape, bool)
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        main = int(sizes.argmax())
        return int(free.sum() - sizes[main]), labels == main

    def _reach_ring(self, foot: np.ndarray) -> tuple[int, int, int, int, np.ndarray]:
        """(r0, r1, c0, c1, bool mask): the floor within ``REACH`` metres of a footprint, in a window."""
        rows, cols = np.nonzero(foot)
        r = int(math.ceil(REACH / self.cell))
        r0, r1 = max(int(rows.min()) - r, 0), min(int(rows.max()) + r + 1, self.shape[0])
        c0, c1 = max(int(cols.min()) - r, 0), min(int(cols.max()) + r + 1, self.shape[1])
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        return r0, r1, c0, c1, cv2.dilate(foot[r0:r1, c0:c1].astype(np.uint8), kernel).astype(bool)

    def keep_within_reach(self, parts: list[Primitive]) -> bool:
        """For things that take no floor (a wall TV): whether the main free floor comes within
        ``REACH`` of where they hang; if so it must stay so (as for goal objects on the floor)."""
        foot = self.footprint(parts)
        if not foot.any():
            return True
        if self._free is None:
            self._free = self.free_space(self.occupied)
            self._cut_off, _ = self._isolated(self._free)
        _, main = self._isolated(self._free)
        ring = self._reach_ring(foot)
        if not (main[ring[0]:ring[1], ring[2]:ring[3]] & ring[4]).any():
            self.last_failure = "out of reach"
            return False
        self.reach_rings.append(ring)
        return True

    def try_place(self, parts: list[Primitive], allow_on: np.ndarray | None = None, keep_reachable: bool = False) -> bool:
        """Occupy the parts' footprint if it is on the floor, clear of others and keeps the floor connected.

        Connected: the placement cuts at most ``MAX_CUT_OFF`` of the free floor off the main free
        region (beyond what was cut off already), every room keeps some of that region, both
        sides of every door stay on it (so every doorway can be walked to with room to spare), and
        so does the floor within ``REACH`` of every goal object (``keep_reachable``: this one too),
        so that each has view points.
        """
        foot = self.footprint(parts)
        if not foot.any():
            return True
        if (foot & ~self.floor).any():
            self.last_failure = "crosses a wall"
            return False
        if (foot & (self.occupied if allow_on is None else self.occupied & ~allow_on)).any():
            self.last_failure = "overlaps furniture"
            return False
        if (foot & self.keep_free).any():
            self.last_failure = "blocks a doorway"
            return False
        if self._free is None:
            self._free = self.free_space(self.occupied)
            self._cut_off, _ = self._isolated(self._free)
        after = self._free & ~self._dilated(foot)  # = free_space(occupied | foot)
        cut_off, main = self._isolated(after)
        if not main.any():
            self.last_failure = "leaves no free floor"
            return False
        if cut_off - self._cut_off > MAX_CUT_OFF * self._free.sum():
            self.last_failure = "cuts the free floor apart"
            return False
        if any(not main[r0:r1, c0:c1].any() for r0, r1, c0, c1 in self.room_windows):
            self.last_failure = "cuts a room off"
            return False
        if any(not main[r0:r1, c0:c1].any() for r0, r1, c0, c1 in self.door_windows):
            self.last_failure = "cuts a doorway off"
            return False
        if any(not (main[r0:r1, c0:c1] & ring).any() for r0, r1, c0, c1, ring in self.reach_rings):
            self.last_failure = "cuts a goal object off"
            return False
        ring = self._reach_ring(foot) if keep_reachable else None
        if ring is not None and not (main[ring[0]:ring[1], ring[2]:ring[3]] & ring[4]).any():
            self.last_failure = "out of reach"
            return False
        if self._stray is None:
            self._stray = self._stray_cells(self.occupied)
        stray = self._stray_cells(self.occupied | foot)
        if stray - self._stray > MAX_STRAY_M2 / self.cell ** 2:
            self.last_failure = "leaves floor behind a narrow gap"
            return False
        self._stray = stray
        if ring is not None:
            self.reach_rings.append(ring)
        self.occupied |= foot
        self._free, self._cut_off = after, cut_off
        return True


# ----------------------------------------------------------------------------- furnishing

# A room's key pieces: placed first, with retries, a systematic search and redrawn models.
KEY_PIECES = {"living": ("sofa", "tv_monitor"), "bedroom": ("bed",), "bathroom": ("toilet",)}

# Rooms that may hold a goal category the floor still lacks, in order of preference.
FALLBACK_ROOMS = {
    "bed": ("bedroom", "office", "living", "dining"),
    "sofa": ("living", "bedroom", "office", "dining"),
    "tv_monitor": ("living", "bedroom", "office", "dining"),
    "toilet": ("bathroom",),
    "chair": ("dining", "office", "living", "bedroom"),
    "plant": ("living", "dining", "bedroom", "office", "bathroom"),
}

# What rooms get more of as their floor grows, by room kind (drawn uniformly, repeats allowed).
EXTRA_FURNITURE = {
    "living": ("chair", "plant", "cabinet", "shelf", "sofa", "table", "picture", "chair", "plant"),
    "bedroom": ("chair", "plant", "cabinet", "shelf", "picture"),
    "bathroom": ("plant", "cabinet", "picture"),
    "dining": ("chair", "plant", "cabinet", "shelf"),
    "office": ("chair", "plant", "cabinet", "shelf", "sofa"),
}

# Probability that a top-clutter item goes on a support (table, desk, cabinet) rather than the floor.
ON_TOP_SHARE = 0.75


# Key pieces whose usual model needs a support get a free-standing one: (family, builder).
KEY_BUILDS = {"tv_monitor": ("tv_monitor:wall", lambda rng: build_tv_monitor(rng, "wall"))}


def _wall_pose(rng: np.random.Generator, room: Room, depth: float, width: float, lift: float = 0.0):
    """A placement with the object's back against one of the room's walls, facing in."""
    side = int(rng.integers(4))
    span = room.width if side < 2 else room.depth
    if span < width + 0.2:
        raise ValueError("wall too short for the object")
    lo, hi = _wall_span(room, side, width)
    return _wall_pose_at(room, side, rng.uniform(lo, hi), depth, lift)


def _wall_span(room: Room, side: int, width: float) -> tuple[float, float]:
    if side < 2:
        return room.x0 + width / 2 + 0.1, room.x1 - width / 2 - 0.1
    return room.z0 + width / 2 + 0.1, room.z1 - width / 2 - 0.1


def _wall_pose_at(room: Room, side: int, along: float, depth: float, lift: float = 0.0):
    off = WALL_THICKNESS / 2 + depth / 2 + 0.02 + lift
    if side == 0:  # wall at z0, facing +z
        return (along, room.z0 + off), 0.0
    if side == 1:  # wall at z1, facing -z
        return (along, room.z1 - off), math.pi
    if side == 2:  # wall at x0, facing +x
        return (room.x0 + off, along), math.pi / 2
    return (room.x1 - off, along), -math.pi / 2


def _free_pose(rng: np.random.Generator, room: Room, radius: float, any_yaw: bool):
    if min(room.width, room.depth) < 2 * (radius + 0.2):
        raise ValueError("room too small for the object")
    x = rng.uniform(room.x0 + radius + 0.2, room.x1 - radius - 0.2)
    z = rng.uniform(room.z0 + radius + 0.2, room.z1 - radius - 0.2)
    yaw = rng.uniform(-math.pi, math.pi) if any_yaw else float(rng.integers(4)) * math.pi / 2
    return (x, z), yaw


def _local_to_world(origin: tuple[float, float, float], yaw: float, local) -> tuple[float, float, float]:
    """A point of an object's local frame (rotated by ``yaw`` about +y, then moved to ``origin``)."""
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = local
    return origin[0] + c * x + s * z, origin[1] + y, origin[2] - s * x + c * z


@dataclass
class _Support:
    """A top other things stand on: its object, height above the floor and what already stands there."""

    obj: SceneObject
    height: float  # metres above the object's placement origin
    half_width: float  # metres, half the top along the object's local x
    half_depth: float  # metres, half the top along the object's local z
    items: list[tuple[float, float, float]] = field(default_factory=list)  # (local x, local z, radius)


class _Furnisher:
    def __init__(self, rng: np.random.Generator, scene: Scene, params: SceneParams, next_id):
        self.rng = rng
        self.scene = scene
        self.params = params
        self.next_id = next_id
        self.grid = _Occupancy(scene.plan, params.clearance, params.agent_radius)
        self._models: dict[str, list[tuple[int, ObjectModel]]] = {}  # family -> its models so far
        self._by_id: dict[int, ObjectModel] = {}
        self._model_counter = iter(range(1, 1_000_000))
        self.supports: list[_Support] = []
        self.stats: dict = {"dining_sets": [], "key_pieces": [], "fallbacks": [], "copies": 0}

    # -- models ---------------------------------------------------------------
    def new_model(self, key: str, build=None, family: str | None = None) -> tuple[int, ObjectModel]:
        """A freshly drawn model: ``build()`` or ``BUILDERS[key]``, registered under ``family`` (default
        ``key``) so that later pieces may copy it."""
        model = build() if build is not None else BUILDERS[key](self.rng)
        model_id = next(self._model_counter)
        self._models.setdefault(family or key, []).append((model_id, model))
        self._by_id[model_id] = model
        return model_id, model

    def model(self, key: str, build=None, family: str | None = None) -> tuple[int, ObjectModel]:
        """With probability ``copy_share`` an earlier model of the family (an exact copy), else a new one."""
        pool = self._models.get(family or key, [])
        if pool and self.rng.random() < self.params.copy_share:
            return pool[int(self.rng.integers(len(pool)))]
        return self.new_model(key, build, family)

    def model_of(self, obj: SceneObject) -> ObjectModel:
        return self._by_id[obj.model_id]

    def top_of(self, obj: SceneObject) -> _Support | None:
        return next((t for t in self.supports if t.obj is obj), None)

    # -- placing --------------------------------------------------------------
    def _add(self, model: ObjectModel, model_id: int, room: Room, xz, yaw: float, y: float = 0.0, allow_on=None,
             on_grid: bool = True) -> SceneObject | None:
        parts = [transformed(p, yaw, (xz[0], y, xz[1])) for p in model.parts]
        if on_grid and model.placement not in ("floor_flat", "wall_mount", "top"):
            if not self.grid.try_place(parts, allow_on=allow_on, keep_reachable=model.category in KEEP_REACHABLE):
                return None
        elif on_grid and model.placement == "wall_mount" and model.category in GOAL_CATEGORIES:
            if not self.grid.keep_within_reach(parts):
                return None
        obj = SceneObject(self.next_id(), model.category, model.raw_label, room.index, parts, model.textures,
                          (float(xz[0]), float(y), float(xz[1])), float(yaw), model_id)
        if any(o.model_id == model_id for o in self.scene.objects):
            self.stats["copies"] += 1
        self.scene.objects.append(obj)
        if model.support_height > 0 and model.category in ("table", "desk", "cabinet"):
            w, d = model.footprint
            self.supports.append(_Support(obj, model.support_height, w / 2, d / 2))
        return obj

    def place(self, model: ObjectModel, model_id: int, room: Room, attempts: int = 40) -> SceneObject | None:
        width, depth = model.footprint
        for _ in range(attempts):
            try:
                if model.placement in ("wall", "support"):
                    xz, yaw = _wall_pose(self.rng, room, depth, width)
                elif model.placement == "wall_mount":
                    xz, yaw = _wall_pose(self.rng, room, depth, width)
                    if self._near_door(xz, width):
                        continue
                    placed = self._add(model, model_id, room, xz, yaw, self.rng.uniform(*model.mount_height))
                    if placed is not None:
                        return placed
                    continue
                else:
                    xz, yaw = _free_pose(self.rng, room, max(width, depth) / 2, model.category in ("chair", "plant"))
            except ValueError:  # the room is too small for this object along that wall
                continue
            if model.placement == "support":
                continue
            placed = self._add(model, model_id, room, xz, yaw)
            if placed is not None:
                return placed
        return None

    def place_systematic(self, model: ObjectModel, model_id: int, room: Room, step: float = 0.1) -> SceneObject | None:
        """The first pose that fits on a regular sweep of the room (along its walls, or over its floor)."""
        width, depth = model.footprint
        if model.placement in ("wall", "wall_mount", "support"):
            for side in range(4):
                lo, hi = _wall_span(room, side, width)
                for along in np.arange(lo, hi + 1e-9, step):
                    xz, yaw = _wall_pose_at(room, side, float(along), depth)
                    if model.placement == "wall_mount":
                        if self._near_door(xz, width):
                            continue
                        placed = self._add(model, model_id, room, xz, yaw, float(np.mean(model.mount_height)))
                        if placed is not None:
                            return placed
                        continue
                    placed = self._add(model, model_id, room, xz, yaw)
                    if placed is not None:
                        return placed
            return None
        radius = max(width, depth) / 2
        for x in np.arange(room.x0 + radius + 0.2, room.x1 - radius - 0.2 + 1e-9, 2 * step):
            for z in np.arange(room.z0 + radius + 0.2, room.z1 - radius - 0.2 + 1e-9, 2 * step):
                for quarter in range(4):
                    placed = self._add(model, model_id, room, (float(x), float(z)), quarter * math.pi / 2)
                    if placed is not None:
                        return placed
        return None

    def place_key(self, category: str, room: Room, build=None, family: str | None = None, redraws: int = 3
                  ) -> SceneObject | None:
        """A key piece: random poses, then a systematic sweep, then redrawn models; logged in the stats."""
        if build is None and category in KEY_BUILDS:
            family, build = KEY_BUILDS[category][0], (lambda: KEY_BUILDS[category][1](self.rng))
        for draw in range(redraws + 1):
            model_id, model = self.model(category, build, family) if draw == 0 else self.new_model(category, build, family)
            placed = self.place(model, model_id, room, self.params.key_piece_attempts if draw == 0 else 10)
            how = "random pose"
            if placed is None:
                placed = self.place_systematic(model, model_id, room)
                how = "systematic sweep"
            if placed is not None:
                self.stats["key_pieces"].append({"room": room.index, "kind": room.kind, "category": category,
                                                 "object_id": placed.object_id, "how": how, "redraws": draw})
                return placed
        self.stats["key_pieces"].append({"room": room.index, "kind": room.kind, "category": category, "object_id": None,
                                         "how": f"failed: {self.grid.last_failure or 'no pose fits'}", "redraws": redraws})
        return None

    def _near_door(self, xz, width: float) -> bool:
        for door in self.scene.plan.doors:
            along = xz[0] if door.axis == "x" else xz[1]
            across = xz[1] if door.axis == "x" else xz[0]
            if abs(across - door.line) < 0.3 and abs(along - door.centre) < door.width / 2 + width / 2 + 0.1:
                return True
        return False

    def place_on(self, support: SceneObject, support_height: float, model: ObjectModel, model_id: int) -> SceneObject | None:
        """``model`` centred on top of ``support`` (a TV on its cabinet, a monitor on its desk)."""
        placed = self._add(model, model_id, self.scene.plan.rooms[support.region_id], (support.position[0], support.position[2]),
                           support.yaw, support.position[1] + support_height, allow_on=self.grid.footprint(support.parts))
        top = self.top_of(support)
        if placed is not None and top is not None:
            w, d = model.footprint
            top.items.append((0.0, 0.0, math.hypot(w, d) / 2))
        return placed

    def place_on_top(self, top: _Support, model: ObjectModel, model_id: int, local: tuple[float, float] | None = None,
                     attempts: int = 12) -> SceneObject | None:
        """``model`` somewhere free on ``top`` (or at ``local`` if that is free); nothing on the floor changes."""
        w, d = model.footprint
        radius = math.hypot(w, d) / 2
        room = self.scene.plan.rooms[top.obj.region_id]
        for k in range(attempts):
            if local is not None and k == 0:
                u, v = local
            else:
                if top.half_width < w / 2 + 0.02 or top.half_depth < d / 2 + 0.02:
                    return None
                u = self.rng.uniform(-top.half_width + w / 2 + 0.02, top.half_width - w / 2 - 0.02)
                v = self.rng.uniform(-top.half_depth + d / 2 + 0.02, top.half_depth - d / 2 - 0.02)
            if any(math.hypot(u - a, v - b) < radius + r for a, b, r in top.items):
                continue
            origin = top.obj.position
            x, y, z = _local_to_world((origin[0], origin[1] + top.height, origin[2]), top.obj.yaw, (u, 0.0, v))
            top.items.append((u, v, radius))
            return self._add(model, model_id, room, (x, z), top.obj.yaw + self.rng.uniform(-0.4, 0.4), y)
        return None

    def place_relative(self, anchor: SceneObject, model: ObjectModel, model_id: int, local, yaw_offset: float = 0.0
                       ) -> SceneObject | None:
        """``model`` at a point of ``anchor``'s local frame (a nightstand beside a bed)."""
        x, _, z = _local_to_world(anchor.position, anchor.yaw, local)
        return self._add(model, model_id, self.scene.plan.rooms[anchor.region_id], (x, z), anchor.yaw + yaw_offset)

    def count(self, low: int, high: int) -> int:
        return int(self.rng.integers(low, high + 1))

    def put(self, category: str, room: Room, n: int = 1, matching: bool = False) -> list[SceneObject]:
        """``n`` pieces of ``category`` in ``room``; ``matching``: all of one model (a pair of plants)."""
        placed = []
        shared = self.model(category) if matching and n > 1 else None
        for _ in range(n):
            model_id, model = shared if shared is not None else self.model(category)
            obj = self.place(model, model_id, room)
            if obj is not None:
                placed.append(obj)
        return placed

    # -- sets -----------------------------------------------------------------
    def place_table_with_chairs(self, room: Room, chair_range: tuple[int, int]) -> None:
        """A dining table and its chairs, all of one chair model; the stats say when chairs are missing."""
        wanted = self.count(*chair_range)
        record = {"room": room.index, "kind": room.kind, "chairs_requested": wanted, "chairs_placed": 0, "why_short": ""}
        self.stats["dining_sets"].append(record)
        # Long enough for the chairs (widest chair 0.58 m, 0.08 m apart), the ends seating one each.
        per_side_needed = math.ceil(wanted / 2) if wanted <= 4 else math.ceil((wanted - 2) / 2)
        table_id, table = self.new_model("table", lambda: build_table(self.rng, "dining", min(2.2, per_side_needed * 0.66 - 0.1)),
                                         "table:dining")
        tw, td = table.footprint
        # With its chairs the set needs (tw + 1.2) x (td + 1.2) m plus a passage: its long side along the room's.
        along_x = room.width >= room.depth
        half_x, half_z = (tw / 2 + 0.65, td / 2 + 0.65) if along_x else (td / 2 + 0.65, tw / 2 + 0.65)
        if room.width < 2 * half_x or room.depth < 2 * half_z:
            record["why_short"] = f"room {room.width:.1f} x {room.depth:.1f} m is too small for a {tw:.2f} m table and chairs"
            return
        chair_id, chair = self.new_model("chair")
        cw, cd = chair.footprint
        pitch = cw + 0.08  # metres between neighbouring seats
        seats_per_side = max(1, int((tw + 0.1) // pitch))  # chairs side by side along a long edge
        per_side = min(seats_per_side, max(1, (wanted + 1) // 2))
        slots = []  # (local x, local z, yaw offset): both long sides, then the two ends
        for side in (-1, 1):
            for k in range(per_side):
                slots.append(((k - (per_side - 1) / 2) * pitch, side * (td / 2 + cd / 2), 0.0 if side < 0 else math.pi))
        for end in (-1, 1):
            slots.append((end * (tw / 2 + cd / 2), 0.0, -end * math.pi / 2))
        # Trial layouts on the occupancy grid only; the one seating most chairs is placed for real.
        best: tuple[list, list[str]] | None = None
        saved = self.grid.snapshot()
        for attempt in range(TABLE_LAYOUT_ATTEMPTS):
            x = self.rng.uniform(room.x0 + half_x, room.x1 - half_x)
            z = self.rng.uniform(room.z0 + half_z, room.z1 - half_z)
            yaw = (0.0 if along_x else math.pi / 2) + (math.pi if self.rng.random() < 0.5 else 0.0)
            if not self.grid.try_place([transformed(p, yaw, (x, 0.0, z)) for p in table.parts], keep_reachable=True):
                continue
            layout, failures = [(table, table_id, (x, z), yaw)], []
            for lx, lz, yaw_offset in slots:
                if len(layout) > wanted:
                    break
                for push in (self.rng.uniform(0.0, 0.25), 0.0, 0.15):
                    # Pushed out from the table edge by ``push`` along the seat's own axis.
                    nx, nz = (0.0, math.copysign(1.0, lz)) if lz else (math.copysign(1.0, lx), 0.0)
                    wx, _, wz = _local_to_world((x, 0.0, z), yaw, (lx + nx * push, 0.0, lz + nz * push))
                    chair_yaw = yaw + yaw_offset + self.rng.uniform(-0.15, 0.15)
                    if self.grid.try_place([transformed(p, chair_yaw, (wx, 0.0, wz)) for p in chair.parts], keep_reachable=True):
                        layout.append((chair, chair_id, (wx, wz), chair_yaw))
                        break
                else:
                    failures.append(self.grid.last_failure)
            self.grid.restore(saved)
            if best is None or len(layout) > len(best[0]):
                best = (layout, failures)
            if len(layout) > wanted:
                break
        if best is None:
            record["why_short"] = f"no free spot for the table ({self.grid.last_failure})"
            return
        layout, failures = best
        objects = [self._add(model, model_id, room, xz, yaw) for model, model_id, xz, yaw in layout]
        record["chairs_placed"] = sum(o is not None for o in objects[1:])
        if record["chairs_placed"] < wanted:
            why = [f"a {tw:.2f} m table seats {len(slots)}"] if len(slots) < wanted else []
            why += sorted(set(failures))
            record["why_short"] = "; ".join(why) + f" (best of {TABLE_LAYOUT_ATTEMPTS} table spots)"
        if objects[0] is not None:
            self._dress_top(objects[0], self.count(0, 3))

    def place_desk_set(self, room: Room, model: tuple | None = None) -> tuple | None:
        """Desk, monitor, keyboard and chair; ``model`` (from an earlier set) makes it a matching copy."""
        desk_id, desk, monitor_id, monitor, chair_id, chair = model or (
            *self.model("desk"), *self.model("tv_monitor", lambda: build_tv_monitor(self.rng, "monitor"), "tv_monitor:monitor"),
            *self.model("chair"))
        placed = self.place(desk, desk_id, room)
        if placed is None:
            return None
        self.place_on(placed, desk.support_height, monitor, monitor_id)
        top = self.top_of(placed)
        _, dd = desk.footprint
        keyboard_id, keyboard = self.model("keyboard")
        self.place_on_top(top, keyboard, keyboard_id, local=(0.0, dd / 2 - 0.12), attempts=1)
        if self.rng.random() < 0.3:
            laptop_id, laptop = self.model("laptop")
            self.place_on_top(top, laptop, laptop_id)
        dist = dd / 2 + 0.3 + self.rng.uniform(0.0, 0.2)
        self.place_relative(placed, chair, chair_id, (0.0, 0.0, dist), math.pi + self.rng.uniform(-0.4, 0.4))
        return desk_id, desk, monitor_id, monitor, chair_id, chair

    def place_tv(self, room: Room, key: bool = False) -> SceneObject | None:
        """A TV on a cabinet, or on the wall (where the cabinet does not fit, too)."""
        if self.rng.random() < 0.35:
            return self.place_key("tv_monitor", room) if key else self._place_new("tv_monitor", room, *KEY_BUILDS["tv_monitor"])
        cabinet_id, cabinet = self.model("cabinet")
        placed = self.place(cabinet, cabinet_id, room, 60 if key else 40)
        if placed is not None:
            tv_id, tv = self.model("tv_monitor", lambda: build_tv_monitor(self.rng, "stand"), "tv_monitor:stand")
            on = self.place_on(placed, cabinet.support_height, tv, tv_id)
            if on is not None:
                if key:
                    self.stats["key_pieces"].append({"room": room.index, "kind": room.kind, "category": "tv_monitor",
                                                     "object_id": on.object_id, "how": "on a cabinet", "redraws": 0})
                return on
        return self.place_key("tv_monitor", room) if key else self._place_new("tv_monitor", room, *KEY_BUILDS["tv_monitor"])

    def _place_new(self, category: str, room: Room, family: str | None = None, builder=None) -> SceneObject | None:
        model_id, model = self.model(category, (lambda: builder(self.rng)) if builder else None, family)
        return self.place(model, model_id, room)

    def place_bed(self, room: Room, twin: bool) -> list[SceneObject]:
        """A bed (the room's key piece), with a twin beside it, nightstands and lamps, pillows on it."""
        bed = self.place_key("bed", room)
        if bed is None:
            return []
        beds = [bed]
        model = self.model_of(bed)
        bw, bl = model.footprint
        if twin:
            for side in (1, -1):
                twin_bed = self.place_relative(bed, model, bed.model_id, (side * (bw + 0.8), 0.0, 0.0))
                if twin_bed is not None:
                    beds.append(twin_bed)
                    break
        stand_id, stand = self.model("nightstand")
        lamp_id, lamp = self.model("lamp")
        sw, sd = stand.footprint
        for b in beds:
            for side in (-1, 1):
                if self.rng.random() < 0.7:
                    placed = self.place_relative(b, stand, stand_id, (side * (bw / 2 + sw / 2 + 0.05), 0.0, -bl / 2 + sd / 2))
                    if placed is not None and self.rng.random() < 0.8:
                        self.place_on_top(self.top_of(placed), lamp, lamp_id, local=(0.0, 0.0), attempts=1)
            pillow_id, pillow = self.model("pillow", lambda: build_pillow(self.rng, model.extras.get("pillow_width", 0.55)))
            for spot in model.extras.get("pillow_spots", []):
                self._add(pillow, pillow_id, room, _xz(_local_to_world(b.position, b.yaw, spot)), b.yaw,
                          b.position[1] + spot[1])
        return beds

    def dress_sofa(self, sofa: SceneObject | None) -> None:
        """Cushions against a sofa's back, of one model per sofa."""
        if sofa is None:
            return
        model = self.model_of(sofa)
        cushion_id, cushion = self.model("cushion")
        for spot in model.extras.get("cushion_spots", []):
            if self.rng.random() < 0.6:
                x, y, z = _local_to_world(sofa.position, sofa.yaw, spot)
                self._add(cushion, cushion_id, self.scene.plan.rooms[sofa.region_id], (x, z),
                          sofa.yaw + self.rng.uniform(-0.2, 0.2), y)

    def _dress_top(self, support: SceneObject, n: int) -> None:
        top = self.top_of(support)
        for _ in range(n if top is not None else 0):
            model_id, model = self.model(TOP_CLUTTER[int(self.rng.integers(len(TOP_CLUTTER)))])
            self.place_on_top(top, model, model_id)

    # -- rooms ----------------------------------------------------------------
    def furnish(self, room: Room, has_dining_room: bool, borrowed_keys: tuple[str, ...] = ()) -> None:
        """Furnish ``room``: its key pieces, then ``borrowed_keys`` (key pieces of room kinds the floor
        lacks: the bed of a studio), then its sets and other furniture."""
        put = lambda category, n=1, matching=False: self.put(category, room, n, matching)  # noqa: E731
        borrow = lambda: [self.place_key(category, room) for category in borrowed_keys]  # noqa: E731
        if room.kind == "living":
            sofa = self.place_key("sofa", room)
            self.dress_sofa(sofa)
            if self.rng.random() < 0.7:  # a second sofa: of the same model (a suite) or another
                if sofa is not None and self.rng.random() < 0.5:
                    self.dress_sofa(self.place(self.model_of(sofa), sofa.model_id, room))
                else:
                    for obj in put("sofa"):
                        self.dress_sofa(obj)
            self.place_tv(room, key=True)
            borrow()
            if not has_dining_room and room.area >= 20.0:  # an open-plan dining corner
                self.place_table_with_chairs(room, self.params.chairs_per_dining_table)
            put("rug")
            coffee_id, coffee = self.new_model("table", lambda: build_table(self.rng, "coffee"), "table:coffee")
            table = self.place(coffee, coffee_id, room)
            if table is not None:
                self._dress_top(table, self.count(0, 2))
            put("plant", self.count(1, 2), matching=self.rng.random() < 0.6)
            put("chair", self.count(1, 2), matching=True)  # a pair of armchairs
            put("shelf", self.count(0, 1))
            put("picture", self.count(1, 2))
        elif room.kind == "bedroom":
            self.place_bed(room, twin=room.area >= 12.0 and self.rng.random() < 0.3)
            borrow()
            if self.rng.random() < 0.5:
                self.place_desk_set(room)
            if self.rng.random() < 0.5:
                self.place_tv(room)
            put("plant", self.count(0, 1))
            put("cabinet", self.count(0, 1))
            put("chair", self.count(0, 1))
            put("picture", self.count(1, 2))
            put("rug", self.count(0, 1))
        elif room.kind == "bathroom":
            self.place_key("toilet", room)
            borrow()
            put("plant", self.count(0, 1))
            put("cabinet", self.count(0, 1))
            put("picture", self.count(0, 1))
            put("basket", self.count(0, 1))
        elif room.kind == "dining":
            borrow()
            self.place_table_with_chairs(room, self.params.chairs_per_dining_table)
            put("plant", self.count(1, 2), matching=self.rng.random() < 0.6)
            put("cabinet", self.count(0, 1))
            put("picture", self.count(1, 2))
        elif room.kind == "office":
            borrow()
            first = self.place_desk_set(room)
            self.place_desk_set(room, first if first is not None and self.rng.random() < 0.7 else None)
            put("shelf", self.count(1, 2), matching=True)
            put("plant", self.count(0, 1))
            put("chair", self.count(0, 1))
            put("picture", self.count(0, 1))
        else:
            raise ValueError(f"unknown room kind {room.kind!r}")
        # Rooms get more furniture with their floor area, as real homes do.
        pool = EXTRA_FURNITURE[room.kind]
        extra = room.area * self.params.extra_furniture_per_m2
        for _ in range(int(extra) + int(self.rng.random() < extra - int(extra))):
            category = pool[int(self.rng.integers(len(pool)))]
            placed = put(category)
            if placed and category in ("table", "cabinet"):
                self._dress_top(placed[0], self.count(0, 2))
            elif placed and category == "sofa":
                self.dress_sofa(placed[0])

    def clutter(self, room: Room) -> None:
        """Small things, ``clutter_per_m2`` of them per m^2 on average: most on tops, the rest on the floor."""
        tops = [t for t in self.supports if t.obj.region_id == room.index]
        for _ in range(int(self.rng.poisson(room.area * self.params.clutter_per_m2))):
            if tops and self.rng.random() < ON_TOP_SHARE:
                model_id, model = self.model(TOP_CLUTTER[int(self.rng.integers(len(TOP_CLUTTER)))])
                self.place_on_top(tops[int(self.rng.integers(len(tops)))], model, model_id, attempts=4)
            else:
                model_id, model = self.model(FLOOR_CLUTTER[int(self.rng.integers(len(FLOOR_CLUTTER)))])
                self.place(model, model_id, room, attempts=10)

    def ensure_categories(self) -> None:
        """Place any goal category the floor still lacks in the most suitable room that takes it."""
        rooms = self.scene.plan.rooms
        for category in GOAL_CATEGORIES:
            if category in self.scene.categories():
                continue
            for kind in FALLBACK_ROOMS[category]:
                candidates = sorted((r for r in rooms if r.kind == kind), key=lambda r: -r.area)
                placed = next((p for p in (self.place_key(category, r) for r in candidates) if p is not None), None)
                if placed is not None:
                    self.stats["fallbacks"].append({"category": category, "room": placed.region_id, "kind": kind})
                    break
            else:
                self.stats["fallbacks"].append({"category": category, "room": None, "kind": None})


def _xz(point) -> tuple[float, float]:
    return point[0], point[2]


def generate_scene(scene_id: str, seed: int, params: SceneParams) -> Scene:
    """A furnished single-floor scene, a pure function of (seed, params).

    ``scene.stats`` records what the furnisher did: every key piece and how it was placed (or why
    not), dining sets with the chairs asked for and placed (and why fewer), goal categories placed
    outside their usual room, the number of copies, and the objects per category.
    """
    rng = np.random.default_rng(seed)
    plan = generate_floor_plan(rng, params.area_m2, params.rooms, params.door_width,
                               second_bathroom_probability=params.second_bathroom_probability)
    scene = Scene(scene_id, plan, wall_height=params.wall_height)
    counter = iter(range(1, 1_000_000))
    next_id = lambda: next(counter)  # noqa: E731
    scene.objects.extend(_structure(rng, plan, params.wall_height, next_id))
    furnisher = _Furnisher(rng, scene, params, next_id)
    has_dining_room = any(r.kind == "dining" for r in plan.rooms)
    # Key pieces of room kinds the floor lacks go, first thing, to the most suitable room it has.
    kinds = {r.kind for r in plan.rooms}
    borrowed: dict[int, list[str]] = {}
    for kind, categories in KEY_PIECES.items():
        for category in categories if kind not in kinds else ():
            host = next((k for k in FALLBACK_ROOMS[category] if k in kinds), None)
            if host is not None:
                room = max((r for r in plan.rooms if r.kind == host), key=lambda r: r.area)
                borrowed.setdefault(room.index, []).append(category)
    for room in sorted(plan.rooms, key=lambda r: -r.area):
        furnisher.furnish(room, has_dining_room, tuple(borrowed.get(room.index, ())))
    furnisher.ensure_categories()
    for room in sorted(plan.rooms, key=lambda r: -r.area):
        furnisher.clutter(room)
    counts: dict[str, int] = {}
    for o in scene.objects:
        counts[o.category] = counts.get(o.category, 0) + 1
    scene.stats = {**furnisher.stats, "objects": len(scene.objects), "per_category": dict(sorted(counts.items())),
                   "missing_categories": [c for c in GOAL_CATEGORIES if c not in counts]}
    return scene
