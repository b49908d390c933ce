#!/usr/bin/env python
"""Benchmark of steps.raster: forward and forward+backward milliseconds and peak memory of the
Numba fast path and the PyTorch reference, measured in the same run (not a test).

Every (Gaussians, resolution, backend) point runs in a fresh child process on the synthetic room
of ``steps.raster.scenes.room_scene``, radii 0.5-2 px at 320x240. Times are medians (and minima)
over ``--repeats`` runs after one warm-up, ratios compare medians; forward runs with autograd
recording, forward+backward includes ``loss.backward()`` (gradients reset to None first, as
``optimizer.zero_grad()`` does). Peak memory is the largest growth of
the resident set (VmHWM) while rendering, above what the process held with the scene built and
the kernels loaded.

    python bench/bench_raster.py                       # the full grid
    python bench/bench_raster.py -n 200000 -r 320x240  # one point
    python bench/bench_raster.py --skip-reference 500000@640x480,500000@480x640 --wait-quiet 120
    python bench/bench_raster.py -n 200000 -r 320x240 -b numba --phases  # where the time goes

On a shared machine other processes distort the times; ``--wait-quiet S`` waits up to S seconds
before each point until the other processes use less than 10% of the CPUs (and says so). The
``steal`` column is the share of CPU time the hypervisor took from this VM while the point ran
(from /proc/stat): on the development VM 5-20%, enough to move medians by a fifth.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch / numba start their pools

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _vm_kib(field: str) -> int:
    return int(re.search(rf"{field}:\s+(\d+)", Path("/proc/self/status").read_text()).group(1))


def _cpu_jiffies() -> list[int]:
    """The aggregate "cpu" line of /proc/stat: user, nice, system, idle, iowait, irq, softirq,
    steal, ... jiffies of all CPUs so far."""
    return [int(x) for x in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]


def _busy_fraction(seconds: float = 2.0) -> float:
    """Share of all CPUs busy over ``seconds`` (from /proc/stat; this process sleeps meanwhile)."""
    def sample():
        v = _cpu_jiffies()
        idle = v[3] + v[4]
        return sum(v) - idle, sum(v)
    b0, t0 = sample()
    time.sleep(seconds)
    b1, t1 = sample()
    return (b1 - b0) / max(t1 - t0, 1)


def _cpu_ticks() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs so far: on a shared VM the hypervisor "steals" time
    from this machine's cores, which lengthens every measurement here."""
    v = _cpu_jiffies()
    return (v[7] if len(v) > 7 else 0), sum(v[:8])


def wait_quiet(timeout: float) -> str:
    """Wait until the machine is idle (< 10% busy), at most ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    busy = _busy_fraction()
    while busy >= 0.10 and time.monotonic() < deadline:
        busy = _busy_fraction()
    return f"{100 * busy:.0f}%"


def child(spec: dict) -> dict:
    sys.path.insert(0, str(ROOT))
    import numba
    import torch

    from steps.raster import RasterSettings, rasterize
    from steps.raster.numba.backend import phase_times
    from steps.raster.scenes import pinhole_camera, room_scene

    if spec["threads"] > 0:
        torch.set_num_threads(spec["threads"])
        numba.set_num_threads(spec["threads"])
    width, height = spec["width"], spec["height"]
    scene = room_scene(spec["n"], n_classes=spec["classes"], seed=0).parameters()
    camera = pinhole_camera(width, height)
    settings = RasterSettings()
    g = torch.Generator().manual_seed(1)
    g_colour = torch.randn(height, width, 3, generator=g)
    g_depth = torch.randn(height, width, generator=g)
    g_sil = torch.randn(height, width, generator=g)
    g_sem = torch.randn(height, width, spec["classes"], generator=g)

    def forward():
        return rasterize(scene.means, scene.log_radii, scene.logit_opacities, scene.colours, camera,
                         scene.semantic_logits if spec["classes"] else None, settings,
                         backend=spec["backend"])

    leaves = (scene.means, scene.log_radii, scene.logit_opacities, scene.colours,
              scene.semantic_logits)

    def step():
        for t in leaves:  # optimizer.zero_grad(set_to_none=True), as in a training step
            t.grad = None
        out = forward()
        loss = ((out.colour * g_colour).sum() + (out.depth * g_depth).sum()
                + (out.silhouette * g_sil).sum() + (out.semantics * g_sem).sum())
        loss.backward()
        return out

    # Load / compile the kernels on a tiny scene first, so that peak memory is that of rendering.
    tiny = room_scene(64, n_classes=spec["classes"], seed=1)
    rasterize(tiny.means, tiny.log_radii, tiny.logit_opacities, tiny.colours, camera,
              tiny.semantic_logits if spec["classes"] else None, settings, backend=spec["backend"])
    import ctypes
    import gc

    gc.collect()
    try:  # hand memory freed while building the scene back to the OS: an honest baseline
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass
    base = _vm_kib("VmRSS")
    Path("/proc/self/clear_refs").write_text("5")  # reset the peak (VmHWM)
    out = step()  # warm-up
    coverage = float(out.silhouette.mean())
    del out
    fwd, both = [], []
    for _ in range(spec["repeats"]):
        t0 = time.perf_counter()
        forward()
        fwd.append(time.perf_counter() - t0)
    with phase_times() if spec["backend"] == "numba" else contextlib.nullcontext({}) as times:
        for _ in range(spec["repeats"]):
            t0 = time.perf_counter()
            step()
            both.append(time.perf_counter() - t0)
        phases = {k: 1e3 * v / spec["repeats"] for k, v in times.items()}
    peak = _vm_kib("VmHWM") - base
    return {"fwd_ms": 1e3 * statistics.median(fwd), "fwd_bwd_ms": 1e3 * statistics.median(both),
            "fwd_min_ms": 1e3 * min(fwd), "fwd_bwd_min_ms": 1e3 * min(both),
            "peak_mib": peak / 1024.0, "coverage": coverage,
            "threads": numba.get_num_threads(), "torch_threads": torch.get_num_threads(),
            "phases_ms": phases}


def run_point(spec: dict) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", json.dumps(spec)]
    steal0, total0 = _cpu_ticks()
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    steal1, total1 = _cpu_ticks()
    if res.returncode != 0:
        raise RuntimeError(f"child failed for {spec}:\n{res.stderr[-3000:]}")
    out = json.loads(res.stdout.strip().splitlines()[-1])
    out["steal"] = (steal1 - steal0) / max(total1 - total0, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", "--gaussians", default="50000,200000,500000",
                    help="comma-separated Gaussian counts")
    ap.add_argument("-r", "--resolutions", default="160x120,320x240,640x480,480x640",
                    help="comma-separated WIDTHxHEIGHT (480x640: the IIN agent's portrait sensor)")
    ap.add_argument("-b", "--backends", default="numba,reference")
    ap.add_argument("--skip-reference", default="",
                    help="comma-separated N@WxH points where the reference is not run")
    ap.add_argument("--classes", type=int, default=0, help="semantic classes C")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--reference-repeats", type=int, help="repeats for the reference (default: "
                    "--repeats); it is slow at the large sizes")
    ap.add_argument("--wait-quiet", type=float, default=0.0, metavar="S",
                    help="before each point wait up to S s for other processes to go idle")
    ap.add_argument("--threads", type=int, default=0, help="0: Numba's and torch's defaults")
    ap.add_argument("--phases", action="store_true",
                    help="also print the mean time of each Numba stage in a forward+backward")
    ap.add_argument("--json", type=Path, help="also write the results here")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return

    skip = {s.strip() for s in args.skip_reference.split(",") if s.strip()}
    rows = []
    print(f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')}  classes={args.classes}  "
          f"repeats={args.repeats}  cores={os.cpu_count()}  load average at start="
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    header = (f"{'gaussians':>9} {'res':>8} {'backend':>9} {'fwd ms':>8} {'f+b ms':>8} "
              f"{'fwd min':>8} {'f+b min':>8} {'peak MiB':>8} {'ref/numba fwd':>13} "
              f"{'ref/numba f+b':>13} {'busy':>5} {'steal':>5}")
    print(header)
    for n in [int(x) for x in args.gaussians.split(",")]:
        for res in args.resolutions.split(","):
            w, h = (int(x) for x in res.lower().split("x"))
            point = {}
            for backend in args.backends.split(","):
                if backend == "reference" and f"{n}@{w}x{h}" in skip:
                    continue
                repeats = args.repeats
                if backend == "reference" and args.reference_repeats:
                    repeats = args.reference_repeats
                spec = {"n": n, "width": w, "height": h, "backend": backend,
                        "classes": args.classes, "repeats": repeats, "threads": args.threads}
                busy = wait_quiet(args.wait_quiet) if args.wait_quiet > 0 else ""
                r = run_point(spec)
                r["busy_before"] = busy
                point[backend] = r
                rows.append({**spec, **r})
                ratio_f = ratio_b = ""
                if backend == "reference" and "numba" in point:
                    ratio_f = f"{r['fwd_ms'] / point['numba']['fwd_ms']:.1f}x"
                    ratio_b = f"{r['fwd_bwd_ms'] / point['numba']['fwd_bwd_ms']:.1f}x"
                print(f"{n:>9} {res:>8} {backend:>9} {r['fwd_ms']:>8.1f} {r['fwd_bwd_ms']:>8.1f} "
                      f"{r['fwd_min_ms']:>8.1f} {r['fwd_bwd_min_ms']:>8.1f} {r['peak_mib']:>8.1f} "
                      f"{ratio_f:>13} {ratio_b:>13} {busy:>5} {100 * r['steal']:>4.0f}%", flush=True)
                if args.phases and r["phases_ms"]:
                    stages = "  ".join(f"{k} {v:.1f}" for k, v in r["phases_ms"].items())
                    other = r["fwd_bwd_ms"] - sum(r["phases_ms"].values())
                    print(f"{'':>19} stages, mean ms: {stages}  (rest of the step {other:.1f})",
                          flush=True)
    print(f"load average at end={' '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"(threads: numba {rows[-1]['threads'] if rows else '?'}, "
          f"torch {rows[-1]['torch_threads'] if rows else '?'})")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
