"""The camera: open3d RaycastingScene over a house mesh; depth, instances and rooms in one numba pass, the
colour (shaded and textured) in another, run when the frame's RGB is first read (`DeferredRgb`).

Ray directions are ``R @ K^-1 [u, v, 1]`` with the pixel centre of column u at image x = u (the
convention of ``CameraIntrinsics``: cx = (W - 1) / 2), so every direction has camera-z component 1
and the ray parameter ``t_hit`` is the planar z-depth, as in Habitat.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_plugins.sims.procedural.adaptive import coarse_index, learn_normals, scatter, upsample
from aecnav_plugins.sims.procedural.mesh import HouseMesh

_INVALID = np.uint32(0xFFFFFFFF)


@njit(cache=True, fastmath=True)
def _hash(ix, iy):
    """A cheap integer hash of two lattice coordinates -> [0, 1)."""
    h = (np.int64(ix) * 374761393 + np.int64(iy) * 668265263) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    return ((h ^ (h >> 16)) & 0xFFFF) / 65536.0


@njit(cache=True, fastmath=True)
def _noise(a, b):
    ia, ib = np.floor(a), np.floor(b)
    fa, fb = a - ia, b - ib
    fa, fb = fa * fa * (3 - 2 * fa), fb * fb * (3 - 2 * fb)
    v0 = _hash(ia, ib) * (1 - fa) + _hash(ia + 1, ib) * fa
    v1 = _hash(ia, ib + 1) * (1 - fa) + _hash(ia + 1, ib + 1) * fa
    return v0 * (1 - fb) + v1 * fb


@njit(cache=True, fastmath=True)
def _texture(tex, a, b, hz):
    """Brightness factor of texture ``tex`` at face coordinates (a, b) metres."""
    if tex == 1:  # wood grain
        return 0.9 + 0.08 * np.sin(a * 60.0 + 5.0 * _noise(a * 2.0, b * 12.0))
    if tex == 2:  # fabric: fine weave plus grain
        return 0.9 + 0.08 * _hash(np.floor(a * 180.0), np.floor(b * 180.0)) + 0.04 * np.sin(a * 320.0) * np.sin(b * 320.0)
    if tex == 3:  # floor / wall tiles, 0.4 m with grout
        fa, fb = a / 0.4 - np.floor(a / 0.4), b / 0.4 - np.floor(b / 0.4)
        if fa < 0.035 or fb < 0.035:
            return 0.62
        return 0.93 + 0.07 * _hash(np.floor(a / 0.4), np.floor(b / 0.4))
    if tex == 4:  # plaster: soft blotches
        return 0.92 + 0.08 * _noise(a * 2.5, b * 2.5) + 0.03 * (_hash(np.floor(a * 25.0), np.floor(b * 25.0)) - 0.5)
    if tex == 5:  # planks, 0.15 m wide, staggered joints
        j = np.floor(b / 0.15)
        fb = b / 0.15 - j
        k = np.floor(a / 1.2 + _hash(j, 7.0) * 3.0)
        if fb < 0.05 or (a / 1.2 + _hash(j, 7.0) * 3.0) - k < 0.01:
            return 0.68
        return (0.82 + 0.18 * _hash(j, k)) * (0.93 + 0.07 * np.sin(a * 30.0 + 4.0 * _noise(a, b * 8.0)))
    if tex == 6:  # carpet
        return 0.86 + 0.1 * _hash(np.floor(a * 140.0), np.floor(b * 140.0)) + 0.06 * _noise(a * 1.5, b * 1.5)
    if tex == 7:  # screen: a faint reflection band
        return 1.0 + 0.8 * max(0.0, np.sin(a * 2.0 + b * 3.0)) ** 4
    if tex == 8:  # brushed metal
        return 0.9 + 0.1 * np.sin(b * 380.0 + a * 3.0)
    return 1.0


@njit(cache=True, fastmath=True)
def geometry_kernel(t_hit, prim, dirs_cam, R, origin, tri_inst, room_grid, dmin, dmax, depth_out, inst_out, room_out):
    """One pass over N rays: depth (N,) float32, instance (N,) int32, room (N,) int16.

    t_hit (N,) float32 and prim (N,) uint32 per ray; dirs_cam (N, 3), R (3, 3) and origin (3,) float32:
    each ray's direction is formed here as make_rays forms it (the same float32 expression, so the same
    bits), so no (N, 6) ray array has to be written and read. The colour is `color_kernel`'s, a pass of
    its own, so that a frame nobody looks at in colour is not shaded.
    """
    rows, cols = room_grid.shape
    for i in range(t_hit.shape[0]):
        t = t_hit[i]
        p = prim[i]
        if p == 0xFFFFFFFF or not np.isfinite(t):
            depth_out[i] = 0.0
            inst_out[i] = 0
            room_out[i] = -1
            continue
        x, y, z = dirs_cam[i, 0], dirs_cam[i, 1], dirs_cam[i, 2]
        hx = origin[0] + t * (R[0, 0] * x + R[0, 1] * y + R[0, 2] * z)
        hy = origin[1] + t * (R[1, 0] * x + R[1, 1] * y + R[1, 2] * z)
        depth_out[i] = 0.0 if t < dmin else (dmax if t > dmax else t)
        inst_out[i] = tri_inst[p]
        r, c = int(np.floor(hy)), int(np.floor(hx))
        room_out[i] = room_grid[r, c] if (r >= 0 and c >= 0 and r < rows and c < cols) else -1


@njit(cache=True, fastmath=True)
def color_kernel(t_hit, prim, tri_normals, dirs_cam, R, origin, tri_color, tri_tex, rgb_out):
    """One pass over N rays: RGB (N, 3) uint8, shaded and textured; the arguments as `geometry_kernel`'s.

    tri_normals (T, 3) float32: the unit normal of each triangle, as the ray caster reported it.
    """
    lx, ly, lz = 0.35, 0.25, 0.9
    ln = np.sqrt(lx * lx + ly * ly + lz * lz)
    lx, ly, lz = lx / ln, ly / ln, lz / ln
    # lattice cells hashed last; "none yet" is a coordinate no lattice reaches (not nan: fastmath lets the
    # compiler assume no value is nan, so a nan sentinel might never compare unequal)
    pia = pib = pja = pjb = 1e300
    h00 = h10 = h01 = h11 = hj = 0.0
    for i in range(t_hit.shape[0]):
        t = t_hit[i]
        p = prim[i]
        if p == 0xFFFFFFFF or not np.isfinite(t):
            rgb_out[i, 0] = 0
            rgb_out[i, 1] = 0
            rgb_out[i, 2] = 0
            continue
        x, y, z = dirs_cam[i, 0], dirs_cam[i, 1], dirs_cam[i, 2]
        hx = origin[0] + t * (R[0, 0] * x + R[0, 1] * y + R[0, 2] * z)
        hy = origin[1] + t * (R[1, 0] * x + R[1, 1] * y + R[1, 2] * z)
        hz = origin[2] + t * (R[2, 0] * x + R[2, 1] * y + R[2, 2] * z)
        nx, ny, nz = tri_normals[p, 0], tri_normals[p, 1], tri_normals[p, 2]
        anx, any_, anz = abs(nx), abs(ny), abs(nz)
        if anz >= anx and anz >= any_:
            a, b = hx, hy
        elif anx >= any_:
            a, b = hy, hz
        else:
            a, b = hx, hz
        tex = tri_tex[p]
        if tex == 4:  # plaster (walls, ceiling: most pixels), _texture's formula with its lattice hashes memoised
            na, nb = a * 2.5, b * 2.5
            ia, ib = np.floor(na), np.floor(nb)
            if ia != pia or ib != pib:  # neighbouring pixels mostly share the noise cell
                pia, pib = ia, ib
                h00, h10, h01, h11 = _hash(ia, ib), _hash(ia + 1, ib), _hash(ia, ib + 1), _hash(ia + 1, ib + 1)
            fa, fb = na - ia, nb - ib
            fa, fb = fa * fa * (3 - 2 * fa), fb * fb * (3 - 2 * fb)
            v0 = h00 * (1 - fa) + h10 * fa
            v1 = h01 * (1 - fa) + h11 * fa
            ja, jb = np.floor(a * 25.0), np.floor(b * 25.0)
            if ja != pja or jb != pjb:
                pja, pjb = ja, jb
                hj = _hash(ja, jb)
            f = 0.92 + 0.08 * (v0 * (1 - fb) + v1 * fb) + 0.03 * (hj - 0.5)
        else:
            f = _texture(tex, a, b, hz)
        ndl = abs(nx * lx + ny * ly + nz * lz)
        light = (0.42 + 0.58 * ndl) / (1.0 + 0.03 * t)
        if anz < 0.5:  # soft contact shadow near the floor
            light *= 0.82 + 0.18 * min(1.0, hz / 0.25)
        for ch in range(3):
            v = tri_color[p, ch] * f * light * 255.0
            rgb_out[i, ch] = 255 if v > 255.0 else (0 if v < 0.0 else np.uint8(v))


@njit(cache=True, fastmath=True)
def make_rays(dirs_cam, R, t, out):
    """out (N, 6) float32 = (t, R @ dirs_cam[i]) for (N, 3) camera-frame directions."""
    for i in range(dirs_cam.shape[0]):
        x, y, z = dirs_cam[i, 0], dirs_cam[i, 1], dirs_cam[i, 2]
        out[i, 0], out[i, 1], out[i, 2] = t[0], t[1], t[2]
        out[i, 3] = R[0, 0] * x + R[0, 1] * y + R[0, 2] * z
        out[i, 4] = R[1, 0] * x + R[1, 1] * y + R[1, 2] * z
        out[i, 5] = R[2, 0] * x + R[2, 1] * y + R[2, 2] * z


class Renderer:
    """Renders one house from any camera pose; the BVH is built once per house."""

    def __init__(self, mesh: HouseMesh, room_grid: np.ndarray, nthreads: int = 0, adaptive: bool = False):
        self.mesh, self.nthreads, self.adaptive = mesh, int(nthreads), bool(adaptive)
        self.room_grid = np.ascontiguousarray(room_grid, np.int16)
        self._scene = None  # open3d's RaycastingScene, built on the first cast (`scene`)
        self._camera: CameraIntrinsics | None = None
        self._tri_normals = np.zeros((len(mesh.triangles), 3), np.float32)
        """(T, 3) unit normal of each triangle, as the ray caster reports it (filled from every cast's hits)."""

    @property
    def scene(self):
        """open3d's RaycastingScene of the mesh (its BVH), built on first use: the rasteriser, a subclass, casts only
        for segment queries, which a run reading its episodes' view points from a file never makes, and open3d
        itself (about a second to import) is imported then."""
        if self._scene is None:
            import open3d as o3d

            self._scene = o3d.t.geometry.RaycastingScene()
            self._scene.add_triangles(o3d.core.Tensor(self.mesh.vertices), o3d.core.Tensor(self.mesh.triangles))
        return self._scene

    def _rays_cam(self, camera: CameraIntrinsics) -> np.ndarray:
        """(H * W, 3) float32 camera-frame directions; (re)builds every per-resolution buffer on a new camera.

        The buffers live as long as the resolution does, so a frame allocates little beyond what it
        returns and its (N,) hit arrays (t, primitive; a deferred colour keeps them): the coarse
        directions and rays of the adaptive scheme, or the full (N, 6) rays when every pixel is cast.
        """
        if self._camera != camera:
            u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64))
            d = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], -1)
            self._dirs_cam = d.reshape(-1, 3).astype(np.float32)
            self._rays = None  # (N, 6), built on the first render that casts every pixel
            self._coarse = coarse_index(camera.height, camera.width)
            self._dirs_coarse = np.ascontiguousarray(self._dirs_cam[self._coarse])
            self._rays_coarse = np.empty((len(self._coarse), 6), np.float32)
            self._camera = camera
        return self._dirs_cam

    def release_buffers(self) -> None:
        """Free the per-resolution buffers (up to 15 MB at 640 x 480); the next render rebuilds them."""
        self._camera = None
        self._dirs_cam = self._rays = self._coarse = self._dirs_coarse = self._rays_coarse = None

    def cast(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        """Cast (N, 6) float32 rays (origin, direction); returns t_hit, primitive_ids, primitive_normals as numpy."""
        import open3d as o3d

        out = self.scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, np.float32)), nthreads=self.nthreads)
        hit = {k: out[k].numpy() for k in ("t_hit", "primitive_ids", "primitive_normals")}
        learn_normals(hit["primitive_ids"], hit["primitive_normals"], self._tri_normals)
        return hit

    def first_instance(self, origins: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Instance id first hit on the segment origin -> target, for (N, 3) arrays; 0 = structure, -1 = nothing."""
        d = (targets - origins).astype(np.float32)
        hit = self.cast(np.concatenate([origins.astype(np.float32), d], 1))
        ok = (hit["primitive_ids"] != _INVALID) & (hit["t_hit"] <= 1.0 + 1e-3)
        out = np.full(len(origins), -1, np.int64)
        out[ok] = self.mesh.tri_instance[hit["primitive_ids"][ok]]
        return out

    def _cast_adaptive(self, R: np.ndarray, origin: np.ndarray, h: int, w: int) -> dict[str, np.ndarray]:
        """Primary hits of every pixel from casts at every other pixel plus the pixels where they disagree (adaptive.py).

        The coarse rays are built straight from their directions (the same ``make_rays`` arithmetic as the
        full rays, so the same bits) instead of gathered from the full ray array.
        """
        make_rays(self._dirs_coarse, R, origin, self._rays_coarse)
        lo = self.cast(self._rays_coarse)
        t, prim = np.empty(h * w, np.float32), np.empty(h * w, np.uint32)  # fresh: a deferred colour keeps them
        need = upsample(lo["t_hit"], lo["primitive_ids"], h, w, t, prim)
        if len(need):
            rays_fine = np.empty((len(need), 6), np.float32)
            make_rays(self._dirs_cam[need], R, origin, rays_fine)
            fine = self.cast(rays_fine)
            scatter(need, fine["t_hit"], fine["primitive_ids"], t, prim)
        self.last_ray_share = (len(self._coarse) + len(need)) / (h * w)
        return {"t_hit": t, "primitive_ids": prim}

    def render(self, camera: CameraIntrinsics, pose_house_from_cam: np.ndarray) -> dict[str, np.ndarray]:
        """rgb (H, W, 3) uint8, depth_m (H, W) float32 (planar z; < depth_min -> 0, > depth_max -> depth_max),
        instance_ids (H, W) int32 (0 = structure), room_ids (H, W) int16 (-1 = none)."""
        frame = self.render_deferred(camera, pose_house_from_cam)
        return {**frame, "rgb": frame["rgb"].array()}

    def render_deferred(self, camera: CameraIntrinsics, pose_house_from_cam: np.ndarray) -> dict:
        """`render`'s frame with its colour not shaded yet: ``rgb`` is a `DeferredRgb` (``.array()`` shades it)."""
        dirs = self._rays_cam(camera)
        R = np.array(pose_house_from_cam[:3, :3], np.float32)  # copies: a deferred colour keeps them
        origin = np.array(pose_house_from_cam[:3, 3], np.float32)
        n, (h, w) = len(dirs), (camera.height, camera.width)
        if self.adaptive:
            hit = self._cast_adaptive(R, origin, h, w)
        else:
            if self._rays is None:
                self._rays = np.empty((n, 6), np.float32)
            make_rays(dirs, R, origin, self._rays)
            hit = self.cast(self._rays)
        t, prim = hit["t_hit"], hit["primitive_ids"]
        depth, inst, room = np.empty(n, np.float32), np.empty(n, np.int32), np.empty(n, np.int16)
        geometry_kernel(t, prim, dirs, R, origin, self.mesh.tri_instance, self.room_grid, np.float32(camera.depth_min_m),
                        np.float32(camera.depth_max_m), depth, inst, room)
        return {"rgb": DeferredRgb(self, t, prim, dirs, R, origin, (h, w)), "depth_m": depth.reshape(h, w),
                "instance_ids": inst.reshape(h, w), "room_ids": room.reshape(h, w)}


class DeferredRgb:
    """The colour of one rendered frame, shaded on its first read (`array`) from the frame's hits.

    The shading reads the hits (planar depth and triangle per pixel), the camera rays and pose, and
    the renderer's per-triangle tables: colours and textures never change, and a triangle's normal is
    the same bits each time the ray caster reports it, so the image is the one an immediate shading
    would have made. ``nbytes`` and ``copy`` are what `FrameCache` asks of a frame's values; a copy
    shares the hits (nothing writes them) and copies an image already shaded.
    """

    __slots__ = ("_renderer", "_hits", "_rgb", "shape")

    def __init__(self, renderer: Renderer, t: np.ndarray, prim: np.ndarray, dirs: np.ndarray, R: np.ndarray, origin: np.ndarray,
                 size: tuple[int, int]):
        self._renderer, self._hits, self._rgb = renderer, (t, prim, dirs, R, origin), None
        self.shape = (*size, 3)

    def array(self) -> np.ndarray:
        """(H, W, 3) uint8, shaded now if it was not yet (then the hits are let go)."""
        if self._rgb is None:
            t, prim, dirs, R, origin = self._hits
            r = self._renderer
            rgb = np.empty((len(t), 3), np.uint8)
            color_kernel(t, prim, r._tri_normals, dirs, R, origin, r.mesh.tri_color, r.mesh.tri_tex, rgb)
            self._rgb, self._hits = rgb.reshape(self.shape), None
        return self._rgb

    @property
    def nbytes(self) -> int:
        """Bytes held: the image once shaded, else the hits (8 a pixel: depth and triangle)."""
        return self._rgb.nbytes if self._rgb is not None else self._hits[0].nbytes + self._hits[1].nbytes

    def copy(self) -> "DeferredRgb":
        out = DeferredRgb.__new__(DeferredRgb)
        out._renderer, out._hits, out.shape = self._renderer, self._hits, self.shape
        out._rgb = None if self._rgb is None else self._rgb.copy()
        return out
