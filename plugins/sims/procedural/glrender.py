"""The rasterising camera: OpenGL through EGL (Mesa's llvmpipe on a machine without a GPU) via moderngl.

One draw writes planar depth, instance and room ids (the geometry pass); the colour is a second draw
of the same triangles, run when the frame's RGB is first read (`GLDeferredRgb`), which tests against
the geometry pass's depth buffer so each pixel is shaded once. Where the previous frame's colour was
read (a run whose perception or recorder reads every frame's RGB), the next frame draws its colour in
the same pass as its geometry instead (four targets, one rasterisation: a step with its colour read
costs one pass, not two); a frame drawn so and never read just leaves its colour unread. Where two
surfaces lie at exactly the same depth, a pixel shows the first one drawn, whichever pass drew it:
the passes that draw a fresh depth buffer test with ``<``, and the colour pass over a finished depth
buffer draws the triangles in reverse order testing ``<=``, so its last tied fragment is the first
one in drawing order. A frame is thus the same bits either way. The shaders are in `glshaders.py`.

The projection puts the centre of pixel column u at image x = u (``CameraIntrinsics``: cx = (W - 1) / 2),
as the ray caster's rays do, and the depth written is the interpolated camera-frame z, so depth stays
metric and planar (z-depth, as Habitat). Segment queries (`first_instance`, used for the goals' view
points) stay with the ray caster, so the episodes do not depend on the renderer.

The OpenGL context (one per process, current in one thread) is `glcontext`'s.
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.sims.procedural.glcontext import GLUnavailable, gl_available, gl_context, gl_thread, made_current
from aecnav_plugins.sims.procedural.glcull import select_triangles, triangle_boxes, visible_cells, wall_blocks
from aecnav_plugins.sims.procedural.glmesh import LOOKUP_ROOM, outward_corners, triangle_rooms, vertex_data
from aecnav_plugins.sims.procedural.glshaders import FRAGMENT, VERTEX
from aecnav_plugins.sims.procedural.mesh import HouseMesh
from aecnav_plugins.sims.procedural.render import Renderer

__all__ = ["GLDeferredRgb", "GLRenderer", "GLUnavailable", "gl_available", "gl_context", "make_renderer"]

N_TEXTURES = 9
"""Texture ids 0 to 8 (``parts.TEX_*``)."""
FRONT_FACE = "cw"
"""The winding of a triangle facing the camera: counter-clockwise in the image, which the projection
mirrors (camera y down onto NDC y up, so that the first framebuffer row is the image's top row)."""
NEAR_M, FAR_M = 0.02, 200.0
"""Clip planes of the projection: nearer than any surface the 0.18 m agent can face (everything under
``depth_min`` reads 0 anyway), farther than any house."""

_NOTICED: list[bool] = []  # the fallback's notice is printed once per process


def make_renderer(kind: str, mesh: HouseMesh, room_grid: np.ndarray, nthreads: int = 1, adaptive: bool = True,
                  walls_xy: np.ndarray | None = None, wall_height_m: float | None = None) -> Renderer:
    """The renderer of ``sim.renderer`` (``raster`` or ``raycast``); ``raster`` falls back to the ray caster,
    with a one-line notice, where OpenGL through EGL is unavailable. walls_xy and wall_height_m: see `GLRenderer`."""
    if kind == "raster":
        try:
            gl_context(nthreads)
            return GLRenderer(mesh, room_grid, nthreads, adaptive, walls_xy, wall_height_m)
        except GLUnavailable as exc:
            if not _NOTICED:
                _NOTICED.append(True)
                print(f"notice: sim.renderer 'raster' needs OpenGL 3.3 through EGL ({exc}); using the ray caster "
                      "(sim.renderer: raycast)", file=sys.stderr)
    elif kind != "raycast":
        raise ValueError(f"unknown renderer '{kind}' (raster, raycast)")
    return Renderer(mesh, room_grid, nthreads, adaptive)


_PROGRAMS: dict = {}  # (id(context), geo, col, lookup, tex) -> program (`_program`)


def _fragment(geo: bool, col: bool, lookup: int = 0, tex: int = 0) -> str:
    """`FRAGMENT` with its switches defined: the geometry outputs, the colour output, the room per pixel, the texture."""
    defines = (f"#define GEO {int(geo)}\n#define COL {int(col)}\n#define COL_AT {3 if geo else 0}\n"
               f"#define LOOKUP {lookup}\n#define TEX {tex}\n")
    return FRAGMENT.replace("#version 330\n", "#version 330\n" + defines, 1)


def _program(ctx, geo: bool, col: bool, lookup: int, tex: int):
    """The context's program of one pass and triangle group, compiled on first use: the geometry pass per room
    look-up (2), the colour pass per texture (9), both in one pass per (room look-up, texture) group (18).
    llvmpipe runs both sides of a branch that differs across a SIMD group, so a program of its own for each case
    does each pixel's work alone; compiled on demand, a run that never reads a colour compiles no colour program."""
    key = (id(ctx), bool(geo), bool(col), int(lookup) if geo else 0, int(tex) if col else 0)
    if key not in _PROGRAMS:
        prog = ctx.program(vertex_shader=VERTEX, fragment_shader=_fragment(*key[1:]))
        prog["Camera"].binding = 0
        if geo and lookup:
            prog["room_grid"].value = 0  # texture unit 0
        _PROGRAMS[key] = prog
    return _PROGRAMS[key]


class GLRenderer(Renderer):
    """`Renderer`'s frames by rasterisation: the same channels and conventions, the ray caster kept for segment queries."""

    def __init__(self, mesh: HouseMesh, room_grid: np.ndarray, nthreads: int = 1, adaptive: bool = False,
                 walls_xy: np.ndarray | None = None, wall_height_m: float | None = None):
        """walls_xy (N, 4) (x0, y0, x1, y1) and wall_height_m: the house's floor-to-ceiling wall slabs, for the
        cull of what a level camera cannot see (`glcull`); without them every triangle is drawn."""
        super().__init__(mesh, room_grid, nthreads, adaptive)
        ctx = self.ctx = gl_context(nthreads)
        rows, cols = self.room_grid.shape
        corners = outward_corners(mesh)
        rooms = triangle_rooms(corners, self.room_grid)
        # triangles grouped by (room looked up per pixel, texture): one geometry draw per program, one colour draw per group
        group = (rooms == LOOKUP_ROOM).astype(np.int32) * N_TEXTURES + mesh.tri_tex.astype(np.int32)
        order = np.argsort(group, kind="stable")
        self._group = np.ascontiguousarray(group[order], np.int32)
        self._all_counts = 3 * np.bincount(self._group, minlength=2 * N_TEXTURES).astype(np.int64)
        self._counts = self._all_counts.copy()
        self._cull = None
        if walls_xy is not None and wall_height_m is not None:
            self._cull = (*wall_blocks(walls_xy, rows, cols), triangle_boxes(corners[order], rows, cols), float(wall_height_m))
            self._mark = np.zeros((rows, cols), np.uint8)
        self._index = np.arange(3 * len(mesh.triangles), dtype=np.int32)
        self._order, self._tri_rooms = order, rooms
        self._gl_mesh: tuple | None = None  # the house's GL buffers, made on the first render (`_mesh_buffers`)
        self._size: tuple[int, int] | None = None
        self._drawn = None  # (camera, pose bytes) of the geometry pass the depth buffer holds
        self._coloured = None  # (camera, pose bytes) of the colour the colour target holds
        self._last_rgb: GLDeferredRgb | None = None  # the colour of the last frame `render_deferred` drew

    def _mesh_buffers(self) -> None:
        """Make the house's vertex, index, uniform buffers and room texture if they are not made (about 1.5 MB
        for an HM3D-sized house: made when the house is first rendered, let go by `release_buffers`)."""
        if self._gl_mesh is not None:
            return
        ctx, mesh = self.ctx, self.mesh
        floats, ints = vertex_data(mesh, outward_corners(mesh), self._tri_rooms, self._order)
        self._vbo_f, self._vbo_i = ctx.buffer(floats.tobytes()), ctx.buffer(ints.tobytes())
        self._ibo = ctx.buffer(np.arange(len(self._index), dtype=np.int32).tobytes())
        self._ibo_rev = ctx.buffer(reserve=self._ibo.size)  # the same triangles last to first (`_draw`)
        self._rev_stale = True  # whether it is out of date with the index buffer
        self._culled = False  # whether the index buffer holds a culled list (else every triangle)
        self._counts[:] = self._all_counts
        self._ubo = ctx.buffer(reserve=24 * 4)
        self._vaos: dict = {}  # (geo, col, lookup, tex) -> vertex array of that program (`_vao`)
        grid = np.ascontiguousarray(self.room_grid.astype(np.int32))
        self._rooms = ctx.texture((grid.shape[1], grid.shape[0]), 1, grid.tobytes(), dtype="i4")
        self._rooms.filter = (ctx.NEAREST, ctx.NEAREST)
        self._gl_mesh = (self._vbo_f, self._vbo_i, self._ibo, self._ibo_rev, self._ubo, self._rooms)

    def _vao(self, geo: bool, col: bool, lookup: int, tex: int, reverse: bool = False):
        """The vertex array of one program (`_program`) over the house's buffers (the index list in drawing order,
        or reversed), made on first use."""
        key = (geo, col, lookup, tex, reverse)
        if key not in self._vaos:
            content = [(self._vbo_f, "3f 3f 3f", "pos", "normal", "albedo"), (self._vbo_i, "3i", "tex_inst")]
            self._vaos[key] = self.ctx.vertex_array(_program(self.ctx, *key[:4]), content, index_element_size=4,
                                                    index_buffer=self._ibo_rev if reverse else self._ibo, skip_errors=True)
        return self._vaos[key]

    @made_current
    def release_buffers(self) -> None:
        """Free the per-resolution framebuffers (about 4 MB at 640 x 480) and the house's GL buffers; the next
        render makes them again."""
        super().release_buffers()
        if not gl_thread():  # GL objects are let go only in the context's thread
            return
        self._release_targets()
        if self._gl_mesh is not None:
            for obj in (*self._vaos.values(), *self._gl_mesh):
                obj.release()
            self._gl_mesh, self._vaos = None, {}

    def _release_targets(self) -> None:
        if self._size is not None:
            for obj in (*self._fbos, *self._targets):
                obj.release()
        self._size, self._drawn, self._coloured, self._last_rgb = None, None, None, None

    def _framebuffers(self, camera: CameraIntrinsics) -> None:
        """Targets of this resolution: depth (f4), instance (i4), room + 1 (i2), colour (RGBA8) and a depth buffer;
        framebuffers of the geometry, the colour, and both."""
        size = (camera.width, camera.height)
        self._mesh_buffers()
        if self._size != size:
            self._release_targets()
            ctx = self.ctx
            depth, inst, room, rgb, zbuf = (ctx.texture(size, 1, dtype="f4"), ctx.texture(size, 1, dtype="i4"),
                                             ctx.texture(size, 1, dtype="i2"), ctx.texture(size, 4), ctx.depth_texture(size))
            self._targets = (depth, inst, room, rgb, zbuf)
            self._rgba = np.empty((camera.height, camera.width, 4), np.uint8)  # the colour target's bytes, read back
            # cleared to 0 (no hit: depth 0, instance 0, room 0 - 1 = -1); integer targets take a clear value's bits
            self._fbos = (ctx.framebuffer([depth, inst, room], zbuf), ctx.framebuffer([rgb], zbuf),
                          ctx.framebuffer([depth, inst, room, rgb], zbuf))
            self._size = size

    def _uniforms(self, camera: CameraIntrinsics, R: np.ndarray, origin: np.ndarray) -> None:
        """Write the frame's camera (pose, projection, depth range) to the uniform block every program reads."""
        view = np.eye(4)
        view[:3, :3], view[:3, 3] = R.T, -R.T @ origin
        a, b = (FAR_M + NEAR_M) / (FAR_M - NEAR_M), -2 * FAR_M * NEAR_M / (FAR_M - NEAR_M)
        block = np.concatenate([view.T.ravel(), [2 * camera.fx / camera.width, 2 * camera.fy / camera.height, a, b],
                                [camera.depth_min_m, camera.depth_max_m, 0.0, 0.0]])  # std140: GLSL reads matrices by column
        self._ubo.write(block.astype(np.float32).tobytes())

    def _draw(self, geo: bool, col: bool, reverse: bool = False) -> None:
        """Draw the selected triangles (`_select`) with the programs of one pass: the geometry in one draw per
        room look-up, a pass with the colour in one draw per (room look-up, texture) group; ``reverse``: the colour
        alone, every triangle in the reverse of the drawing order (the groups last to first, each one reversed)."""
        if reverse:
            end = int(self._counts.sum())
            if self._rev_stale:  # the triangles reversed, each one's corners kept in order (its winding, its setup)
                forward = self._index[:end] if self._culled else np.arange(end, dtype=np.int32)
                self._ibo_rev.write(np.ascontiguousarray(forward.reshape(-1, 3)[::-1]).tobytes())
                self._rev_stale = False
            starts = np.cumsum(self._counts) - self._counts
            for g in range(len(self._counts) - 1, -1, -1):
                count = int(self._counts[g])
                if count:
                    self._vao(False, True, 0, g % N_TEXTURES, True).render(vertices=count, first=end - int(starts[g]) - count)
            return
        first = 0
        if not col:
            for lookup in (0, 1):
                count = int(self._counts[lookup * N_TEXTURES:(lookup + 1) * N_TEXTURES].sum())
                if count:
                    self._vao(True, False, lookup, 0).render(vertices=count, first=first)
                first += count
            return
        for g, count in enumerate(self._counts):
            if count:
                self._vao(geo, True, g // N_TEXTURES if geo else 0, g % N_TEXTURES).render(vertices=int(count), first=first)
            first += int(count)

    def _begin(self, fbo, clear: bool) -> None:
        """Bind ``fbo`` (cleared or not) and the state every pass shares; the depth test is ``<`` on a cleared
        depth buffer and ``<=`` over a finished one (the module docstring says why)."""
        ctx = self.ctx
        fbo.use()
        if clear:
            fbo.clear(0.0, depth=1.0)
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.front_face = FRONT_FACE
        ctx.depth_func = "<" if clear else "<="
        self._ubo.bind_to_uniform_block(0)

    @made_current
    def render_deferred(self, camera: CameraIntrinsics, pose_house_from_cam: np.ndarray) -> dict:
        """`render`'s frame with its colour not read yet: ``rgb`` is a `GLDeferredRgb` (``.array()`` reads it,
        drawing it first unless this frame's pass drew it with the geometry, as it does after a read frame).

        Called from a thread other than the context's (the Go2 emulator renders from its link's thread), the
        frame is the ray caster's (`Renderer.render_deferred`)."""
        if not gl_thread():
            return super().render_deferred(camera, pose_house_from_cam)
        self._framebuffers(camera)
        R = np.array(pose_house_from_cam[:3, :3], np.float64)
        origin = np.array(pose_house_from_cam[:3, 3], np.float64)
        # the colour with the geometry when the last frame's was read: a reader of every frame pays one pass
        ahead = self._last_rgb is not None and self._last_rgb._rgb is not None
        self._begin(self._fbos[2] if ahead else self._fbos[0], clear=True)
        self._rooms.use(0)
        self._uniforms(camera, R, origin)
        self._select(camera, R, origin)
        self._draw(True, ahead)
        self._drawn = (camera, R.tobytes(), origin.tobytes())
        self._coloured = self._drawn if ahead else None
        h, w = camera.height, camera.width
        depth, inst, room = np.empty((h, w), np.float32), np.empty((h, w), np.int32), np.empty((h, w), np.int16)
        self._targets[0].read_into(depth)
        self._targets[1].read_into(inst)
        self._targets[2].read_into(room)
        np.subtract(room, 1, out=room)
        self.last_ray_share = 0.0
        self._last_rgb = GLDeferredRgb(self, camera, R, origin)
        return {"rgb": self._last_rgb, "depth_m": depth, "instance_ids": inst, "room_ids": room}

    def _select(self, camera: CameraIntrinsics, R: np.ndarray, origin: np.ndarray) -> None:
        """Fill the index buffer with the triangles the camera may see (all of them unless the camera is level,
        under the ceiling and over the plan); both passes of a frame draw this list."""
        self._rev_stale = True
        level = self._cull is not None and abs(R[2, 1] + 1.0) < 1e-6 and 0.0 < origin[2] < self._cull[3]
        if level:
            vert, horiz, boxes, _ = self._cull
            xu = (np.arange(camera.width) - camera.cx) / camera.fx
            dirs = np.ascontiguousarray(np.outer(xu, R[:2, 0]) + R[:2, 2])
            visible_cells(float(origin[0]), float(origin[1]), dirs, vert, horiz, self._mark)
            level = bool(self._mark.any())
        if level:
            n = select_triangles(boxes, self._group, self._mark, self._index, self._counts)
            self._ibo.write(self._index[:n].tobytes())
            self._culled = True
        elif self._culled:
            self._ibo.write(np.arange(len(self._index), dtype=np.int32).tobytes())
            self._counts[:] = self._all_counts
            self._culled = False

    @made_current
    def colour(self, camera: CameraIntrinsics, R: np.ndarray, origin: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 of the pose (R, origin): read from the colour target when the last pass drew it, else
        drawn over the geometry pass's depth when it holds this pose, else with a depth pass of its own; the ray
        caster's colour when called from another thread than the context's."""
        if not gl_thread():
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = R, origin
            return super().render_deferred(camera, pose)["rgb"].array()
        self._framebuffers(camera)
        key = (camera, R.tobytes(), origin.tobytes())
        if self._coloured != key:
            reuse = self._drawn == key
            self._begin(self._fbos[1], clear=not reuse)
            self._uniforms(camera, R, origin)
            if not reuse:
                self._select(camera, R, origin)
            self._draw(False, True, reverse=reuse)
            self._coloured = key
            self._drawn = key  # the depth buffer and the triangle list are this pose's now
        # RGBA as stored, then dropping alpha in OpenCV: a quarter of the time of asking GL for RGB (its conversion)
        self._targets[3].read_into(self._rgba)
        return cv2.cvtColor(self._rgba, cv2.COLOR_RGBA2RGB)


class GLDeferredRgb:
    """The colour of one rasterised frame, drawn on its first read (`array`) from the frame's pose.

    ``nbytes``, ``copy`` and ``shape`` are what `FrameCache` and the world ask of a frame's colour, as of
    `render.DeferredRgb`; a copy shares the pose and copies an image already drawn.
    """

    __slots__ = ("_renderer", "_pose", "_rgb", "shape")

    def __init__(self, renderer: GLRenderer, camera: CameraIntrinsics, R: np.ndarray, origin: np.ndarray):
        self._renderer, self._pose, self._rgb = renderer, (camera, R, origin), None
        self.shape = (camera.height, camera.width, 3)

    def array(self) -> np.ndarray:
        """(H, W, 3) uint8, drawn now if it was not yet."""
        if self._rgb is None:
            self._rgb = self._renderer.colour(*self._pose)
        return self._rgb

    @property
    def nbytes(self) -> int:
        """Bytes held: the image once drawn, else the pose's."""
        return self._rgb.nbytes if self._rgb is not None else 96

    def copy(self) -> "GLDeferredRgb":
        out = GLDeferredRgb.__new__(GLDeferredRgb)
        out._renderer, out._pose, out.shape = self._renderer, self._pose, self.shape
        out._rgb = None if self._rgb is None else self._rgb.copy()
        return out
