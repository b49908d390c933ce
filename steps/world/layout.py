"""Single-floor plans: rectangular rooms from a binary space partition, joined by doorways.

Coordinates are the habitat world's x (right) and z (towards the viewer of a top-down map's
bottom edge); the floor is y = 0. Rooms share boundary lines exactly; walls are centred on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

ROOM_TYPES = ("living", "bedroom", "bathroom", "dining", "office")


@dataclass
class Room:
    index: int
    x0: float
    z0: float
    x1: float
    z1: float
    kind: str = "living"

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.z1 - self.z0)

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def depth(self) -> float:
        return self.z1 - self.z0


@dataclass
class Door:
    room_a: int
    room_b: int
    axis: str  # "x": the wall runs along x (constant z); "z": the wall runs along z (constant x)
    line: float  # the constant coordinate of the wall
    centre: float  # position of the door centre along the wall
    width: float


@dataclass
class Wall:
    """One wall segment on a room boundary (door gaps cut out later)."""

    axis: str
    line: float
    start: float
    end: float
    room: int  # the room that owns (emits) it
    doors: list[Door] = field(default_factory=list)


@dataclass
class FloorPlan:
    rooms: list[Room]
    doors: list[Door]
    walls: list[Wall]

    @property
    def area(self) -> float:
        return sum(r.area for r in self.rooms)

    def bounds(self) -> tuple[float, float, float, float]:
        return (min(r.x0 for r in self.rooms), min(r.z0 for r in self.rooms),
                max(r.x1 for r in self.rooms), max(r.z1 for r in self.rooms))


def _split(rng: np.random.Generator, rect, count: int, min_side: float) -> list[tuple]:
    """Recursively split a rectangle (x0, z0, x1, z1) into ``count`` leaves."""
    if count <= 1:
        return [rect]
    x0, z0, x1, z1 = rect
    w, d = x1 - x0, z1 - z0
    along_x = w > d if abs(w - d) > 0.5 else bool(rng.random() < 0.5)
    side = w if along_x else d
    if side < 2 * min_side:
        along_x = not along_x
        side = w if along_x else d
        if side < 2 * min_side:
            return [rect]
    left_count = count // 2
    fraction = left_count / count
    cut = np.clip(rng.uniform(fraction - 0.12, fraction + 0.12), min_side / side, 1 - min_side / side)
    cut = round(float(cut * side) * 10) / 10  # on a 10 cm grid
    if along_x:
        a, b = (x0, z0, x0 + cut, z1), (x0 + cut, z0, x1, z1)
    else:
        a, b = (x0, z0, x1, z0 + cut), (x0, z0 + cut, x1, z1)
    return _split(rng, a, left_count, min_side) + _split(rng, b, count - left_count, min_side)


def _shared_boundaries(rooms: list[Room]):
    """Yield (i, j, axis, line, start, end) for every pair of rooms sharing a wall interval."""
    for i, a in enumerate(rooms):
        for j in range(i + 1, len(rooms)):
            b = rooms[j]
            for line_a, line_b, axis in ((a.x1, b.x0, "z"), (a.x0, b.x1, "z"), (a.z1, b.z0, "x"), (a.z0, b.z1, "x")):
                if abs(line_a - line_b) > 1e-6:
                    continue
                if axis == "z":
                    start, end = max(a.z0, b.z0), min(a.z1, b.z1)
                else:
                    start, end = max(a.x0, b.x0), min(a.x1, b.x1)
                if end - start > 1e-6:
                    yield i, j, axis, line_a, start, end


def generate_floor_plan(
    rng: np.random.Generator,
    area_range: tuple[float, float],
    room_count_range: tuple[int, int],
    door_width: float,
    min_room_side: float = 2.4,
    drop_corner_probability: float = 0.4,
    second_bathroom_probability: float = 0.0,
) -> FloorPlan:
    """Rooms partitioning a rectangle (possibly an L shape), a spanning tree of doors plus extras."""
    target_area = rng.uniform(*area_range)
    room_count = int(rng.integers(room_count_range[0], room_count_range[1] + 1))
    drop_corner = room_count >= 4 and rng.random() < drop_corner_probability
    total_rooms = room_count + (1 if drop_corner else 0)
    outer_area = target_area * total_rooms / room_count
    aspect = rng.uniform(1.0, 1.6)
    width = round(math.sqrt(outer_area * aspect) * 10) / 10
    depth = round(outer_area / width * 10) / 10
    leaves = _split(rng, (0.0, 0.0, width, depth), total_rooms, min_room_side)
    if drop_corner and len(leaves) > 3:
        corners = [k for k, (x0, z0, x1, z1) in enumerate(leaves)
                   if (x0 == 0.0 or x1 == width) and (z0 == 0.0 or z1 == depth)]
        leaves.pop(corners[int(rng.integers(len(corners)))])
    # Centre the floor on the origin.
    cx, cz = width / 2, depth / 2
    rooms = [Room(k, x0 - cx, z0 - cz, x1 - cx, z1 - cz) for k, (x0, z0, x1, z1) in enumerate(leaves)]
    _assign_kinds(rng, rooms, second_bathroom_probability)

    shared = list(_shared_boundaries(rooms))
    candidates = [s for s in shared if s[5] - s[4] >= door_width + 0.8]
    # Random spanning tree over rooms by doors (Kruskal on shuffled candidates), plus a few loops.
    parent = list(range(len(rooms)))

    def find(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    order = rng.permutation(len(candidates))
    doors: list[Door] = []
    for k in order:
        i, j, axis, line, start, end = candidates[k]
        joined = find(i) != find(j)
        if joined or rng.random() < 0.25:
            parent[find(i)] = find(j)
            centre = rng.uniform(start + door_width / 2 + 0.4, end - door_width / 2 - 0.4)
            doors.append(Door(i, j, axis, line, round(float(centre), 2), door_width))
    roots = {find(k) for k in range(len(rooms))}
    if len(roots) > 1:
        raise RuntimeError("floor plan is not connected; try another seed or larger rooms")

    walls = _walls(rooms, shared, doors)
    return FloorPlan(rooms, doors, walls)


def _assign_kinds(rng: np.random.Generator, rooms: list[Room], second_bathroom_probability: float) -> None:
    by_area = sorted(rooms, key=lambda r: r.area)
    # The smallest room is a bathroom, the largest the living room, the rest drawn in order.
    by_area[0].kind = "bathroom"
    by_area[-1].kind = "living"
    rest = ["dining", "office", "bedroom"]
    rng.shuffle(rest)
    # Every floor with three rooms or more has a bedroom; a seventh room is a second bathroom, and
    # on floors of five rooms or more the second smallest is one with the given probability.
    rest = ["bedroom"] + rest + ["bathroom", "living"]
    if len(rooms) >= 5 and rng.random() < second_bathroom_probability:
        rest = ["bathroom"] + [k for k in rest if k != "bathroom"] + ["dining"]
    for room, kind in zip(by_area[1:-1], rest):
        room.kind = kind


def _walls(rooms: list[Room], shared, doors: list[Door]) -> list[Wall]:
    """Every room side split into intervals; shared intervals are emitted once, by the lower room."""
    walls: list[Wall] = []
    for room in rooms:
        sides = (("x", room.z0, room.x0, room.x1), ("x", room.z1, room.x0, room.x1),
                 ("z", room.x0, room.z0, room.z1), ("z", room.x1, room.z0, room.z1))
        for axis, line, start, end in sides:
            # Cut out intervals shared with a lower-indexed room (that room emits them).
            pieces = [(start, end)]
            for i, j, s_axis, s_line, s_start, s_end in shared:
                if s_axis != axis or abs(s_line - line) > 1e-6 or room.index not in (i, j):
                    continue
                other = j if i == room.index else i
                if other > room.index:
                    continue
                pieces = [p for a, b in pieces for p in ((a, min(b, s_start)), (max(a, s_end), b)) if p[1] - p[0] > 1e-6]
            for a, b in pieces:
                wall = Wall(axis, line, a, b, room.index)
                wall.doors = [d for d in doors if d.axis == axis and abs(d.line - line) < 1e-6 and a < d.centre < b]
                walls.append(wall)
    return walls
