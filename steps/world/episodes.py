"""IIN episodes for a synthetic scene, following the rules of habitat's IIN episode generator.

- View points: navigable points on a ``view_point_spacing`` grid within ``view_point_radius`` of
  the object's box (in the floor plane), facing the object centre (yaw only), each scored by
  ``iou``: the fraction of the object's pixels that are visible (unoccluded, in frame) from the
  agent's camera there, sorted descending.
- Image goals, as habitat's generator samples them: square pinhole cameras standing over
  navigable floor at a horizontal (floor-plane) distance from the object centre drawn from
  ``camera_distance_range`` (on a ``camera_distance_step`` grid: habitat's radii 0.5, 1.0, 1.5,
  2.0 m; uniformly over the floor area, so a radius in proportion to its length), ``camera_height_range`` above the floor, looking at the centre turned by an aim offset
  of up to ``look_at_jitter`` of the half field of view (objects need not be centred) and by up
  to ``yaw_jitter_deg`` of yaw and ``pitch_jitter_deg`` of pitch, with an integer HFOV; kept when
  ``min_object_coverage < object_coverage <= max_object_coverage`` and ``frame_coverage >
  frame_coverage_base + frame_coverage_slope * surface_area``, so that occluders and frame crops
  are allowed within those bounds. Coverage is counted on the object-id image of the very render
  that is the goal image.
- Episodes: a goal drawn uniformly over the scene's goals (``goal_draw: instance``, which puts
  episodes on categories in proportion to their instances, as the real datasets do) or a
  category first (``goal_draw: category``), then a navigable start whose geodesic distance to the
  nearest view point lies in ``geodesic_range`` and is at least ``min_geodesic_ratio`` times the
  Euclidean one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..datasets.iin import Episode, Goal, ImageGoal, ViewPoint
from ..geometry import look_at_rotation, matrix_to_quat, pose_matrix, quat_from_yaw
from .render import MeshRenderer
from .navgrid import NavGrid

AGENT_SENSOR_HFOV = 42.0  # degrees, the IIN v3 agent camera (480 wide x 640 tall)
AGENT_SENSOR_ASPECT = 480 / 640  # width / height
MAX_PITCH_DEG = 70.0  # goal cameras look at most this far up or down (the real data: -66 to +60)
EMPTY_BUDGET_FACTOR = 4  # an object with no goal image yet may use this many times the candidate budget
PREVIEW_MARGIN = 0.04  # object coverage a 128 px preview may read above the full image's


@dataclass(frozen=True)
class EpisodeParams:
    image_goals_per_object: int
    image_goal_candidates: int
    image_size: int
    hfov_range: tuple[int, int]
    camera_height_range: tuple[float, float]
    camera_distance_range: tuple[float, float]  # metres from the object centre, in the floor plane
    camera_distance_step: float  # metres between the radii drawn (0: any distance in the range)
    look_at_jitter: float  # share of the half field of view the aim may be off the object centre
    yaw_jitter_deg: float
    pitch_jitter_deg: float
    min_object_coverage: float
    max_object_coverage: float  # views showing more of the object are not kept (the real data has none above 0.94)
    frame_coverage_base: float
    frame_coverage_slope: float
    view_point_spacing: float
    view_point_radius: float
    view_point_iou_size: int
    geodesic_range: tuple[float, float]
    min_geodesic_ratio: float
    goal_draw: str  # "instance": a goal uniformly; "category": a category uniformly, then one of its goals
    sensor_height: float  # metres, the agent camera above the floor

    def __post_init__(self) -> None:
        if self.goal_draw not in ("instance", "category"):
            raise ValueError(f"world.episodes.goal_draw must be instance or category, got {self.goal_draw!r}")


@dataclass
class GoalObject:
    """What episode generation needs to know of a goal object."""

    object_id: int
    category: str
    raw_label: str
    aabb_min: np.ndarray  # [3]
    aabb_max: np.ndarray  # [3]
    surface_area: float  # m^2

    @property
    def centre(self) -> np.ndarray:
        return (self.aabb_min + self.aabb_max) / 2.0


def yaw_towards(source: np.ndarray, target: np.ndarray) -> float:
    """Yaw (about +y) of a camera at ``source`` looking towards ``target`` (level)."""
    d = np.asarray(target, np.float64) - np.asarray(source, np.float64)
    return math.atan2(-d[0], -d[2])


def _visible_fraction(renderer: MeshRenderer, c2w: np.ndarray, width: int, height: int, hfov: float, object_id: int,
                      occluders: set[int] | None = None) -> float:
    """Visible pixels of the object over its pixels when rendered alone (same camera); ``occluders``:
    the objects that can hide it (:meth:`MeshRenderer.objects_between`; None: all)."""
    alone = int((renderer.render(c2w, width, height, hfov, only_objects={object_id}).object_id == object_id).sum())
    if alone == 0:
        return 0.0
    visible = int((renderer.render(c2w, width, height, hfov, only_objects=occluders).object_id == object_id).sum())
    return visible / alone


def view_points(obj: GoalObject, grid: NavGrid, renderer: MeshRenderer, params: EpisodeParams) -> list[ViewPoint]:
    """Navigable view points around ``obj``, best visibility first."""
    step = params.view_point_spacing
    lo, hi = obj.aabb_min, obj.aabb_max
    xs = np.arange(math.floor((lo[0] - params.view_point_radius) / step), math.ceil((hi[0] + params.view_point_radius) / step) + 1) * step
    zs = np.arange(math.floor((lo[2] - params.view_point_radius) / step), math.ceil((hi[2] + params.view_point_radius) / step) + 1) * step
    height = params.view_point_iou_size
    width = max(4, int(round(height * AGENT_SENSOR_ASPECT)))
    points = []
    for x in xs:
        for z in zs:
            dx = max(lo[0] - x, 0.0, x - hi[0])
            dz = max(lo[2] - z, 0.0, z - hi[2])
            if math.hypot(dx, dz) > params.view_point_radius:
                continue
            position = np.array([x, grid.floor_height, z])
            if not grid.is_navigable(position):
                continue
            yaw = yaw_towards(position, obj.centre)
            quat = quat_from_yaw(yaw)
            eye = position + np.array([0.0, params.sensor_height, 0.0])
            iou = _visible_fraction(renderer, pose_matrix(eye, quat), width, height, AGENT_SENSOR_HFOV, obj.object_id,
                                    renderer.objects_between(eye, obj.aabb_min, obj.aabb_max))
            points.append(ViewPoint([float(v) for v in position], [float(v) for v in quat], float(iou)))
    points.sort(key=lambda v: -v.iou)
    return points


def goal_camera(image_goal: ImageGoal) -> np.ndarray:
    """Camera-to-world [4, 4] (habitat camera) of an image goal."""
    return pose_matrix(np.asarray(image_goal.position), np.asarray(image_goal.rotation))


def coverage(renderer: MeshRenderer, image_goal: ImageGoal, object_id: int, occluders: set[int] | None = None
             ) -> tuple[float, float, np.ndarray]:
    """(frame_coverage, object_coverage, goal RGB image [H, W, 3]) of an image goal.

    ``object_coverage`` is the fraction of the object's projection that the goal image shows: the
    visible-to-unoccluded ratio in frame, times the in-frame share of the object's projection on an
    image plane three times as wide (rendered at a quarter of the resolution). ``occluders``
    (:meth:`MeshRenderer.objects_between`) leaves out objects that cannot hide the object: the
    coverages are the same, the RGB image then lacks them (None: the whole scene).
    """
    c2w = goal_camera(image_goal)
    h, w = image_goal.image_dimensions
    hfov = float(image_goal.hfov)
    full = renderer.render(c2w, w, h, hfov, only_objects=occluders)
    visible = int((full.object_id == object_id).sum())
    frame_coverage = visible / float(w * h)
    if visible == 0:
        return 0.0, 0.0, full.rgb
    alone = int((renderer.render(c2w, w, h, hfov, only_objects={object_id}).object_id == object_id).sum())
    wide_hfov = math.degrees(2 * math.atan(3 * math.tan(math.radians(hfov) / 2)))
    ws, hs = max(12, (3 * w) // 4 // 3 * 3), max(12, (3 * h) // 4 // 3 * 3)
    wide = renderer.render(c2w, ws, hs, wide_hfov, only_objects={object_id}).object_id == object_id
    total_wide = int(wide.sum())
    inside_wide = int(wide[hs // 3 : 2 * hs // 3, ws // 3 : 2 * ws // 3].sum())
    in_frame_share = inside_wide / total_wide if total_wide else 0.0
    object_coverage = (visible / alone if alone else 0.0) * in_frame_share
    return frame_coverage, object_coverage, full.rgb


def camera_radii(params: EpisodeParams) -> np.ndarray | None:
    """The horizontal camera distances drawn from ([K] metres), or None for any in the range."""
    low, high = params.camera_distance_range
    if params.camera_distance_step <= 0:
        return None
    return np.arange(low, high + 1e-9, params.camera_distance_step)


def camera_radius(rng: np.random.Generator, radii: np.ndarray | None, params: EpisodeParams) -> float:
    """A horizontal camera distance, uniform over the floor area around the object: a radius of
    ``radii`` with probability in proportion to it (any radius in the range: density ~ r)."""
    if radii is None:
        low, high = params.camera_distance_range
        return math.sqrt(rng.uniform(low * low, high * high))
    return float(radii[int(rng.choice(len(radii), p=radii / radii.sum()))])


def jittered_rotation(rng: np.random.Generator, eye: np.ndarray, target: np.ndarray, hfov_deg: float,
                      params: EpisodeParams) -> np.ndarray:
    """3x3 rotation looking from ``eye`` at ``target``, then turned by the aim offset (up to
    ``look_at_jitter`` of the half field of view, so that the object need not be centred) and the
    yaw and pitch jitter, each uniform and independent (square images: the same vertical FOV)."""
    aim = params.look_at_jitter * hfov_deg / 2.0
    yaw = math.radians(rng.uniform(-aim, aim) + rng.uniform(-params.yaw_jitter_deg, params.yaw_jitter_deg))
    pitch = math.radians(rng.uniform(-aim, aim) + rng.uniform(-params.pitch_jitter_deg, params.pitch_jitter_deg))
    rot = look_at_rotation(eye, target)
    # Keep the camera's own pitch within +-MAX_PITCH_DEG (no views over the vertical).
    towards = math.asin(max(-1.0, min(1.0, -rot[1, 2])))  # pitch of the look-at direction
    limit = math.radians(MAX_PITCH_DEG)
    pitch = max(-limit, min(limit, towards + pitch)) - towards
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ rot  # yaw about the world's +y
    c, s = math.cos(pitch), math.sin(pitch)
    return rot @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])  # pitch about the camera's own x


def image_goals(
    rng: np.random.Generator, obj: GoalObject, grid: NavGrid, renderer: MeshRenderer, params: EpisodeParams
) -> list[ImageGoal]:
    """Up to ``image_goals_per_object`` accepted goal cameras of ``obj``.

    Cameras stand over navigable cells (where a person taking the photo could stand) at a
    horizontal distance from the object centre drawn by :func:`camera_radius` (uniform over the
    floor around the object), in a direction drawn uniformly. Each candidate is screened at 128x128 first (too little of the object, or
    clearly more than ``max_object_coverage``); survivors are measured on the full goal image. An
    object that has no goal image after ``image_goal_candidates`` renders goes on, up to
    ``EMPTY_BUDGET_FACTOR`` times as many, until it has one (a goal dropped is a category lost).
    """
    accepted: list[ImageGoal] = []
    min_frame = params.frame_coverage_base + params.frame_coverage_slope * obj.surface_area
    centre = obj.centre
    radii = camera_radii(params)
    rendered = 0
    for _ in range(params.image_goal_candidates * 20 * EMPTY_BUDGET_FACTOR):
        if len(accepted) >= params.image_goals_per_object or rendered >= params.image_goal_candidates * (
                1 if accepted else EMPTY_BUDGET_FACTOR):
            break
        radius = camera_radius(rng, radii, params)
        azimuth = rng.uniform(-math.pi, math.pi)
        base = np.array([centre[0] + radius * math.cos(azimuth), grid.floor_height, centre[2] + radius * math.sin(azimuth)])
        if not grid.is_navigable(base):
            continue
        eye = base + np.array([0.0, rng.uniform(*params.camera_height_range), 0.0])
        hfov = int(rng.integers(params.hfov_range[0], params.hfov_range[1] + 1))
        rot = jittered_rotation(rng, eye, centre, hfov, params)
        candidate = ImageGoal([float(v) for v in eye], [float(v) for v in matrix_to_quat(rot)], 0.0, 0.0, hfov,
                              [params.image_size, params.image_size])
        rendered += 1
        occluders = renderer.objects_between(eye, obj.aabb_min, obj.aabb_max)
        preview = ImageGoal(candidate.position, candidate.rotation, 0.0, 0.0, hfov, [128, 128])
        frame_cov, object_cov, _ = coverage(renderer, preview, obj.object_id, occluders)
        if object_cov < 0.9 * params.min_object_coverage or frame_cov < 0.9 * min_frame:
            continue
        if object_cov > params.max_object_coverage + PREVIEW_MARGIN:  # clearly all in view (1.0 at any size)
            continue
        frame_cov, object_cov, _ = coverage(renderer, candidate, obj.object_id, occluders)
        if params.min_object_coverage < object_cov <= params.max_object_coverage and frame_cov > min_frame:
            candidate.frame_coverage = float(frame_cov)
            candidate.object_coverage = float(object_cov)
            accepted.append(candidate)
    return accepted


def make_goals(
    rng: np.random.Generator,
    scene_name: str,
    objects: list[GoalObject],
    grid: NavGrid,
    renderer: MeshRenderer,
    params: EpisodeParams,
) -> dict[str, Goal]:
    """Goals keyed ``<SceneID>_<object_id>`` for objects with view points and image goals."""
    goals: dict[str, Goal] = {}
    for obj in tqdm(objects, desc=f"goals of {scene_name}", unit="object", leave=False):
        goal_images = image_goals(rng, obj, grid, renderer, params)
        if not goal_images:
            continue
        points = view_points(obj, grid, renderer, params)
        if not points:
            continue
        goals[f"{scene_name}_{obj.object_id}"] = Goal(
            [float(v) for v in obj.centre], obj.object_id, f"{obj.raw_label}_{obj.object_id}", obj.category,
            float(obj.surface_area), points, goal_images,
        )
    return goals


def make_episodes(
    rng: np.random.Generator,
    scene_id: str,
    scene_dataset_config: str,
    goals: dict[str, Goal],
    grid: NavGrid,
    count: int,
    params: EpisodeParams,
    max_tries: int = 200,
) -> list[Episode]:
    """``count`` episodes: a goal (``params.goal_draw``: uniformly, or a category uniformly and then one
    of its goals), then a valid start."""
    by_category: dict[str, list[str]] = {}
    for key, goal in goals.items():
        by_category.setdefault(goal.object_category, []).append(key)
    if not by_category:
        return []
    categories = sorted(by_category)
    fields = {key: grid.distance_field(np.array([v.position for v in g.view_points])) for key, g in goals.items()}
    starts = grid.navigable_points()
    episodes: list[Episode] = []
    while len(episodes) < count:
        if params.goal_draw == "instance":
            remaining = [k for c in categories for k in by_category[c]]
            key = remaining[int(rng.integers(len(remaining)))]
            category = goals[key].object_category
        else:
            category = categories[int(rng.integers(len(categories)))]
            key = by_category[category][int(rng.integers(len(by_category[category])))]
        goal = goals[key]
        field = fields[key]
        points = np.array([v.position for v in goal.view_points])
        for _ in range(max_tries):
            start = starts[int(rng.integers(len(starts)))]
            geodesic = grid.lookup(field, start)
            if not (params.geodesic_range[0] <= geodesic <= params.geodesic_range[1]):
                continue
            euclidean = float(np.linalg.norm(points - start, axis=1).min())
            if geodesic < params.min_geodesic_ratio * euclidean:
                continue
            yaw = rng.uniform(-math.pi, math.pi)
            episodes.append(Episode(
                episode_id=str(len(episodes)), scene_id=scene_id, scene_dataset_config=scene_dataset_config,
                start_position=[float(v) for v in start], start_rotation=[float(v) for v in quat_from_yaw(yaw)],
                geodesic_distance=float(geodesic), euclidean_distance=euclidean, object_category=category,
                goal_object_id=str(goal.object_id), goal_image_id=int(rng.integers(len(goal.image_goals))), goal=goal,
            ))
            break
        else:
            # No valid start for this goal: drop it from the draw and go on with the others.
            by_category[category].remove(key)
            if not by_category[category]:
                del by_category[category]
                categories = sorted(by_category)
            if not categories:
                break
    return episodes
