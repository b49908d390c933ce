"""Headless OpenGL renderer of textured meshes: colour, planar depth and object ids in one pass.

moderngl on EGL (Mesa's llvmpipe on CPU machines, the NVIDIA driver where there is one). Shading
is view-independent: texture colour times a fixed Lambertian term of the face normal, so that a
point looks the same from every camera (what the paper's view-independent Gaussians can fit).

Outputs per render, for a habitat camera-to-world pose (camera looks along -z, +y up):
- ``rgb``: uint8 [H, W, 3]
- ``depth``: float32 [H, W], planar camera z in metres (0 where nothing was hit)
- ``object_id``: int32 [H, W], the hit object's id (0 where nothing was hit)
Row 0 is the top of the image.
"""

from __future__ import annotations

import importlib.util
import math
import os
from dataclasses import dataclass

import numpy as np

from .mesh import Primitive

_VERTEX_SHADER = """
#version 330
uniform mat4 view;
uniform mat4 projection;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec2 v_uv;
out vec3 v_normal;
out float v_depth;
void main() {
    vec4 eye = view * vec4(in_position, 1.0);
    v_depth = -eye.z;
    v_uv = in_uv;
    v_normal = in_normal;
    gl_Position = projection * eye;
}
"""

_FRAGMENT_SHADER = """
#version 330
uniform sampler2D albedo;
uniform int object_id;
uniform vec3 light_direction;
in vec2 v_uv;
in vec3 v_normal;
in float v_depth;
layout(location = 0) out vec4 out_colour;
layout(location = 1) out float out_depth;
layout(location = 2) out float out_id;  // exact for ids below 2^24
void main() {
    vec3 n = normalize(v_normal);
    float lambert = 0.62 + 0.38 * abs(dot(n, light_direction));
    out_colour = vec4(texture(albedo, v_uv).rgb * lambert, 1.0);
    out_depth = v_depth;
    out_id = float(object_id);
}
"""

# A fixed, slightly oblique light so that box faces differ in brightness.
LIGHT_DIRECTION = np.array([0.35, 0.85, 0.4]) / np.linalg.norm([0.35, 0.85, 0.4])


@dataclass
class RenderResult:
    rgb: np.ndarray  # uint8 [H, W, 3]
    depth: np.ndarray  # float32 [H, W], metres, 0 = no hit
    object_id: np.ndarray  # int32 [H, W], 0 = no hit


@dataclass
class MeshObject:
    """What the renderer draws: an object id and its textured primitives."""

    object_id: int
    primitives: list[Primitive]
    textures: list[np.ndarray]  # uint8 [S, S, 3]


def projection_matrix(width: int, height: int, hfov_deg: float, near: float, far: float) -> np.ndarray:
    """OpenGL projection for square pixels and a horizontal field of view."""
    fx = 1.0 / math.tan(math.radians(hfov_deg) / 2.0)
    fy = fx * width / height
    return np.array(
        [
            [fx, 0, 0, 0],
            [0, fy, 0, 0],
            [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
            [0, 0, -1, 0],
        ],
        dtype=np.float64,
    )


def _preload_triton() -> None:
    """Load Triton (if installed) before Mesa's llvmpipe starts.

    Both bundle their own LLVM: importing Triton (which ``torch._dynamo`` does, e.g. through
    ``torchvision.ops``) after an llvmpipe context exists crashes the process with a segmentation
    fault, while the other order works. Stages that render and later use torch hit this.
    """
    if importlib.util.find_spec("triton") is not None:
        import triton  # noqa: F401


def _create_context():
    import moderngl

    _preload_triton()

    try:
        return moderngl.create_standalone_context(backend="egl")
    except Exception as error:  # noqa: BLE001 - re-raised with the fix named
        raise RuntimeError(
            "could not create a headless OpenGL context through EGL; install Mesa's EGL "
            "(apt-get install libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri) or an NVIDIA driver: "
            f"{error}"
        ) from error


class MeshRenderer:
    """Holds one scene's meshes and textures in an OpenGL context and renders cameras of it."""

    def __init__(self, objects: list[MeshObject], near: float = 0.01, far: float = 100.0):
        import moderngl

        os.environ.setdefault("LP_NUM_THREADS", str(os.cpu_count() or 1))
        self.ctx = _create_context()
        self.near, self.far = near, far
        self.program = self.ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
        self.program["light_direction"].value = tuple(float(v) for v in LIGHT_DIRECTION)
        self._draws: list[tuple[int, object, object]] = []  # (object id, vao, texture)
        self._textures = []
        for obj in objects:
            gl_textures = []
            for image in obj.textures:
                texture = self.ctx.texture((image.shape[1], image.shape[0]), 3, np.ascontiguousarray(image[::-1]).tobytes())
                texture.build_mipmaps()
                texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
                texture.repeat_x = texture.repeat_y = True
                gl_textures.append(texture)
                self._textures.append(texture)
            # One draw per (object, material): primitives sharing a texture are merged.
            for material in sorted({p.material for p in obj.primitives}):
                prims = [p for p in obj.primitives if p.material == material]
                offsets = np.cumsum([0] + [len(p.positions) for p in prims[:-1]])
                vertices = np.vstack([np.hstack([p.positions, p.normals, p.uvs]) for p in prims]).astype("f4")
                indices = np.vstack([p.indices.astype(np.int64) + o for p, o in zip(prims, offsets)]).astype("u4")
                vbo = self.ctx.buffer(vertices.tobytes())
                ibo = self.ctx.buffer(indices.tobytes())
                vao = self.ctx.vertex_array(self.program, [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")], ibo)
                self._draws.append((obj.object_id, vao, gl_textures[material]))
        self._framebuffers: dict[tuple[int, int], object] = {}
        ids = [obj.object_id for obj in objects if obj.primitives]
        self._bounds_ids = np.array(ids, np.int64)  # [K]
        self._bounds_lo = np.array([np.min([p.positions.min(axis=0) for p in obj.primitives], axis=0)
                                    for obj in objects if obj.primitives]).reshape(-1, 3)  # [K, 3]
        self._bounds_hi = np.array([np.max([p.positions.max(axis=0) for p in obj.primitives], axis=0)
                                    for obj in objects if obj.primitives]).reshape(-1, 3)  # [K, 3]

    def objects_between(self, eye: np.ndarray, low: np.ndarray, high: np.ndarray, margin: float = 0.01) -> set[int]:
        """Ids of every object that could hide part of the box ``[low, high]`` from ``eye``: those whose
        bounds meet the bounds of the eye and the box (which hold every sight line from the eye to
        the box). Rendering just these gives the same object-id pixels of the box's objects."""
        lo = np.minimum(eye, low) - margin
        hi = np.maximum(eye, high) + margin
        meet = np.all((self._bounds_lo <= hi) & (self._bounds_hi >= lo), axis=1)
        return set(int(v) for v in self._bounds_ids[meet])

    def _framebuffer(self, width: int, height: int):
        key = (width, height)
        if key not in self._framebuffers:
            colour = self.ctx.renderbuffer((width, height), 4)
            depth_value = self.ctx.renderbuffer((width, height), 1, dtype="f4")
            ids = self.ctx.renderbuffer((width, height), 1, dtype="f4")  # glClear is undefined on integer targets
            zbuffer = self.ctx.depth_renderbuffer((width, height))
            self._framebuffers[key] = self.ctx.framebuffer([colour, depth_value, ids], zbuffer)
        return self._framebuffers[key]

    def render(
        self,
        c2w: np.ndarray,
        width: int,
        height: int,
        hfov_deg: float,
        only_objects: set[int] | None = None,
    ) -> RenderResult:
        """Render a habitat camera-to-world pose [4, 4]; ``only_objects`` draws just those ids."""
        with self.ctx:  # several renderers may live in one process: make ours current
            return self._render(c2w, width, height, hfov_deg, only_objects)

    def _render(self, c2w, width, height, hfov_deg, only_objects) -> RenderResult:
        import moderngl

        fbo = self._framebuffer(width, height)
        fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        view = np.linalg.inv(np.asarray(c2w, np.float64))
        proj = projection_matrix(width, height, hfov_deg, self.near, self.far)
        self.program["view"].write(view.T.astype("f4").tobytes())
        self.program["projection"].write(proj.T.astype("f4").tobytes())
        for object_id, vao, texture in self._draws:
            if only_objects is not None and object_id not in only_objects:
                continue
            texture.use(0)
            self.program["object_id"].value = int(object_id)
            vao.render(moderngl.TRIANGLES)
        rgb = np.frombuffer(fbo.read(components=3, attachment=0), np.uint8).reshape(height, width, 3)[::-1]
        depth = np.frombuffer(fbo.read(components=1, attachment=1, dtype="f4"), np.float32).reshape(height, width)[::-1]
        ids = np.frombuffer(fbo.read(components=1, attachment=2, dtype="f4"), np.float32).reshape(height, width)[::-1]
        return RenderResult(rgb.copy(), depth.copy(), np.rint(ids).astype(np.int32))

    def release(self) -> None:
        for _, vao, _ in self._draws:
            vao.release()
        for t in self._textures:
            t.release()
        self.ctx.release()
