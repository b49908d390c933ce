#!/usr/bin/env python
"""Interleaved A/B benchmark of the Numba rasterizer: a git revision's ``steps/raster`` against the
working tree's, in one process, alternating the two call by call (not a test).

On a shared VM the same benchmark point moves by 20-50% between runs minutes apart, far more than
most kernel changes; alternating the two versions step by step exposes both to the same noise, so
their per-pair time ratio is a usable measure where two separate ``bench_raster.py`` runs are not.
The revision's ``steps/raster`` is unpacked with ``git archive`` into a temporary directory and
imported as the package ``raster_base`` (its modules import each other relatively).

    python bench/ab_raster.py                      # HEAD against the working tree, 200k, 320x240
    python bench/ab_raster.py --rev HEAD~3 -n 500000 -r 640x480 --pairs 20
    python bench/ab_raster.py -n 500000 -r 160x120 --classes 7  # with semantic channels
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch / numba start their pools

import argparse  # noqa: E402
import importlib  # noqa: E402
import io  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def unpack_revision(rev: str, into: Path) -> None:
    """Write ``rev``'s steps/raster as the package ``into / raster_base``."""
    tar = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "steps/raster"],
                         capture_output=True, check=True).stdout
    target = into / "raster_base"
    with tarfile.open(fileobj=io.BytesIO(tar)) as archive:
        for member in archive.getmembers():
            if member.isfile():
                path = target / Path(member.name).relative_to("steps/raster")
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(archive.extractfile(member).read())


def _numba_backend(package: str):
    """The Numba backend module of a ``steps/raster`` package: ``numba/backend.py``, or
    ``numba_backend.py`` in revisions from before the ``numba`` subpackage."""
    try:
        return importlib.import_module(f"{package}.numba.backend")
    except ModuleNotFoundError as err:
        if err.name not in (f"{package}.numba", f"{package}.numba.backend"):
            raise
        return importlib.import_module(f"{package}.numba_backend")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", default="HEAD", help="git revision of the baseline")
    ap.add_argument("-n", "--gaussians", type=int, default=200_000)
    ap.add_argument("-r", "--resolution", default="320x240", help="WIDTHxHEIGHT")
    ap.add_argument("--pairs", type=int, default=40, help="forward+backward steps of each version")
    ap.add_argument("--classes", type=int, default=0, help="semantic classes (0: none)")
    args = ap.parse_args()
    width, height = (int(x) for x in args.resolution.split("x"))

    tmp = Path(tempfile.mkdtemp(prefix="ab_raster_"))
    try:
        unpack_revision(args.rev, tmp)
        run(args, tmp, width, height)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # the unpacked package and its Numba cache


def run(args: argparse.Namespace, tmp: Path, width: int, height: int) -> None:
    """Render alternately with both versions and print the times and their ratio."""
    sys.path.insert(0, str(tmp))
    sys.path.insert(0, str(ROOT))
    import torch

    base = importlib.import_module("raster_base")
    from steps import raster as work
    from steps.raster.scenes import pinhole_camera, room_scene

    scene = room_scene(args.gaussians, n_classes=args.classes, seed=0).parameters()
    camera = pinhole_camera(width, height)
    g = torch.Generator().manual_seed(1)
    g_colour = torch.randn(height, width, 3, generator=g)
    g_depth = torch.randn(height, width, generator=g)
    g_sil = torch.randn(height, width, generator=g)
    g_sem = torch.randn(height, width, args.classes, generator=g)
    sem = scene.semantic_logits if args.classes else None
    leaves = (scene.means, scene.log_radii, scene.logit_opacities, scene.colours,
              scene.semantic_logits)

    def step(mod) -> float:
        for t in leaves:  # optimizer.zero_grad(set_to_none=True)
            t.grad = None
        t0 = time.perf_counter()
        out = mod.rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours,
                            camera, sem, mod.RasterSettings(), backend="numba")
        ((out.colour * g_colour).sum() + (out.depth * g_depth).sum()
         + (out.silhouette * g_sil).sum() + (out.semantics * g_sem).sum()).backward()
        return time.perf_counter() - t0

    versions = {"base": base, "work": work}
    for mod in versions.values():  # compile or load the kernels, warm the allocator
        step(mod)
        step(mod)
    times: dict[str, list[float]] = {name: [] for name in versions}
    phases = {}
    base_backend = _numba_backend("raster_base")
    work_backend = importlib.import_module("steps.raster.numba.backend")
    with base_backend.phase_times() as phases["base"], \
            work_backend.phase_times() as phases["work"]:
        for k in range(args.pairs):
            order = ("base", "work") if k % 2 == 0 else ("work", "base")  # no order bias
            for name in order:
                times[name].append(step(versions[name]))
    print(f"{args.gaussians} Gaussians, {width}x{height}, {args.classes} classes, {args.pairs} pairs, "
          f"base = {args.rev}")
    for name, ts in times.items():
        stages = "  ".join(f"{k} {1e3 * v / args.pairs:.1f}" for k, v in phases[name].items())
        print(f"{name}: f+b median {1e3 * statistics.median(ts):.1f} ms, "
              f"min {1e3 * min(ts):.1f} | stage means: {stages}")
    ratios = [w / b for w, b in zip(times["work"], times["base"])]
    print(f"work / base: median per-pair ratio {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
