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
from .furniture import BUILDERS, ObjectModel, build_table, build_tv_monitor
from .layout import FloorPlan, Room, Wall, generate_floor_plan
from .mesh import Primitive, bounds_of, box, surface_area, transformed

WALL_THICKNESS = 0.10  # metres
DOOR_HEIGHT = 2.10  # metres
PLACEMENT_CELL = 0.05  # metres, the grid that keeps furniture apart and the floor connected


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

    def goal_objects(self) -> list[SceneObject]:
        return [o for o in self.objects if o.is_goal]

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
        for room in plan.rooms:
            self._fill_rect(self.floor, room.x0 + margin, room.z0 + margin, room.x1 - margin, room.z1 - margin)
        self.occupied = np.zeros(self.shape, bool)
        self.keep_free = np.zeros(self.shape, bool)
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

    def try_place(self, parts: list[Primitive], allow_on: np.ndarray | None = None) -> bool:
        """Occupy the parts' footprint if it is on the floor, clear of others and keeps the floor connected."""
        foot = self.footprint(parts)
        if not foot.any():
            return True
        inside = (foot & ~self.floor).sum() == 0
        overlap = foot & (self.occupied if allow_on is None else self.occupied & ~allow_on)
        if not inside or overlap.any() or (foot & self.keep_free).any():
            return False
        before = self.free_space(self.occupied)
        after = self.free_space(self.occupied | foot)
        labels, count = ndimage.label(after)
        if count == 0:
            return False
        largest = np.bincount(labels.ravel())[1:].max()
        # Nothing but slivers may be cut off the main free region.
        if after.sum() - largest > 0.02 * before.sum():
            return False
        self.occupied |= foot
        return True


# What large rooms get more of, by room kind (drawn uniformly, repeats allowed).
EXTRA_FURNITURE = {
    "living": ("chair", "plant", "cabinet", "shelf", "sofa", "table", "picture"),
    "bedroom": ("chair", "plant", "cabinet", "shelf", "picture"),
    "bathroom": ("plant", "cabinet", "picture"),
    "dining": ("chair", "plant", "cabinet", "shelf"),
    "office": ("chair", "plant", "cabinet", "shelf"),
}


def _wall_pose(rng: np.random.Generator, room: Room, depth: float, width: float, lift: float = 0.0):
    """A placement with the object's back against one of the room's walls, facing in."""
    side = int(rng.integers(4))
    off = WALL_THICKNESS / 2 + depth / 2 + 0.02 + lift
    span = room.width if side < 2 else room.depth
    if span < width + 0.2:
        raise ValueError("wall too short for the object")
    if side == 0:  # wall at z0, facing +z
        along = rng.uniform(room.x0 + width / 2 + 0.1, room.x1 - width / 2 - 0.1)
        return (along, room.z0 + off), 0.0
    if side == 1:  # wall at z1, facing -z
        along = rng.uniform(room.x0 + width / 2 + 0.1, room.x1 - width / 2 - 0.1)
        return (along, room.z1 - off), math.pi
    if side == 2:  # wall at x0, facing +x
        along = rng.uniform(room.z0 + width / 2 + 0.1, room.z1 - width / 2 - 0.1)
        return (room.x0 + off, along), math.pi / 2
    along = rng.uniform(room.z0 + width / 2 + 0.1, room.z1 - width / 2 - 0.1)
    return (room.x1 - off, along), -math.pi / 2


def _free_pose(rng: np.random.Generator, room: Room, radius: float, any_yaw: bool):
    if min(room.width, room.depth) < 2 * (radius + 0.2):
        raise ValueError("room too small for the object")
    x = rng.uniform(room.x0 + radius + 0.2, room.x1 - radius - 0.2)
    z = rng.uniform(room.z0 + radius + 0.2, room.z1 - radius - 0.2)
    yaw = rng.uniform(-math.pi, math.pi) if any_yaw else float(rng.integers(4)) * math.pi / 2
    return (x, z), yaw


class _Furnisher:
    def __init__(self, rng: np.random.Generator, scene: Scene, params: SceneParams, next_id):
        self.rng = rng
        self.scene = scene
        self.params = params
        self.next_id = next_id
        self.grid = _Occupancy(scene.plan, params.clearance, params.agent_radius)

    def _add(self, model: ObjectModel, room: Room, xz, yaw: float, y: float = 0.0, allow_on=None) -> SceneObject | None:
        parts = [transformed(p, yaw, (xz[0], y, xz[1])) for p in model.parts]
        if model.placement != "floor_flat" and model.placement != "wall_mount":
            if not self.grid.try_place(parts, allow_on=allow_on):
                return None
        obj = SceneObject(self.next_id(), model.category, model.raw_label, room.index, parts, model.textures,
                          (float(xz[0]), float(y), float(xz[1])), float(yaw))
        self.scene.objects.append(obj)
        return obj

    def place(self, model: ObjectModel, room: Room, attempts: int = 40) -> SceneObject | None:
        width, depth = model.footprint
        for _ in range(attempts):
            try:
                if model.placement in ("wall", "support"):
                    xz, yaw = _wall_pose(self.rng, room, depth, width)
                elif model.placement == "wall_mount":
                    xz, yaw = _wall_pose(self.rng, room, depth, width)
                    if self._near_door(xz, width):
                        continue
                    y = self.rng.uniform(*model.mount_height)
                    return self._add(model, room, xz, yaw, y)
                else:
                    xz, yaw = _free_pose(self.rng, room, max(width, depth) / 2, model.category in ("chair", "plant"))
            except ValueError:  # the room is too small for this object along that wall
                continue
            if model.placement == "support":
                continue
            placed = self._add(model, room, xz, yaw)
            if placed is not None:
                return placed
        return None

    def _near_door(self, xz, width: float) -> bool:
        for door in self.scene.plan.doors:
            along = xz[0] if door.axis == "x" else xz[1]
            across = xz[1] if door.axis == "x" else xz[0]
            if abs(across - door.line) < 0.3 and abs(along - door.centre) < door.width / 2 + width / 2 + 0.1:
                return True
        return False

    def place_on(self, support: SceneObject, support_height: float, model: ObjectModel) -> SceneObject | None:
        return self._add(model, self.scene.plan.rooms[support.region_id], (support.position[0], support.position[2]),
                         support.yaw, support.position[1] + support_height, allow_on=self.grid.footprint(support.parts))

    def place_table_with_chairs(self, room: Room, chair_range: tuple[int, int]) -> None:
        table = build_table(self.rng, "dining")
        tw, td = table.footprint
        for _ in range(30):
            try:
                (x, z), yaw = _free_pose(self.rng, room, max(tw, td) / 2 + 0.6, any_yaw=False)
            except ValueError:  # the room is too small for a dining set
                return
            placed = self._add(table, room, (x, z), yaw)
            if placed is not None:
                break
        else:
            return
        n = int(self.rng.integers(chair_range[0], chair_range[1] + 1))
        seats = []  # (offset along the table's long axis, side) in the table frame
        per_side = max(1, n // 2)
        for side in (-1, 1):
            for k in range(per_side):
                seats.append(((k + 0.5) / per_side - 0.5) * tw * 0.9)
        c, s = math.cos(yaw), math.sin(yaw)
        for k, along in enumerate(seats[:n]):
            side = -1 if k < per_side else 1
            chair = BUILDERS["chair"](self.rng)
            cw, cd = chair.footprint
            dist = td / 2 + cd / 2 - 0.05 + self.rng.uniform(0.05, 0.3)
            lx, lz = along, side * dist
            wx, wz = x + c * lx + s * lz, z - s * lx + c * lz
            chair_yaw = yaw + (0.0 if side < 0 else math.pi) + self.rng.uniform(-0.25, 0.25)
            self._add(chair, room, (wx, wz), chair_yaw)

    def place_desk_set(self, room: Room) -> None:
        desk = BUILDERS["desk"](self.rng)
        placed = self.place(desk, room)
        if placed is None:
            return
        self.place_on(placed, desk.support_height, build_tv_monitor(self.rng, "monitor"))
        chair = BUILDERS["chair"](self.rng)
        _, dd = desk.footprint
        c, s = math.cos(placed.yaw), math.sin(placed.yaw)
        dist = dd / 2 + 0.3 + self.rng.uniform(0.0, 0.2)
        self._add(chair, room, (placed.position[0] + s * dist, placed.position[2] + c * dist),
                  placed.yaw + math.pi + self.rng.uniform(-0.4, 0.4))

    def place_tv(self, room: Room) -> None:
        if self.rng.random() < 0.35:
            self.place(build_tv_monitor(self.rng, "wall"), room)
            return
        cabinet = BUILDERS["cabinet"](self.rng)
        placed = self.place(cabinet, room)
        if placed is not None:
            self.place_on(placed, cabinet.support_height, build_tv_monitor(self.rng, "stand"))

    def count(self, low: int, high: int) -> int:
        return int(self.rng.integers(low, high + 1))

    def furnish(self, room: Room) -> None:
        put = lambda category, n=1: [self.place(BUILDERS[category](self.rng), room) for _ in range(n)]  # noqa: E731
        if room.kind == "living":
            put("sofa", self.count(1, 2))
            self.place_tv(room)
            put("rug")
            coffee = build_table(self.rng, "coffee")
            self.place(coffee, room)
            put("plant", self.count(1, 2))
            put("chair", self.count(1, 2))
            put("shelf", self.count(0, 1))
            put("picture", self.count(1, 2))
        elif room.kind == "bedroom":
            put("bed")
            if self.rng.random() < 0.6:
                self.place_desk_set(room)
            if self.rng.random() < 0.4:
                self.place_tv(room)
            put("plant", self.count(0, 1))
            put("cabinet", self.count(0, 1))
            put("picture", self.count(1, 2))
            put("rug", self.count(0, 1))
        elif room.kind == "bathroom":
            put("toilet")
            put("plant", self.count(0, 1))
            put("cabinet", self.count(0, 1))
            put("picture", self.count(0, 1))
        elif room.kind == "dining":
            self.place_table_with_chairs(room, self.params.chairs_per_dining_table)
            put("plant", self.count(1, 2))
            put("cabinet", self.count(0, 1))
            put("picture", self.count(1, 2))
        elif room.kind == "office":
            self.place_desk_set(room)
            self.place_desk_set(room)
            put("shelf", self.count(1, 2))
            put("plant", self.count(0, 1))
            put("chair", self.count(0, 1))
            put("picture", self.count(0, 1))
        else:
            raise ValueError(f"unknown room kind {room.kind!r}")
        # Large rooms get more furniture, as real homes do: one more piece per ~10 m^2 past 12 m^2.
        pool = EXTRA_FURNITURE[room.kind]
        for _ in range(max(0, int((room.area - 12.0) / 10.0))):
            put(pool[int(self.rng.integers(len(pool)))])


def generate_scene(scene_id: str, seed: int, params: SceneParams) -> Scene:
    """A furnished single-floor scene, a pure function of (seed, params)."""
    rng = np.random.default_rng(seed)
    plan = generate_floor_plan(rng, params.area_m2, params.rooms, params.door_width)
    scene = Scene(scene_id, plan, wall_height=params.wall_height)
    counter = iter(range(1, 1_000_000))
    next_id = lambda: next(counter)  # noqa: E731
    scene.objects.extend(_structure(rng, plan, params.wall_height, next_id))
    furnisher = _Furnisher(rng, scene, params, next_id)
    for room in sorted(plan.rooms, key=lambda r: -r.area):
        furnisher.furnish(room)
    return scene
