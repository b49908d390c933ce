"""The world stage: synthetic HM3D-like scenes and their IIN episodes.

    python -m steps.world scene    --split val --scene <SceneID> [--index I] --out-dir DIR [config args]
    python -m steps.world episodes --split val --scene <SceneID> [--index I] [--episodes N]
                                   --scene-dir DIR --out FILE.json.gz --topdown PNG --goal-sheet PNG [config args]
    python -m steps.world index    --out {split}.json.gz
    python -m steps.world stats    --row LABEL=EPISODES_ROOT:SPLIT[:SCENES_ROOT] [--row ...]
                                   --csv results/world/tables/world_stats.csv [--markdown FILE.md]
    python -m steps.world goal-views --split train --scene <SceneID> [--index I] --scene-dir DIR
                                   --out classifier_views.h5 [--sheet PNG] [config args]

Config args: ``--config-json`` (what the rules pass: only the keys the job reads, so ``--index``,
the scene's position in its split, and ``--episodes``, its split's episode count, come as
arguments) or ``--configfile FILE.. [--variant V]`` (the split's entry gives both).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .. import config as cfg
from ..cli import add_config_arguments, resolve_config, setup_logging
from ..datasets.iin import SceneEpisodes, write_scene_episodes, write_split_index
from .render import MeshRenderer
from .episodes import coverage, make_episodes, make_goals
from .figures import contact_sheet, topdown_map
from .files import ScenePaths, goal_objects, load_mesh_objects, load_metadata, write_scene
from .habitat_files import dataset_config_of_scene, write_scene_dataset_config
from ..datasets.iin import GOAL_CATEGORIES
from .navgrid import NavGrid, build_navgrid
from .params import episode_params, navgrid_params, scene_params
from .scene import Scene, generate_scene


MAX_SCENE_ATTEMPTS = 20


def scene_id_path(config: dict, split: str, name: str) -> str:
    """The episode's ``scene_id``: the .glb path relative to ``results/world/scene_datasets``."""
    return f"{config['world']['scene_dataset']}/{split}/{name}/{name}.glb"


def scene_dataset_config_path(config: dict) -> str:
    dataset = config["world"]["scene_dataset"]
    return f"./data/scene_datasets/{dataset}/{dataset}.scene_dataset_config.json"


def resolve_index(config: dict, split: str, name: str, index: int | None) -> int:
    """The scene's index in its split: given (and checked against its name), or from the split's entry."""
    if index is None:
        return cfg.scene_index(config, split, name)
    if cfg.scene_name(config, split, index) != name:
        raise ValueError(f"scene {name} is not scene {index} of split {split} "
                         f"(that is {cfg.scene_name(config, split, index)})")
    return index


def build_scene(config: dict, split: str, name: str, index: int) -> tuple[Scene, NavGrid, int]:
    """The furnished scene and its navigation grid (pure function of the config and the index).

    A draw is redrawn (deterministically: the next seed) while it lacks one of the six goal
    categories or its navigable area is outside ``world.scene.navigable_m2``; the scene's stats
    list the draws rejected and why.
    """
    low, high = config["world"]["scene"]["navigable_m2"]
    rejected = []
    for attempt in range(MAX_SCENE_ATTEMPTS):
        seed = cfg.scene_seed(config, split, index) + attempt
        scene = generate_scene(name, seed, scene_params(config))
        if scene.stats["missing_categories"]:
            rejected.append({"seed": seed, "why": f"lacks {', '.join(scene.stats['missing_categories'])}"})
            continue
        floors = [p for o in scene.objects if o.category == "floor" for p in o.parts]
        others = [p for o in scene.objects if o.category not in ("floor", "ceiling") for p in o.parts]
        grid = build_navgrid(floors, others, navgrid_params(config))
        if low <= grid.navigable_area <= high:
            scene.stats["rejected_draws"] = rejected
            return scene, grid, seed
        rejected.append({"seed": seed, "why": f"navigable area {grid.navigable_area:.1f} m^2"})
    raise ValueError(
        f"scene {name}: none of {MAX_SCENE_ATTEMPTS} draws held all six goal categories with a navigable area "
        f"within world.scene.navigable_m2 [{low}, {high}] m^2 (got {[r['why'] for r in rejected]}); "
        "widen navigable_m2 or change area_m2 / rooms"
    )


def build_episodes(config: dict, split: str, name: str, index: int, count: int, paths: ScenePaths
                   ) -> tuple[SceneEpisodes, MeshRenderer]:
    """Goals and ``count`` episodes of a written scene, rendered from its .glb."""
    params = episode_params(config)
    metadata = load_metadata(paths.scene_json)
    grid = NavGrid.load(paths.navgrid)
    renderer = MeshRenderer(load_mesh_objects(paths.glb))
    rng = np.random.default_rng(cfg.scene_seed(config, split, index) ^ 0x5EED)
    goals = make_goals(rng, name, goal_objects(metadata, GOAL_CATEGORIES), grid, renderer, params)
    episodes = make_episodes(rng, scene_id_path(config, split, name), scene_dataset_config_path(config), goals, grid, count, params)
    return SceneEpisodes(goals, episodes), renderer


def _cmd_scene(args: argparse.Namespace) -> None:
    log = setup_logging(args.log)
    config = resolve_config(args)
    start = time.perf_counter()
    index = resolve_index(config, args.split, args.scene, args.index)
    scene, grid, seed = build_scene(config, args.split, args.scene, index)
    write_scene(ScenePaths(args.out_dir, args.scene), scene, grid, seed)
    dataset_config = dataset_config_of_scene(args.out_dir, config["world"]["scene_dataset"])
    if dataset_config is not None:  # habitat-sim's entry point, the file the episodes name
        write_scene_dataset_config(dataset_config)
    counts: dict[str, int] = {}
    for o in scene.objects:
        counts[o.category] = counts.get(o.category, 0) + 1
    log.info("scene %s (%s, seed %d): %d rooms, %.1f m^2 floor, %.1f m^2 navigable, objects %s, %.1f s",
             args.scene, args.split, seed, len(scene.plan.rooms), scene.plan.area, grid.navigable_area, counts,
             time.perf_counter() - start)
    stats = scene.stats
    log.info("scene %s: %d copies; dining sets %s; key pieces not in place %s; fallbacks %s; rejected draws %s",
             args.scene, stats["copies"],
             [(d["chairs_placed"], d["chairs_requested"], d["why_short"]) for d in stats["dining_sets"]],
             [k for k in stats["key_pieces"] if k["object_id"] is None], stats["fallbacks"], stats["rejected_draws"])


def _cmd_episodes(args: argparse.Namespace) -> None:
    log = setup_logging(args.log)
    config = resolve_config(args)
    start = time.perf_counter()
    paths = ScenePaths(args.scene_dir, args.scene)
    index = resolve_index(config, args.split, args.scene, args.index)
    wanted = args.episodes if args.episodes is not None else config["world"]["splits"][args.split]["episodes_per_scene"]
    content, renderer = build_episodes(config, args.split, args.scene, index, wanted, paths)
    write_scene_episodes(args.out, content)
    metadata = load_metadata(paths.scene_json)
    topdown_map(args.topdown, metadata, NavGrid.load(paths.navgrid), content)
    tiles = []
    for key, goal in content.goals.items():
        for image_goal in goal.image_goals[:2]:
            _, _, rgb = coverage(renderer, image_goal, goal.object_id)
            tiles.append((rgb, f"{goal.object_category} {goal.object_id} ({image_goal.frame_coverage:.2f})"))
    contact_sheet(args.goal_sheet, tiles)
    renderer.release()
    per_category: dict[str, int] = {}
    for e in content.episodes:
        per_category[e.object_category] = per_category.get(e.object_category, 0) + 1
    log.info("scene %s: %d goals, %d image goals, %d episodes %s, %.1f s", args.scene, len(content.goals),
             sum(len(g.image_goals) for g in content.goals.values()), len(content.episodes), per_category,
             time.perf_counter() - start)
    if len(content.episodes) < wanted:
        log.warning("scene %s: only %d of %d episodes could be made", args.scene, len(content.episodes), wanted)


def _cmd_goal_views(args: argparse.Namespace) -> None:
    from ..classifier.views import write_views
    from .goal_views import copy_seed, goal_view_params, make_goal_views, retextured, sheet_tiles

    log = setup_logging(args.log)
    config = resolve_config(args)
    start = time.perf_counter()
    params = goal_view_params(config)
    paths = ScenePaths(args.scene_dir, args.scene)
    index = resolve_index(config, args.split, args.scene, args.index)
    for path in (paths.scene_json, paths.navgrid, paths.glb):
        if not path.is_file():
            raise FileNotFoundError(f"{path}: scene file does not exist (build the scene first)")
    metadata = load_metadata(paths.scene_json)
    grid = NavGrid.load(paths.navgrid)
    mesh_objects = load_mesh_objects(paths.glb)
    renderer = MeshRenderer(mesh_objects)
    master_seed, scene_seed = int(config["seed"]), cfg.scene_seed(config, args.split, index)
    categories = {int(o["object_id"]): o["category"] for o in metadata["objects"]}
    copies = [MeshRenderer(retextured(mesh_objects, categories, copy_seed(master_seed, params, scene_seed, k)))
              for k in range(params.retexture_sets if params.retexture_share > 0 else 0)]
    try:
        views = make_goal_views(args.scene, goal_objects(metadata, GOAL_CATEGORIES), grid, renderer,
                                episode_params(config), params, master_seed, scene_seed,
                                progress=not args.no_progress, copies=copies)
    finally:
        for r in [renderer, *copies]:
            r.release()
    seconds = time.perf_counter() - start
    views.attrs.update(split=args.split, config={k: config[k] for k in ("seed", "agent", "world", "classifier")
                                                  if k in config}, seconds=round(seconds, 3))
    write_views(args.out, views)
    if args.sheet is not None:
        contact_sheet(args.sheet, sheet_tiles(views))
    per_category: dict[str, int] = {}
    for c in views.category:
        per_category[c] = per_category.get(c, 0) + 1
    short = [f"{c} {o}: {a}/{r}" for o, c, r, a in zip(views.objects["object_id"], views.objects["category"],
                                                      views.objects["requested"], views.objects["accepted"]) if a < r]
    log.info("scene %s: %d views of %d objects %s, %.1f s (%.3f s per view)", args.scene, len(views),
             len(views.objects["object_id"]), per_category, seconds, seconds / max(1, len(views)))
    if short:
        log.warning("scene %s: objects with fewer accepted views than asked: %s", args.scene, ", ".join(short))


def _cmd_index(args: argparse.Namespace) -> None:
    setup_logging(args.log)
    write_split_index(args.out)


def _cmd_stats(args: argparse.Namespace) -> None:
    from .stats import DatasetSpec, dataset_row, write_tables

    log = setup_logging(args.log)
    specs = [DatasetSpec.parse(text) for text in args.row]
    rows = []
    for spec in specs:
        start = time.perf_counter()
        rows.append(dataset_row(spec))
        log.info("world stats of %s (%s): %s, %.1f s", spec.label, spec.episodes_root / spec.split, rows[-1],
                 time.perf_counter() - start)
    write_tables(rows, args.csv, args.markdown)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m steps.world", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scene", help="generate one scene's mesh, annotations and navigation grid")
    p.add_argument("--split", required=True)
    p.add_argument("--scene", required=True, help="SceneID (see steps.config.scene_names)")
    p.add_argument("--index", type=int, help="the scene's index in its split (default: from the config's split entry)")
    p.add_argument("--out-dir", type=Path, required=True)
    add_config_arguments(p)
    p.set_defaults(func=_cmd_scene)
    p = sub.add_parser("episodes", help="generate one scene's goals, image goals and episodes")
    p.add_argument("--split", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--index", type=int, help="the scene's index in its split (default: from the config's split entry)")
    p.add_argument("--episodes", type=int, help="episodes to make (default: the split's episodes_per_scene)")
    p.add_argument("--scene-dir", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--topdown", type=Path, required=True)
    p.add_argument("--goal-sheet", type=Path, required=True)
    add_config_arguments(p)
    p.set_defaults(func=_cmd_episodes)
    p = sub.add_parser("goal-views", help="render balanced goal-like training views of one scene's goal objects "
                                          "(the goal classifier's training data)")
    p.add_argument("--split", required=True)
    p.add_argument("--scene", required=True)
    p.add_argument("--index", type=int, help="the scene's index in its split (default: from the config's split entry)")
    p.add_argument("--scene-dir", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True, help="classifier_views.h5 to write")
    p.add_argument("--sheet", type=Path, help="contact sheet PNG of a few views per category")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_arguments(p)
    p.set_defaults(func=_cmd_goal_views)
    p = sub.add_parser("index", help="write the split's {split}.json.gz index")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--log", type=Path)
    p.set_defaults(func=_cmd_index)
    p = sub.add_parser("stats", help="world statistics of episode datasets (ours and real ones), as CSV and Markdown")
    p.add_argument("--row", action="append", required=True, metavar="LABEL=EPISODES_ROOT:SPLIT[:SCENES_ROOT]",
                   help="one dataset per row; SCENES_ROOT (ours: results/world/scene_datasets/<dataset>) adds scene-file columns")
    p.add_argument("--csv", type=Path, required=True)
    p.add_argument("--markdown", type=Path)
    p.add_argument("--log", type=Path)
    p.set_defaults(func=_cmd_stats)
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (cfg.ConfigError, ValueError, FileNotFoundError) as error:  # DatasetFormatError is a ValueError
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
