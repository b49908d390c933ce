"""Semantic Gaussian construction, piece by piece, on small synthetic inputs (fast)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
import torch

from steps.explore.store import Frame, ObservationWriter
from steps.geometry import intrinsics, pose_matrix, quat_from_yaw
from steps.mapping.__main__ import main as mapping_main
from steps.mapping.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from steps.mapping.construct import MappingDivergedError, Mapper, View, rows_in_view
from steps.mapping.densify import densify, densify_mask, stride_mask
from steps.mapping.frames import block_centre, block_mean, prepare_frame, split_frames
from steps.mapping.gaussians import GaussianMap, RowLeaves, pixels_to_gaussians, render_rows
from steps.mapping.losses import psnr, semantic_cross_entropy, ssim_map
from steps.mapping.optim import SelectiveAdam
from steps import config as cfg
from steps.mapping.params import mapping_params
from steps.params import ParamsError
from steps.mapping.ply import PROPERTIES, SH_C0, read_ply, write_ply
from steps.raster import RasterSettings
from steps.sim.interface import SemanticObject

C = 7


# ----------------------------------------------------------------------------- helpers

def _plane_frame(index=0, w=24, h=32, z=2.0, yaw=0.0, seed=0, label=0, device="cpu"):
    """A frame of a textured fronto-parallel wall at planar depth z (mapping resolution)."""
    rng = np.random.default_rng(seed)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    depth = np.full((h, w), z, np.float32)
    labels = np.full((h, w), label, np.int64)
    c2w = pose_matrix(np.array([0.0, 1.3, 0.0]), quat_from_yaw(yaw))
    frame = prepare_frame(index, index, rgb, depth, labels, labels, c2w, 1, 0.5, 5.0, torch.device(device))
    k = torch.from_numpy(intrinsics(w, h, 60.0)).float()
    return frame, k


def _map_of(frame, k, mask, opacity=0.99):
    gmap = GaussianMap.empty(C)
    rows = pixels_to_gaussians(frame.rgb, frame.depth, frame.labels, mask, k, frame.w2c, C,
                               init_opacity=opacity)
    gmap.append(rows, frame.index)
    return gmap


# ----------------------------------------------------------------------------- params

DEFAULTS = mapping_params(cfg.validate({}))  # the schema's defaults


def test_params_defaults_and_overrides():
    assert DEFAULTS == mapping_params(cfg.load())  # config/config.yaml repeats the schema's defaults
    p = mapping_params(cfg.validate({"mapping": {"iterations": 5, "lr": {"means": 1}, "segmentation": {"source": "noisy"}}}))
    assert p.iterations == 5 and p.lr.means == 1.0 and isinstance(p.lr.means, float) and p.segmentation.source == "noisy"
    assert p.segmentation.noise == DEFAULTS.segmentation.noise and isinstance(p.segmentation.noise.spurious_size, tuple)
    # Ranges and unknown keys are the schema's to check, once, where the config is validated.
    with pytest.raises(cfg.ConfigError, match="mapping.lr"):
        cfg.validate({"mapping": {"lr": {"bogus": 1}}})
    with pytest.raises(cfg.ConfigError, match="window_size"):
        cfg.validate({"mapping": {"window_size": 0}})
    # The builder still names a key the dataclass does not know, or one a section lacks.
    with pytest.raises(ParamsError, match="mapping.lr.bogus"):
        mapping_params({"mapping": {**cfg.validate({})["mapping"], "lr": {"bogus": 1}}})
    with pytest.raises(ParamsError, match="mapping.iterations"):
        mapping_params({"mapping": {k: v for k, v in cfg.validate({})["mapping"].items() if k != "iterations"}})


# ----------------------------------------------------------------------------- frames

def test_downsampling_and_split():
    img = np.arange(8 * 8, dtype=np.float32).reshape(8, 8)
    assert block_mean(img, 4).shape == (2, 2) and block_mean(img, 4)[0, 0] == img[:4, :4].mean()
    assert block_centre(img, 4)[1, 0] == img[6, 2]
    frames = {i: _plane_frame(i)[0] for i in range(10)}
    k = _plane_frame()[1]
    keys, held, info = split_frames(frames, 4, 1, 0.9, k)
    assert held == [2, 6] and info[2] == {"valid": 1.0, "coverage": 1.0}  # same pose: fully covered
    assert keys == [0, 1, 3, 4, 5, 7, 8, 9]
    # a candidate looking the other way sees nothing the training frames see: it trains instead
    frames[2] = _plane_frame(2, yaw=math.pi)[0]
    keys, held, info = split_frames(frames, 4, 2, 0.9, k)
    assert held == [6] and info[2]["coverage"] == 0.0 and keys == [0, 2, 4, 7, 9]
    # a candidate facing a wall nearer than the sensor's range trains; a frame with no valid depth is no keyframe
    frames[6].valid[:20] = False
    frames[9].valid[:] = False
    keys, held, info = split_frames(frames, 4, 1, 0.9, k, min_valid_fraction=0.05, holdout_min_valid=0.5)
    assert held == [] and info[6]["valid"] == pytest.approx(12 / 32) and 6 in keys and 9 not in keys


# ----------------------------------------------------------------------------- densification

def test_new_gaussians_back_project_to_their_pixels():
    frame, k = _plane_frame(z=2.5)
    mask = torch.zeros(32, 24, dtype=torch.bool)
    mask[3, 5] = mask[20, 17] = True
    rows = pixels_to_gaussians(frame.rgb, frame.depth, frame.labels, mask, k, frame.w2c, C)
    cam = rows[:, 0:3] @ frame.w2c[:3, :3].T + frame.w2c[:3, 3]
    uv = (cam[:, :2] / cam[:, 2:]) @ k[:2, :2].T + k[:2, 2]
    torch.testing.assert_close(uv, torch.tensor([[5.5, 3.5], [17.5, 20.5]]), atol=1e-4, rtol=0)
    torch.testing.assert_close(cam[:, 2], torch.full((2,), 2.5))
    torch.testing.assert_close(rows[:, 6].exp(), torch.full((2,), 2.5 / k[0, 0].item()))
    assert torch.sigmoid(rows[:, 7]).allclose(torch.tensor(0.5))
    torch.testing.assert_close(rows[:, 3:6], frame.rgb[[3, 20], [5, 17]])


def test_densify_mask_terms():
    s = torch.tensor([[0.2, 0.9, 0.9, 0.9]])
    rd = torch.tensor([[0.0, 2.0, 3.0, 2.0]])  # rendered depth
    d = torch.tensor([[2.0, 2.01, 2.0, 2.0]])  # sensor depth
    valid = torch.tensor([[True, True, True, True]])
    # errors [2, 0.01, 1, 0]: median 0.01 (torch takes the lower middle) -> threshold 0.5
    m = densify_mask(s, rd, d, valid, 0.5, 50.0)
    assert m.tolist() == [[True, False, True, False]]  # sparse; ok; sensor in front by 1 m; exact
    assert not densify_mask(s, rd, d, ~valid).any()  # only valid depth pixels
    # the cap (our deviation): with most of the frame wrong, 50 x MDE would exceed every error
    rd2, d2 = torch.full((1, 4), 3.0), torch.tensor([[1.0, 1.0, 1.0, 2.95]])
    s2 = torch.ones(1, 4)
    assert not densify_mask(s2, rd2, d2, valid, 0.5, 50.0).any()
    assert densify_mask(s2, rd2, d2, valid, 0.5, 50.0, 0.1).tolist() == [[True, True, True, False]]
    grid = stride_mask(torch.ones(4, 4, dtype=torch.bool), 2)
    assert grid.nonzero().tolist() == [[1, 1], [1, 3], [3, 1], [3, 3]]


@pytest.mark.parametrize("backend,semantics", [("numba", True), ("numba", False),
                                               ("reference", True)])
def test_row_leaves_give_the_gradient_of_the_packed_rows(backend, semantics):
    # One leaf per parameter (RowLeaves) against slices of one packed leaf: bitwise equal
    # gradients, zeros in the semantic columns when semantics are not rendered.
    frame, k = _plane_frame()
    gmap = _map_of(frame, k, torch.ones(32, 24, dtype=torch.bool), opacity=0.6)
    gmap.data[:, 8:] = torch.randn(len(gmap), C, generator=torch.Generator().manual_seed(3))
    cam = View(k, 24, 32).camera(frame)
    g = torch.Generator().manual_seed(4)
    weights = [torch.randn(s, generator=g) for s in ((32, 24, 3), (32, 24), (32, 24), (32, 24, C))]

    def loss(out):
        sem = out.semantics if semantics else torch.zeros(32, 24, C)
        return sum((t * w).sum() for t, w in zip((out.colour, out.depth, out.silhouette, sem),
                                                  weights))

    packed = gmap.data.clone().requires_grad_(True)
    loss(render_rows(packed, cam, RasterSettings(), semantics, backend)).backward()
    leaves = RowLeaves.of(gmap.data)
    loss(leaves.render(cam, RasterSettings(), semantics, backend)).backward()
    got = leaves.packed_grad()
    assert got.shape == packed.shape and got.is_contiguous()
    if backend == "numba":  # our kernels: bitwise
        assert torch.equal(got, packed.grad)
    else:  # PyTorch autograd sums a strided slice's gradient in its own order: equal to rounding
        torch.testing.assert_close(got, packed.grad, rtol=1e-5, atol=1e-6)
    assert torch.count_nonzero(got[:, :8]) > 0
    assert (torch.count_nonzero(got[:, 8:]) > 0) == semantics


def test_densification_adds_gaussians_only_where_the_map_misses():
    frame, k = _plane_frame()
    left = torch.zeros(32, 24, dtype=torch.bool)
    left[:, :12] = True
    gmap = _map_of(frame, k, left)  # a known partial map: the left half of the wall
    n0 = len(gmap)
    settings = RasterSettings()
    with torch.no_grad():
        out = render_rows(gmap.data, View(k, 24, 32).camera(frame), settings, semantics=False)
    p = DEFAULTS.densify
    expected = densify_mask(out.silhouette, out.depth, frame.depth, frame.valid, p.silhouette_threshold,
                            p.depth_error_factor, p.depth_error_cap)
    result = densify(gmap, frame, k, 24, 32, p, settings)
    assert torch.equal(result.mask, expected)
    assert result.added == int(expected.sum()) == len(gmap) - n0
    assert expected[:, 13:].all() and not expected[:, :11].any()  # the right half, not the mapped half
    new = gmap.data[n0:]
    cam = new[:, 0:3] @ frame.w2c[:3, :3].T + frame.w2c[:3, 3]
    u = cam[:, 0] / cam[:, 2] * k[0, 0] + k[0, 2]
    v = cam[:, 1] / cam[:, 2] * k[1, 1] + k[1, 2]
    cols, rows = (u - 0.5).round().long(), (v - 0.5).round().long()
    assert expected[rows, cols].all()  # every new Gaussian sits on a mask pixel
    assert (gmap.frame_index[n0:] == frame.index).all()
    # a fully explained frame adds nothing
    assert densify(gmap, frame, k, 24, 32, DEFAULTS.densify, settings).added == 0


def test_densification_of_an_empty_map_covers_valid_depth():
    frame, k = _plane_frame()
    frame.valid[:5] = False
    frame.depth[:5] = 0
    gmap = GaussianMap.empty(C)
    result = densify(gmap, frame, k, 24, 32, DEFAULTS.densify, RasterSettings())
    assert result.added == int(frame.valid.sum()) == 27 * 24


# ----------------------------------------------------------------------------- losses and Adam

def test_losses():
    a = torch.rand(20, 16, 3)
    assert ssim_map(a, a).allclose(torch.ones(20, 16))
    assert ssim_map(a, torch.rand(20, 16, 3)).mean() < 0.5
    assert psnr(a, a + 0.1) == pytest.approx(20.0, abs=1e-3)
    sem = torch.zeros(2, 2, C)
    sem[..., 3] = 0.8
    sem[..., 0] = 0.2
    labels = torch.full((2, 2), 3)
    ce = semantic_cross_entropy(sem, labels, torch.ones(2, 2, dtype=torch.bool))
    assert float(ce) == pytest.approx(-math.log(0.8), rel=1e-5)


def test_selective_adam_matches_torch_adam_on_rows_it_updates():
    torch.manual_seed(0)
    target = torch.randn(6, 4)
    lr = torch.tensor([0.1, 0.01, 0.05, 0.2])
    ours = torch.randn(6, 4)
    opts = []
    ref_cols = [ours[:, j].clone().requires_grad_(True) for j in range(4)]  # one torch Adam per column lr
    for j in range(4):
        opts.append(torch.optim.Adam([ref_cols[j]], lr=float(lr[j]), eps=1e-15))
    adam = SelectiveAdam(lr, eps=1e-15)
    adam.resize(6)
    rows = torch.arange(6)
    for _ in range(5):
        grad = 2 * (ours - target)
        adam.step(ours, rows, grad)
        for j in range(4):
            opts[j].zero_grad()
            ((ref_cols[j] - target[:, j]) ** 2).sum().backward()
            opts[j].step()
    torch.testing.assert_close(ours, torch.stack([c.detach() for c in ref_cols], dim=1), atol=5e-5, rtol=1e-4)
    frozen = ours.clone()
    adam.step(ours, torch.tensor([1, 4]), torch.ones(2, 4))
    assert torch.equal(ours[[0, 2, 3, 5]], frozen[[0, 2, 3, 5]])  # rows not in view do not move


def test_selective_adam_numba_and_torch_paths_agree():
    torch.manual_seed(0)
    lr = torch.rand(15)
    a, b = SelectiveAdam(lr), SelectiveAdam(lr)
    a.resize(100)
    b.resize(100)
    x = torch.randn(100, 15)
    y = x.clone()
    for step in range(4):
        rows = torch.randperm(100)[:40 + step]
        grad = torch.randn(len(rows), 15)
        a.step(x, rows, grad)  # CPU float32: the Numba kernel
        b.step_torch(y, rows, grad)
    torch.testing.assert_close(x, y, atol=1e-4, rtol=1e-4)  # float64 vs float32 arithmetic
    torch.testing.assert_close(a.t, b.t)


def test_rows_in_view_is_a_superset_of_the_drawn():
    frame, k = _plane_frame()
    gmap = _map_of(frame, k, torch.ones(32, 24, dtype=torch.bool))
    behind = gmap.data[:10].clone()
    behind[:, 2] = -behind[:, 2]  # mirrored behind the camera (it looks along -z)
    gmap.append(behind, 1)
    rows = rows_in_view(gmap.data, frame.w2c, k, 24, 32, 0.01)
    out = render_rows(gmap.data, View(k, 24, 32).camera(frame), RasterSettings(), semantics=False)
    drawn = torch.nonzero(out.stats.n_pixels > 0).flatten()
    assert set(drawn.tolist()) <= set(rows.tolist())
    assert len(rows) == 32 * 24


# ----------------------------------------------------------------------------- the guard

def test_exploding_or_nan_loss_stops_with_a_clear_error():
    frame, k = _plane_frame()
    params = dataclasses.replace(DEFAULTS, max_loss=1e-9)
    mapper = Mapper(View(k, 24, 32), params, C, 0, torch.device("cpu"))
    mapper.gmap = _map_of(frame, k, torch.ones(32, 24, dtype=torch.bool))
    mapper.opt.resize(len(mapper.gmap))
    rows = mapper.visible(frame)
    with pytest.raises(MappingDivergedError, match="mapping.max_loss"):
        mapper.step(frame, rows, "test")
    mapper.params = DEFAULTS
    mapper.gmap.data[0, 3] = float("nan")
    with pytest.raises(MappingDivergedError, match="No checkpoint was written"):
        mapper.step(frame, rows, "test")


# ----------------------------------------------------------------------------- checkpoint and PLY

def _random_map(n=50):
    torch.manual_seed(1)
    gmap = GaussianMap.empty(C)
    rows = torch.randn(n, 8 + C)
    gmap.append(rows[: n // 2], 3)
    gmap.append(rows[n // 2:], 7)
    return gmap


def test_checkpoint_round_trip(tmp_path):
    gmap = _random_map()
    path = tmp_path / "g.pt"
    meta = {"scene": "S", "config": {"mapping": {"iterations": 3}}, "frames": {"keyframes": [3, 7], "heldout": []}}
    save_checkpoint(path, gmap, ["background", "a", "b", "c", "d", "e", "f"], meta)
    assert [p.name for p in tmp_path.iterdir()] == ["g.pt"]
    raw = torch.load(path, weights_only=True)  # plain data: no construction code needed
    assert raw["format"] == "gaussnav-semantic-gaussians" and raw["means"].shape == (50, 3)
    loaded = load_checkpoint(path)
    assert len(loaded) == 50 and loaded.meta["scene"] == "S" and loaded.meta["config"]["mapping"]["iterations"] == 3
    torch.testing.assert_close(loaded.to_map().data, gmap.data)
    assert torch.equal(loaded.frame_index, torch.tensor([3] * 25 + [7] * 25))
    assert torch.equal(loaded.labels, gmap.data[:, 8:].argmax(1))
    torch.testing.assert_close(loaded.class_scores.sum(1), torch.ones(50))
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a gaussnav-semantic-gaussians"):
        load_checkpoint(tmp_path / "other.pt")


def test_ply_round_trip_in_the_3dgs_layout(tmp_path):
    gmap = _random_map()
    d = gmap.data.numpy()
    path = tmp_path / "g.ply"
    write_ply(path, d[:, 0:3], d[:, 6], d[:, 7], d[:, 3:6])
    raw = path.read_bytes()
    header = raw[: raw.index(b"end_header\n") + len(b"end_header\n")].decode()
    props = [line.split()[-1] for line in header.splitlines() if line.startswith("property")]
    assert props == list(PROPERTIES) and "binary_little_endian" in header and "element vertex 50" in header
    assert len(raw) == len(header) + 50 * 17 * 4
    body = np.frombuffer(raw[len(header):], "<f4").reshape(50, 17)
    np.testing.assert_allclose(body[:, 6:9], (d[:, 3:6] - 0.5) / SH_C0, rtol=1e-5, atol=1e-5)
    back = read_ply(path)
    np.testing.assert_allclose(back.means, d[:, 0:3], rtol=1e-6)
    np.testing.assert_allclose(back.colours, d[:, 3:6], atol=1e-5)
    np.testing.assert_allclose(back.logit_opacities, d[:, 7], rtol=1e-6)
    np.testing.assert_allclose(back.log_scales, np.repeat(d[:, 6:7], 3, axis=1), rtol=1e-6)
    np.testing.assert_array_equal(back.rotations, np.tile([1.0, 0, 0, 0], (50, 1)))
    assert np.all(body[:, 3:6] == 0) and back.labels is None
    write_ply(path, d[:, 0:3], d[:, 6], d[:, 7], d[:, 3:6], labels=np.arange(50) % 7)
    assert np.array_equal(read_ply(path).labels, np.arange(50) % 7)


# ----------------------------------------------------------------------------- the CLI on a synthetic store

def _synthetic_store(path, n=6, w=48, h=64):
    """Frames of a box room seen from its centre while turning: depth to the walls of a 4 m box."""
    k = intrinsics(w, h, 60.0)
    with ObservationWriter(path, w, h, 60.0, k, {"scene": "S", "split": "val", "depth_min": 0.5, "depth_max": 5.0}) as wr:
        wr.set_semantic_objects({1: SemanticObject(1, "chair", np.zeros(3), np.ones(3))})  # every pixel: id 1
        rng = np.random.default_rng(0)
        for i in range(n):
            c2w = pose_matrix(np.array([0.0, 1.3, 0.0]), quat_from_yaw(0.3 * i))
            # planar depth of the wall z = -2 (world) in this camera: ray directions in habitat camera
            u = (np.arange(w) + 0.5 - w / 2) / k[0, 0]
            v = (np.arange(h) + 0.5 - h / 2) / k[1, 1]
            dirs = np.stack(np.broadcast_arrays(u[None, :], -v[:, None], -np.ones((h, w))), -1)
            world = dirs @ c2w[:3, :3].T
            t = -2.0 / world[..., 2]
            depth = np.where(t > 0, t, 4.99).astype(np.float32)
            rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
            wr.append(Frame(rgb, np.clip(depth, 0.5, 5.0), np.full((h, w), 1, np.int32), c2w, i))


def test_cli_writes_nothing_when_the_optimisation_diverges(tmp_path):
    obs = tmp_path / "obs.h5"
    _synthetic_store(obs)
    out = tmp_path / "out"
    args = ["--observations", str(obs), "--out-checkpoint", str(out / "g.pt"),
            "--out-ply", str(out / "g.ply"), "--quality-csv", str(out / "q.csv"), "--no-progress"]
    small = {"downsample": 2, "iterations": 2, "first_iterations": 2, "final_iterations": 0, "holdout_every": 0}
    assert mapping_main(args + ["--mapping-json", json.dumps({**small, "lr": {"colours": float("nan")}})]) == 3
    assert not out.exists() or not any(out.iterdir())
    assert mapping_main(args + ["--mapping-json", json.dumps(small)]) == 0
    first = torch.load(out / "g.pt", weights_only=True)
    assert mapping_main(args + ["--mapping-json", json.dumps(small)]) == 0  # deterministic for a seed
    second = torch.load(out / "g.pt", weights_only=True)
    assert all(torch.equal(first[k], second[k]) for k in ("means", "colours", "log_radii", "semantic_logits"))
    loaded = load_checkpoint(out / "g.pt")
    assert len(loaded) > 0 and (loaded.labels == 1).float().mean() > 0.9  # every pixel is a "chair"
    assert len(read_ply(out / "g.ply").means) == len(loaded)
    assert mapping_main(args[:-1] + ["--mapping-json", '{"nonsense": 1}']) == 2


@pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA is not available on this machine")
def test_the_same_code_runs_on_cuda(tmp_path):
    obs = tmp_path / "obs.h5"
    _synthetic_store(obs)
    small = {"downsample": 2, "iterations": 3, "first_iterations": 3, "final_iterations": 3, "holdout_every": 0,
             "device": "cuda"}
    args = ["--observations", str(obs), "--out-checkpoint", str(tmp_path / "g.pt"),
            "--no-progress", "--mapping-json", json.dumps(small)]
    assert mapping_main(args) == 0
    loaded = load_checkpoint(tmp_path / "g.pt")
    assert loaded.meta["stats"]["device"].startswith("cuda") and len(loaded) > 0

