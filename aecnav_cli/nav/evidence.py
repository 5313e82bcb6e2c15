"""Evidence consolidation (paper Sec. III-B, Eq. 4-7): instances become 3D clusters with a log-odds
belief that goal, confuser and miss evidence move; the stop rule reads the beliefs.

Per frame, each detection (mask, s_g, s_conf) with max(s_g, s_conf) >= tau_det is back-projected
through depth into world points (every ``mask_stride``-th pixel off the mask's edge, outliers
removed, voxel-downsampled) and joins the nearest cluster if that is closer than ``r_assoc``;
otherwise it starts a new cluster at l = 0 that this observation updates at once. Then

    l <- clamp(l + dl_sem + dl_miss, l_min, l_max)
    dl_sem  = +alpha_sem rho logit(s~_g)     if s_g >= s_conf + delta
            = -alpha_sem rho logit(s~_conf)  if s_conf >= s_g + delta
            = 0                              otherwise
    dl_miss = -alpha_miss v logit(1 - s_miss)   for clusters with l > 0, in view, not matched
    s~ = 0.5 + 0.5 (s - tau_det) / (1 - tau_det), clipped to [0.5, 1 - 1e-6]

Choices the paper leaves open (docs/METHOD.md section 3):
- distance instance <-> cluster: the larger of (instance centroid -> nearest cluster point) and
  (cluster centroid -> nearest instance point), 3D. Each centre must lie near the other's points, so a
  partial view of a large object still joins it, while a chair standing next to a sofa does not (the
  sofa's centre is far from every chair point, though the chair's centre is close to the sofa);
- rho_k: share of the instance's points that have a cluster point within ``rho_radius`` (1 for a new cluster);
- v_k: share of the cluster's points that project into the image, lie in the depth range and are not
  more than ``occlusion_margin`` behind the measured depth; a pixel without valid depth does not count
  as seeing the point (no depth, no evidence of absence);
- a frame whose gate stayed closed is a frame in which nothing was detected (misses apply);
- commitment is sticky: the committed cluster stays committed while it is confident, else the most
  confident cluster takes over. STOP: confident in >= stop_hits of the last stop_window frames and
  within stop_distance (top-down) of the cluster's nearest point.

``fusion="average"`` (ApexNav): a cluster's score is the running mean of its detections' s_g,
confident above ``average_threshold``; no confuser or miss terms. ``fusion="none"`` (the paper's
"w/o consolidation"): commit to the first detection with s_g >= tau_det and s_g >= s_conf, never
revise, STOP within stop_distance of it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from aecnav_cli.kinds import CameraIntrinsics, Detection, Observation
from aecnav_cli.nav.params import EvidenceConfig

_MIN_STRIDED_POINTS = 16  # below this many strided pixels a thin mask is back-projected at full resolution
_EPS = 1e-9  # so that s_g = s_conf + delta, written in decimals, takes the branch it reads as


# ----------------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------------


def backproject_mask(
    mask: np.ndarray,
    depth_m: np.ndarray,
    camera: CameraIntrinsics,
    pose_world_from_cam: np.ndarray,
    stride: int = 4,
    erode_px: int = 0,
    max_points: int | None = None,
) -> np.ndarray:
    """World points of a mask's pixels with valid depth.

    mask: (H, W) bool; depth_m: (H, W) float32, metres, 0 = invalid; pose_world_from_cam: (4, 4).
    Every ``stride``-th pixel in each direction is used, and only pixels whose neighbours ``erode_px``
    away (up, down, left, right) are in the mask too: a 1-pixel error of the mask's edge lands on the
    background, metres away in depth. A mask too thin for that is used at full resolution, then whole.
    A large mask is thinned further to about ``max_points`` pixels (a close-up fills half the image).
    Returns (N, 3) float64, world metres.
    """
    h, w = mask.shape

    def sample(s: int, k: int) -> tuple[np.ndarray, np.ndarray]:
        d = depth_m[::s, ::s]
        rows, cols = np.nonzero(mask[::s, ::s] & (d >= camera.depth_min_m) & (d <= camera.depth_max_m))
        if max_points and len(rows) > max_points:
            step = -(-len(rows) // max_points)
            rows, cols = rows[::step], cols[::step]
        v, u = rows * s, cols * s
        if k > 0 and len(v):
            inner = (
                mask[np.maximum(v - k, 0), u]
                & mask[np.minimum(v + k, h - 1), u]
                & mask[v, np.maximum(u - k, 0)]
                & mask[v, np.minimum(u + k, w - 1)]
            )
            v, u = v[inner], u[inner]
        return v, u

    s, k = max(int(stride), 1), max(int(erode_px), 0)
    for s_try, k_try in dict.fromkeys([(s, k), (1, k), (1, 0)]):
        v, u = sample(s_try, k_try)
        if len(v) >= _MIN_STRIDED_POINTS:
            break
    z = depth_m[v, u].astype(np.float64)
    pts_c = np.stack([(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z], axis=1)
    return pts_c @ pose_world_from_cam[:3, :3].T + pose_world_from_cam[:3, 3]


def remove_outliers(points: np.ndarray, n_std: float) -> np.ndarray:
    """Drop points farther from the median point than median + n_std * std of those distances.

    Mask bleed onto the background shows up as a few points far behind the object. (N, 3) -> (M, 3).
    """
    if len(points) < 4 or n_std <= 0:
        return points
    d = np.linalg.norm(points - np.median(points, axis=0), axis=1)
    return points[d <= np.median(d) + n_std * d.std()]


def voxel_downsample(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point (the mean) per occupied voxel of edge ``voxel_m``. (N, 3) -> (M, 3), M <= N."""
    if len(points) == 0 or voxel_m <= 0:
        return points
    k = np.floor(points / voxel_m).astype(np.int64) + (1 << 20)  # +-52 km at 5 cm: always positive
    key = (k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]
    _, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    out = np.empty((len(counts), 3))
    for axis in range(3):
        out[:, axis] = np.bincount(inv, weights=points[:, axis]) / counts
    return out


def visible_fraction(points_w: np.ndarray, obs: Observation, occlusion_margin_m: float) -> float:
    """v_k of Eq. 7: share of ``points_w`` (N, 3, world) the current camera should see.

    A point counts when it projects inside the image, its camera depth is within the camera's range,
    the measured depth there is valid and the point is not more than ``occlusion_margin_m`` behind it.
    """
    if len(points_w) == 0:
        return 0.0
    cam = obs.camera
    t = obs.pose_world_from_cam[:3, 3]
    pc = (points_w - t) @ obs.pose_world_from_cam[:3, :3]  # R^T (p - t), row-wise
    z = pc[:, 2]
    ok = (z >= cam.depth_min_m) & (z <= cam.depth_max_m)
    zs = np.where(ok, z, 1.0)
    u = np.floor(cam.fx * pc[:, 0] / zs + cam.cx + 0.5).astype(np.int64)
    v = np.floor(cam.fy * pc[:, 1] / zs + cam.cy + 0.5).astype(np.int64)
    ok &= (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
    idx = np.flatnonzero(ok)
    measured = obs.depth_m[v[idx], u[idx]]
    seen = (measured > 0) & (z[idx] <= measured + occlusion_margin_m)
    return float(seen.sum()) / len(points_w)


# ----------------------------------------------------------------------------------------------
# The evidence terms
# ----------------------------------------------------------------------------------------------


def logit(x: float) -> float:
    """log(x / (1 - x))."""
    return math.log(x / (1.0 - x))


def rescale_score(s: float, tau_det: float) -> float:
    """s~: maps [tau_det, 1] onto [0.5, 1), so a kept detection has a non-negative logit."""
    return min(max(0.5 + 0.5 * (s - tau_det) / (1.0 - tau_det), 0.5), 1.0 - 1e-6)


def semantic_term(s_g: float, s_conf: float, rho: float, cfg: EvidenceConfig) -> float:
    """dl_sem of Eq. 6 for one detection matched to a cluster with overlap ``rho`` in [0, 1]."""
    if s_g >= s_conf + cfg.delta - _EPS:
        return cfg.alpha_sem * rho * logit(rescale_score(s_g, cfg.tau_det))
    if cfg.use_confuser and s_conf >= s_g + cfg.delta - _EPS:
        return -cfg.alpha_sem * rho * logit(rescale_score(s_conf, cfg.tau_det))
    return 0.0


def miss_term(visibility: float, cfg: EvidenceConfig) -> float:
    """dl_miss of Eq. 7 for a positive cluster with visibility fraction ``visibility`` left undetected."""
    return -cfg.alpha_miss * visibility * logit(1.0 - cfg.s_miss)


# ----------------------------------------------------------------------------------------------
# Clusters and the belief filter
# ----------------------------------------------------------------------------------------------


@dataclass
class Cluster:
    """One hypothesised object instance in the world."""

    id: int
    points_w: np.ndarray
    """(N, 3) float64 world points, voxel-downsampled and capped."""
    belief: float = 0.0
    """Log-odds l(C_k) that this is the goal (fusion=logodds)."""
    history: deque = field(default_factory=deque)
    """Per frame, whether the cluster was confident (belief > tau_stop); the last stop_window frames."""
    n_obs: int = 0
    """Detections fused into the cluster."""
    n_goal: int = 0
    """Of those, goal-dominated (s_g >= s_conf + delta)."""
    n_confuser: int = 0
    """Of those, confuser-dominated (s_conf >= s_g + delta)."""
    n_miss: int = 0
    """Frames in which a miss term lowered the belief."""
    goal_score_sum: float = 0.0
    """Sum of s_g of its detections (fusion=average uses the mean)."""
    label_scores: dict = field(default_factory=dict)
    """Label -> summed score; the goal's label is the goal name."""
    last_seen_frame: int = -1
    goal_points_w: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    """(M, 3) world points of its goal-dominated detections alone (s_g >= s_conf + delta), voxel-downsampled
    and capped: a cluster that absorbed a neighbouring object (a sink beside the toilet) keeps where the goal is."""
    approach_goal_points: bool = False
    """Measure the approach and the stop distance to ``goal_points_w`` when it has points (``approach_points: goal``)."""
    _tree: cKDTree | None = field(default=None, repr=False)

    @property
    def centroid(self) -> np.ndarray:
        """(3,) mean of the points, world metres."""
        return self.points_w.mean(axis=0)

    @property
    def mean_goal_score(self) -> float:
        """Running mean of s_g over its detections (ApexNav-style fusion)."""
        return self.goal_score_sum / self.n_obs if self.n_obs else 0.0

    @property
    def best_label(self) -> str | None:
        """The label with the highest summed score (goal or a confuser)."""
        return max(self.label_scores, key=self.label_scores.get) if self.label_scores else None

    @property
    def tree(self) -> cKDTree:
        """KD-tree over the points, rebuilt lazily after they change."""
        if self._tree is None:
            self._tree = cKDTree(self.points_w)
        return self._tree

    @property
    def approach_points_w(self) -> np.ndarray:
        """(K, 3) the points the approach goes to and the stop rule measures: the goal-dominated
        detections' points with ``approach_goal_points`` (while there are any), else every point."""
        return self.goal_points_w if self.approach_goal_points and len(self.goal_points_w) else self.points_w

    def distance_xy(self, xy: np.ndarray) -> float:
        """Top-down distance from ``xy`` (2,) to the nearest approach point, metres."""
        return float(np.min(np.linalg.norm(self.approach_points_w[:, :2] - np.asarray(xy, float)[:2], axis=1)))

    def nearest_point_xy(self, xy: np.ndarray) -> np.ndarray:
        """(2,) the top-down position of the approach point nearest to ``xy``."""
        pts = self.approach_points_w
        i = int(np.argmin(np.linalg.norm(pts[:, :2] - np.asarray(xy, float)[:2], axis=1)))
        return pts[i, :2].copy()


class Evidence:
    """Clusters and their beliefs, one frame at a time (Sec. III-B), and the stop rule."""

    def __init__(self, cfg: EvidenceConfig):
        self.cfg = cfg
        self.reset()

    def reset(self, goal: str = "goal") -> None:
        """Forget every cluster (a new episode); ``goal`` names the goal's label in ``label_scores``."""
        self.goal = goal
        self.clusters: list[Cluster] = []
        self.frame = 0
        self.n_dropped = 0
        """Detections discarded by tau_det this episode."""
        self._next_id = 0
        self._committed_id: int | None = None
        self._rng = np.random.default_rng(0)
        self._goal_rng = np.random.default_rng(1)  # its own stream: the clusters' points do not depend on approach_points
        self.last_assignments: list[int | None] = []
        """Per detection of the last frame, the id of the cluster it joined (None: dropped, no points)."""

    # -- per frame ---------------------------------------------------------------------------

    def update(self, detections: list[Detection], obs: Observation, gate_open: bool) -> None:
        """Fold one frame's detections (empty when the gate stayed closed) into the clusters."""
        self.frame += 1
        cfg = self.cfg
        keep = [max(d.goal_score, d.confuser_score) >= cfg.tau_det for d in detections]
        kept = [d for d, k in zip(detections, keep) if k]
        self.n_dropped += len(detections) - len(kept)
        self.last_assignments = [None] * len(detections)
        if cfg.fusion == "none":
            self._update_none(kept, obs)  # no association in this mode: nothing "joins"
            return
        dl: dict[int, float] = {}
        matched: set[int] = set()
        kept_index = [i for i, k in enumerate(keep) if k]
        for i, det in zip(kept_index, kept):
            pts = self.instance_points(det, obs)
            if len(pts) == 0:
                continue
            cluster, rho = self._associate(pts)
            self.last_assignments[i] = cluster.id
            self._observe(cluster, det, pts)
            matched.add(cluster.id)
            if cfg.fusion == "logodds":
                dl[cluster.id] = dl.get(cluster.id, 0.0) + semantic_term(det.goal_score, det.confuser_score, rho, cfg)
        if cfg.fusion == "logodds" and cfg.use_miss:
            for c in self.clusters:
                if c.belief > 0 and c.id not in matched:
                    v = visible_fraction(c.points_w, obs, cfg.occlusion_margin)
                    if v > 0:
                        dl[c.id] = dl.get(c.id, 0.0) + miss_term(v, cfg)
                        c.n_miss += 1
        by_id = {c.id: c for c in self.clusters}
        for cid, d in dl.items():
            by_id[cid].belief = float(np.clip(by_id[cid].belief + d, cfg.l_min, cfg.l_max))
        for c in self.clusters:
            c.history.append(self._confident(c))
        self._update_commitment()

    def instance_points(self, det: Detection, obs: Observation) -> np.ndarray:
        """The cleaned world points (N, 3) of one detection's mask."""
        cfg = self.cfg
        pts = backproject_mask(
            det.mask, obs.depth_m, obs.camera, obs.pose_world_from_cam,
            cfg.mask_stride, cfg.mask_erode_px, cfg.max_points_per_cluster,
        )  # never more points per instance than a cluster keeps
        return voxel_downsample(remove_outliers(pts, cfg.outlier_std), cfg.voxel_size)

    def _new_cluster(self, pts: np.ndarray) -> Cluster:
        c = Cluster(id=self._next_id, points_w=pts, history=deque(maxlen=self.cfg.stop_window),
                    approach_goal_points=self.cfg.approach_points == "goal")
        self._next_id += 1
        self.clusters.append(c)
        self._cap(c)
        return c

    def _associate(self, pts: np.ndarray) -> tuple[Cluster, float]:
        """The cluster ``pts`` joins (fused in) and rho_k; a new cluster with rho = 1 if none is near."""
        centroid = pts.mean(axis=0)
        own_tree = None
        best, best_d = None, self.cfg.r_assoc
        for c in self.clusters:
            lo, hi = c.points_w.min(axis=0), c.points_w.max(axis=0)  # cheap box test before the trees
            if np.linalg.norm(np.maximum(0.0, np.maximum(lo - centroid, centroid - hi))) >= best_d:
                continue
            d_in, _ = c.tree.query(centroid)
            if d_in >= best_d:
                continue
            own_tree = own_tree or cKDTree(pts)
            d_out, _ = own_tree.query(c.centroid)
            d = max(d_in, d_out)
            if d < best_d:
                best, best_d = c, d
        if best is None:
            return self._new_cluster(pts), 1.0
        d, _ = best.tree.query(pts, distance_upper_bound=self.cfg.rho_radius)
        rho = float(np.mean(np.isfinite(d)))
        best.points_w = voxel_downsample(np.concatenate([best.points_w, pts]), self.cfg.voxel_size)
        self._cap(best)
        return best, rho

    def _cap(self, c: Cluster) -> None:
        n = self.cfg.max_points_per_cluster
        if len(c.points_w) > n:
            c.points_w = c.points_w[self._rng.choice(len(c.points_w), n, replace=False)]
        c._tree = None

    def _observe(self, c: Cluster, det: Detection, pts: np.ndarray) -> None:
        c.n_obs += 1
        c.last_seen_frame = self.frame
        c.goal_score_sum += det.goal_score
        if det.goal_score >= det.confuser_score + self.cfg.delta - _EPS:
            c.n_goal += 1
            if self.cfg.approach_points == "goal":
                gp = voxel_downsample(np.concatenate([c.goal_points_w, pts]), self.cfg.voxel_size)
                n = self.cfg.max_points_per_cluster
                c.goal_points_w = gp[self._goal_rng.choice(len(gp), n, replace=False)] if len(gp) > n else gp
        elif det.confuser_score >= det.goal_score + self.cfg.delta - _EPS:
            c.n_confuser += 1
        c.label_scores[self.goal] = c.label_scores.get(self.goal, 0.0) + det.goal_score
        if det.confuser_label and det.confuser_score > 0:
            lab = det.confuser_label
            c.label_scores[lab] = c.label_scores.get(lab, 0.0) + det.confuser_score

    def _update_none(self, kept: list[Detection], obs: Observation) -> None:
        """The paper's "w/o consolidation": commit to the first goal instance's cloud, never revise."""
        if self._committed_id is None:
            for det in kept:
                if det.goal_score >= self.cfg.tau_det and det.goal_score >= det.confuser_score:
                    pts = self.instance_points(det, obs)
                    if len(pts):
                        c = self._new_cluster(pts)
                        self._observe(c, det, pts)
                        self._committed_id = c.id
                        break
        for c in self.clusters:
            c.history.append(True)

    # -- decisions ---------------------------------------------------------------------------

    def _confident(self, c: Cluster) -> bool:
        if self.cfg.fusion == "average":
            return c.mean_goal_score > self.cfg.average_threshold
        if self.cfg.fusion == "none":
            return c.id == self._committed_id
        return c.belief > self.cfg.tau_stop

    def score(self, c: Cluster) -> float:
        """The quantity the decision reads: belief (logodds), mean s_g (average), 1/0 (none)."""
        if self.cfg.fusion == "average":
            return c.mean_goal_score
        if self.cfg.fusion == "none":
            return float(c.id == self._committed_id)
        return c.belief

    def _update_commitment(self) -> None:
        current = self._get(self._committed_id)
        if current is not None and self._confident(current):
            return
        confident = [c for c in self.clusters if self._confident(c)]
        self._committed_id = max(confident, key=self.score).id if confident else None

    def _get(self, cid: int | None) -> Cluster | None:
        return next((c for c in self.clusters if c.id == cid), None)

    def committed(self) -> Cluster | None:
        """The cluster the agent navigates to, or None while no cluster is confident (explore)."""
        return self._get(self._committed_id)

    def should_stop(self, agent_xy: np.ndarray) -> bool:
        """STOP: the committed cluster was confident in >= stop_hits of the last stop_window frames
        and the agent is within stop_distance of its nearest point (top-down). fusion=none: distance only."""
        c = self.committed()
        if c is None or c.distance_xy(agent_xy) > self.cfg.stop_distance:
            return False
        return self.window_holds(c)

    def window_holds(self, c: Cluster) -> bool:
        """The belief half of the stop rule: ``c`` was confident in >= stop_hits of the last
        stop_window frames (fusion=none: always)."""
        return self.cfg.fusion == "none" or sum(c.history) >= self.cfg.stop_hits
