"""The method's parameters, under the paper's names, with the defaults of docs/METHOD.md.

These models are the bridge from paper to code: every symbol of Sec. III appears here once, with
the equation it belongs to. They import pydantic only.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class _Bounded(_Section):
    """A section whose floats must be finite: NaN or inf in a threshold silently wrecks a run."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class GateConfig(_Bounded):
    """Evidence-gated perception (Sec. III-A)."""

    tau_gate: float = Field(0.08, ge=-1.0, le=1.0, description="run the detector only when the max patch score exceeds tau_gate (Sec. III-A)")
    enabled: bool = Field(True, description="False runs the detector on every frame (the paper's 'no gate' row of Table III)")


class EvidenceConfig(_Bounded):
    """Evidence consolidation (Sec. III-B, Eq. 4-6) and the stop rule."""

    tau_det: float = Field(0.4, ge=0.0, le=1.0, description="detections with max(s_g, s_conf) below tau_det are discarded")
    r_assoc: float = Field(0.75, gt=0.0, description="association radius in metres: an instance joins the nearest cluster closer than this")
    l_min: float = Field(-4.0, ge=-50.0, le=0.0, description="lower clamp of the log-odds belief l(C_k), Eq. 5")
    l_max: float = Field(4.0, gt=0.0, le=50.0, description="upper clamp of the log-odds belief l(C_k), Eq. 5")
    delta: float = Field(0.10, ge=0.0, le=1.0, description="neutral margin delta between s_g and s_conf, Eq. 6")
    alpha_sem: float = Field(0.7, ge=0.0, description="weight alpha_sem of the semantic term, Eq. 6")
    alpha_miss: float = Field(0.3, ge=0.0, description="weight alpha_miss of the miss term, Eq. 7")
    s_miss: float = Field(0.2083, gt=0.0, lt=1.0, description="empirical per-frame miss rate s_miss, Eq. 7")
    tau_stop: float = Field(1.0, description="belief above which a cluster is committed to")
    stop_window: int = Field(5, ge=1, le=10_000, description="length of the stability window, in frames")
    stop_hits: int = Field(2, ge=1, description="frames of the window in which the belief must exceed tau_stop to STOP")
    stop_distance: float = Field(0.5, gt=0.0, description="STOP only within this distance (m, top-down) of the committed cluster's nearest point")
    reach_stop_m: float = Field(
        0.9, ge=0.0, le=5.0,
        description="the stop rule's distance also holds where the path to the committed cluster ends (no reachable cell lies "
        "nearer it) within this distance (m, top-down) of its nearest point: an object on a counter or a desk cannot be "
        "approached to within stop_distance (ApexNav stops at its approach point; 0.9 m is VLFM's stop radius, "
        "inside Habitat's 1 m view-point radius; not in the paper; 0 = off)")
    approach_points: Literal["goal", "all"] = Field(
        "goal", description="goal: the approach goes to, and the stop distance is measured to, the nearest point of the "
        "committed cluster's goal-dominated detections (s_g >= s_conf + delta), so a cluster that absorbed a neighbouring "
        "object (a sink beside the toilet) is approached at the goal's side; all: its nearest point of any detection (the "
        "paper's 'the cluster'; not in the paper's words either way)")
    look_at_target: bool = Field(
        True, description="when the stop rule holds but the committed cluster lies outside the heading's half turn, turn "
        "to face it first, so that the frames before STOP see it (not in the paper; False = off)")
    use_confuser: bool = Field(True, description="use the confuser branch of Eq. 6 (Table V)")
    use_miss: bool = Field(True, description="use the miss term of Eq. 7 (Table V)")
    fusion: Literal["logodds", "average", "none"] = Field(
        "logodds",
        description="logodds: the paper's belief; average: ApexNav's score averaging; none: go to the nearest target cloud at the first detection",
    )
    average_threshold: float = Field(
        0.5, ge=0.0, le=1.0, description="fusion=average: commit when a cluster's mean goal score exceeds this (ApexNav-style)"
    )
    voxel_size: float = Field(0.05, ge=0.0, description="voxel size in metres for downsampling instance point clouds; 0 keeps every point")
    max_points_per_cluster: int = Field(2000, ge=1, description="cap on stored points per cluster (random subsample beyond)")
    outlier_std: float = Field(2.0, ge=0.0, description="drop instance points farther than this many std from the median distance; 0 keeps them all")
    mask_stride: int = Field(4, ge=1, description="back-project every n-th mask pixel in each direction (speed)")
    mask_erode_px: int = Field(1, ge=0, description="skip mask pixels within this many pixels of the mask's edge: edge pixels often see what lies behind or beside the object")
    rho_radius: float = Field(0.1, gt=0.0, description="rho_k of Eq. 6 = share of the instance's points with a cluster point within this radius, metres")
    occlusion_margin: float = Field(0.2, ge=0.0, description="a cluster point counts as visible (v_k, Eq. 7) unless it lies this far (m) behind the measured depth")

    @model_validator(mode="after")
    def _check(self) -> "EvidenceConfig":
        # The belief is clamped to [l_min, l_max], so a tau_stop at or above l_max never stops.
        if not self.l_min <= self.tau_stop < self.l_max:
            raise ValueError(f"tau_stop ({self.tau_stop}) must lie in [l_min, l_max) = [{self.l_min}, {self.l_max}): "
                             "the belief is clamped to that range, so the cluster could never be committed to")
        if self.stop_hits > self.stop_window:
            raise ValueError(f"stop_hits ({self.stop_hits}) is larger than stop_window ({self.stop_window}); "
                             "the agent could never STOP: lower stop_hits or raise stop_window")
        return self


class ExploreConfig(_Section):
    """Active evidence acquisition (Sec. III-C, Eq. 8-9), and the selection rules the paper leaves open."""

    lambda_info: float = Field(1.0, ge=0.0, le=100.0, allow_inf_nan=False, description="weight of information gain G in U(f), Eq. 8")
    lambda_dist: float = Field(1.0, ge=0.0, le=100.0, allow_inf_nan=False, description="weight of path cost C in U(f), Eq. 8")
    use_semantic: bool = Field(True, description="include the value-map term S(f) in U(f) (False = geometric exploration)")
    ray_step_deg: float = Field(5.0, ge=0.1, le=90.0, allow_inf_nan=False, description="angular step of the information-gain rays, degrees")
    ray_range: float = Field(5.0, gt=0.0, le=50.0, allow_inf_nan=False, description="range of the information-gain rays, metres")
    ray_fov_deg: float = Field(79.0, gt=0.0, le=360.0, allow_inf_nan=False, description="horizontal field of view the rays cover, degrees")
    viewpoint_stride: float = Field(0.75, ge=0.05, le=50.0, allow_inf_nan=False, description="spacing of viewpoints along the BFS path, metres")
    viewpoint_anchor: Literal["frontier", "agent"] = Field(
        "frontier", description="where the viewpoint spacing along the path is counted from: back from the frontier end (the default: a "
        "path's viewpoints stay put as the agent moves, so their rays are reused) or forward from the agent"
    )
    semantic_radius: float = Field(0.5, ge=0.0, le=5.0, allow_inf_nan=False, description="S(f) reads the value map within this radius of the frontier's target cell, metres")
    semantic_readout: Literal["median", "max"] = Field(
        "median", description="S(f) from the cells within semantic_radius: median of the seen cells (VLFM's pixel_value_within_radius, "
        "the default) or max of all cells (the paper's wording; picks the noise tail)"
    )
    semantic_norm: Literal["floored", "minmax"] = Field(
        "floored", description="S~ = (S - min_f S) / range, range = max(spread of S over the frontiers, spread of the value map over seen "
        "cells) (floored, the default: weak cues stay weak) or the spread over the frontiers alone (minmax, the paper's Eq. 8)"
    )
    min_frontier_cells: int = Field(5, ge=1, le=100000, description="frontier segments with fewer cells are dropped")
    min_pocket_area: float = Field(
        1.0, ge=0.0, le=100.0, allow_inf_nan=False,
        description="unknown pockets smaller than this (m^2) make no frontier, as VLFM fills small unexplored blobs (not in the paper; 0 = off)"
    )
    segment_radius: float = Field(
        1.0, gt=0.0, le=100.0, allow_inf_nan=False,
        description="frontier segments are split until every piece lies within this of its mean, metres, as ApexNav/FUEL split "
        "them (not in the paper; 100 = off)"
    )
    switch_margin: float = Field(
        0.1, ge=0.0, le=10.0, allow_inf_nan=False,
        description="hysteresis: keep the current frontier unless another's utility beats it by this margin (not in the paper; "
        "0 with switch_calls 1 = off: argmax U on every call)"
    )
    switch_calls: int = Field(3, ge=1, le=1000, description="hysteresis: calls in a row on which a challenger must win by switch_margin to take over (not in the paper)")
    patience_calls: int = Field(
        25, ge=0, le=100000,
        description="give up a target chosen this many times without its path getting 0.25 m shorter than its best (not in the paper; 0 = off)"
    )
    blacklist_reached: bool = Field(
        True, description="blacklist a target the agent stands on (within 0.3 m) while its frontier persists (not in the paper; False = off)"
    )
    drop_zero_gain: bool = Field(
        True, description="a frontier whose viewpoints see no unknown cell (G = 0) is not a candidate (not in the paper; False = off)"
    )
    selection: Literal["utility", "nearest"] = Field(
        "utility", description="utility: argmax U(f); nearest: the closest frontier by path length (CoW-style)"
    )
    max_candidates: int = Field(
        12, ge=0, le=100000,
        description="score only this many frontiers, the nearest by path (plus the one pursued), and stop the path search past "
        "them (not in the paper: bounds planning in large buildings); 0 = every frontier, as Eq. 8"
    )


class MapConfig(_Bounded):
    """The shared top-down grid of the occupancy, explored and value maps."""

    size_cells: int = Field(1000, ge=16, le=10_000, description="the grid is size_cells x size_cells")
    cell_size: float = Field(0.05, gt=0.0, le=1.0, description="cell edge in metres")
    camera_height: float = Field(0.88, gt=0.0, description="camera height over the floor, metres; the floor is at camera z minus this")
    obstacle_min_height: float = Field(0.15, ge=0.0, description="depth points above this height (m, over the floor) are obstacles")
    obstacle_max_height: float = Field(1.5, gt=0.0, description="depth points below this height (m) are obstacles; above is ignored")
    agent_radius: float = Field(0.18, ge=0.0, description="the navigable map is the free map eroded by this radius, metres")
    depth_stride: int = Field(2, ge=1, description="use every n-th depth pixel in each direction when mapping")
    value_min_confidence: float = Field(0.35, ge=0.0, le=1.0, description="VLFM: new confidences below this (and below the stored one) are dropped")

    @model_validator(mode="after")
    def _check(self) -> "MapConfig":
        if self.obstacle_min_height >= self.obstacle_max_height:
            raise ValueError(f"obstacle_min_height ({self.obstacle_min_height}) must be below obstacle_max_height "
                             f"({self.obstacle_max_height}), or nothing is an obstacle")
        return self


class ControlConfig(_Bounded):
    """Following the path to the chosen goal point with discrete actions."""

    initial_spin: bool = Field(True, description="turn a full circle (12 x 30 deg) at the start to seed the maps, as VLFM does")
    forward_m: float = Field(0.25, gt=0.0, description="length of MOVE_FORWARD, metres")
    turn_deg: float = Field(30.0, gt=0.0, le=180.0, description="angle of TURN_LEFT/TURN_RIGHT, degrees")
    lookahead: float = Field(0.5, gt=0.0, description="aim at the path point this far ahead, metres")
    stuck_steps: int = Field(8, ge=1, description="no progress over this many steps counts as stuck")
    stuck_progress: float = Field(0.1, ge=0.0, description="progress under this many metres over stuck_steps counts as none")
    max_steps: int = Field(500, ge=1, description="step budget of an episode")
    type: Literal["grid", "pointnav"] = Field(
        "grid", description="grid: the shortest-path follower on the top-down map (the default); pointnav: VLFM's PointNav "
        "policy drives to the waypoints of that path, as the paper does (needs pointnav_weights)")
    pointnav_weights: Optional[str] = Field(
        None, description="type pointnav: VLFM's checkpoint (data/pointnav_weights.pth) or its plain state dict")
    pointnav_waypoint_m: float = Field(
        1.0, gt=0.0, le=10.0, description="type pointnav: the policy's goal is the path point this far ahead, metres")

    @model_validator(mode="after")
    def _check(self) -> "ControlConfig":
        if self.type == "pointnav" and not self.pointnav_weights:
            raise ValueError("type 'pointnav' needs pointnav_weights: VLFM's data/pointnav_weights.pth (docs/benchmarks.md); "
                             "or use type 'grid'")
        return self


class NavConfig(_Section):
    """All of the method's parameters."""

    gate: GateConfig = Field(default_factory=GateConfig, description="evidence-gated perception")
    evidence: EvidenceConfig = Field(default_factory=EvidenceConfig, description="evidence consolidation and stopping")
    explore: ExploreConfig = Field(default_factory=ExploreConfig, description="active evidence acquisition")
    map: MapConfig = Field(default_factory=MapConfig, description="the top-down maps")
    control: ControlConfig = Field(default_factory=ControlConfig, description="path following")
