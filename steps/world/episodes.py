"""IIN episodes for a synthetic scene, following the rules of habitat's IIN episode generator.

- View points: navigable points on a ``view_point_spacing`` grid within ``view_point_radius`` of
  the object's box (in the floor plane), facing the object centre (yaw only), each scored by
  ``iou``: the fraction of the object's pixels that are visible (unoccluded, in frame) from the
  agent's camera there, sorted descending.
- Image goals: square pinhole cameras ``camera_distance_range`` from the object centre and
  ``camera_height_range`` above the floor, looking at the centre with up to ``yaw_jitter_deg`` of
  yaw jitter and an integer HFOV, kept when ``object_coverage > min_object_coverage`` and
  ``frame_coverage > frame_coverage_base + frame_coverage_slope * surface_area``. Coverage is
  counted on the object-id image of the very render that is the goal image.
- Episodes: navigable starts whose geodesic distance to the nearest view point lies in
  ``geodesic_range`` and is at least ``min_geodesic_ratio`` times the Euclidean one.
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


@dataclass(frozen=True)
class EpisodeParams:
    image_goals_per_object: int
    image_goal_candidates: int
    image_size: int
    hfov_range: tuple[int, int]
    camera_height_range: tuple[float, float]
    camera_distance_range: tuple[float, float]
    yaw_jitter_deg: float
    min_object_coverage: float
    frame_coverage_base: float
    frame_coverage_slope: float
    view_point_spacing: float
    view_point_radius: float
    view_point_iou_size: int
    geodesic_range: tuple[float, float]
    min_geodesic_ratio: float
    sensor_height: float  # metres, the agent camera above the floor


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


def _visible_fraction(renderer: MeshRenderer, c2w: np.ndarray, width: int, height: int, hfov: float, object_id: int) -> float:
    """Visible pixels of the object over its pixels when rendered alone (same camera)."""
    alone = int((renderer.render(c2w, width, height, hfov, only_objects={object_id}).object_id == object_id).sum())
    if alone == 0:
        return 0.0
    visible = int((renderer.render(c2w, width, height, hfov).object_id == object_id).sum())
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
            iou = _visible_fraction(renderer, pose_matrix(eye, quat), width, height, AGENT_SENSOR_HFOV, obj.object_id)
            points.append(ViewPoint([float(v) for v in position], [float(v) for v in quat], float(iou)))
    points.sort(key=lambda v: -v.iou)
    return points


def goal_camera(image_goal: ImageGoal) -> np.ndarray:
    """Camera-to-world [4, 4] (habitat camera) of an image goal."""
    return pose_matrix(np.asarray(image_goal.position), np.asarray(image_goal.rotation))


def coverage(renderer: MeshRenderer, image_goal: ImageGoal, object_id: int) -> tuple[float, float, np.ndarray]:
    """(frame_coverage, object_coverage, goal RGB image [H, W, 3]) of an image goal.

    ``object_coverage`` is the fraction of the object's projection that the goal image shows: the
    visible-to-unoccluded ratio in frame, times the in-frame share of the object's projection on an
    image plane three times as wide (rendered at a quarter of the resolution).
    """
    c2w = goal_camera(image_goal)
    h, w = image_goal.image_dimensions
    hfov = float(image_goal.hfov)
    full = renderer.render(c2w, w, h, hfov)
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


def image_goals(
    rng: np.random.Generator, obj: GoalObject, grid: NavGrid, renderer: MeshRenderer, params: EpisodeParams
) -> list[ImageGoal]:
    """Up to ``image_goals_per_object`` accepted goal cameras of ``obj``.

    Cameras stand over navigable cells (where a person taking the photo could stand). Each
    candidate is screened at 128x128 first; survivors are measured on the full goal image.
    """
    accepted: list[ImageGoal] = []
    min_frame = params.frame_coverage_base + params.frame_coverage_slope * obj.surface_area
    centre = obj.centre
    floor_points = grid.navigable_points()
    horizontal = np.hypot(floor_points[:, 0] - centre[0], floor_points[:, 2] - centre[2])
    nearby = floor_points[horizontal <= params.camera_distance_range[1]]
    if len(nearby) == 0:
        return accepted
    rendered = 0
    for _ in range(params.image_goal_candidates * 20):
        if len(accepted) >= params.image_goals_per_object or rendered >= params.image_goal_candidates:
            break
        base = nearby[int(rng.integers(len(nearby)))]
        eye = np.array([base[0], grid.floor_height + rng.uniform(*params.camera_height_range), base[2]])
        distance = float(np.linalg.norm(eye - centre))
        if not params.camera_distance_range[0] <= distance <= params.camera_distance_range[1]:
            continue
        hfov = int(rng.integers(params.hfov_range[0], params.hfov_range[1] + 1))
        jitter = math.radians(rng.uniform(-params.yaw_jitter_deg, params.yaw_jitter_deg))
        # Look at the centre, then turn by the jitter about +y.
        rot = look_at_rotation(eye, centre)
        c, s = math.cos(jitter), math.sin(jitter)
        rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ rot
        candidate = ImageGoal([float(v) for v in eye], [float(v) for v in matrix_to_quat(rot)], 0.0, 0.0, hfov,
                              [params.image_size, params.image_size])
        rendered += 1
        preview = ImageGoal(candidate.position, candidate.rotation, 0.0, 0.0, hfov, [128, 128])
        frame_cov, object_cov, _ = coverage(renderer, preview, obj.object_id)
        if object_cov < 0.9 * params.min_object_coverage or frame_cov < 0.9 * min_frame:
            continue
        frame_cov, object_cov, _ = coverage(renderer, candidate, obj.object_id)
        if object_cov > params.min_object_coverage and frame_cov > min_frame:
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
    """``count`` episodes: a category drawn uniformly, then an instance, then a valid start."""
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
