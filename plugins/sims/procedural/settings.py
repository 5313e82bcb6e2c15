"""Settings of the embedded procedural world (imports pydantic only)."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, model_validator

HM3D_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")
"""HM3D-v2 ObjectNav goal categories, in Habitat's id order."""

DEFAULT_GOALS = HM3D_CATEGORIES + (
    "sink",
    "bathtub",
    "stool",
    "printer",
    "coffee_machine",
    "trash_can",
    "water_dispenser",
    "bench",
)
"""The default goal set: the HM3D six, two MP3D ones, and real-world targets with close confusers."""


class ProceduralSettings(BaseModel):
    """The embedded world: seeded multi-room houses, a Habitat-like rig, Habitat-like scoring."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    seed: int = Field(0, description="seed of the house and episode set: same seed, same houses and episodes")
    num_scenes: int = Field(10, ge=1, le=100_000, description="number of houses in the generated episode set")
    episodes_per_scene: int = Field(10, ge=1, le=10_000, description="episodes generated per house (10 x 10 = the paper's first-100 protocol)")
    min_rooms: int = Field(3, ge=2, le=12, description="fewest rooms per house")
    max_rooms: int = Field(10, ge=2, le=12, description="most rooms per house")
    private_rooms: Literal["any", "leaf"] = Field(
        "any", description="'leaf': every bedroom, bathroom and office has one door, to a public room, as ProcTHOR builds "
        "them; 'any': the door tree only prefers that, so a private room can lie between two others (the default, for "
        "the measured reference numbers)"
    )
    layout: Literal["flat", "hm3d"] = Field(
        "flat", description="'flat': homes of min_rooms to max_rooms rooms (the default, for the measured reference numbers); "
        "'hm3d': buildings the size of HM3D scenes, 10 to 19 rooms (HM3D-Semantics: 14.4 per scene) and about 110 m2 "
        "navigable (HM3D: 112.5 m2 per scene), organised around hallways; min_rooms and max_rooms then do not apply"
    )
    goal_categories: tuple[str, ...] = Field(
        DEFAULT_GOALS, description="categories episodes may ask for (snake_case world categories); absent ones are skipped per house"
    )
    width: int = Field(640, ge=16, le=8192, description="image width in pixels (Habitat ObjectNav: 640)")
    height: int = Field(480, ge=16, le=8192, description="image height in pixels (Habitat ObjectNav: 480)")
    hfov_deg: float = Field(79.0, gt=10.0, lt=170.0, description="horizontal field of view in degrees (Habitat ObjectNav: 79)")
    camera_height: float = Field(0.88, gt=0.1, description="camera height over the floor in metres (Habitat ObjectNav: 0.88)")
    depth_min: float = Field(0.5, ge=0.0, description="closer depth readings are invalid (0), metres (Habitat: 0.5)")
    depth_max: float = Field(5.0, gt=0.0, description="farther depth readings are clipped to this value, metres (Habitat: 5.0)")
    agent_radius: float = Field(0.18, gt=0.0, description="agent radius for collisions and the navigation grid, metres (Habitat: 0.18)")
    agent_height: float = Field(
        0.88, gt=0.0, description="parts lower than this (and above 5 cm) block the agent, metres (Habitat: 0.88)"
    )
    forward_step_m: float = Field(0.25, gt=0.0, description="length of MOVE_FORWARD, metres (Habitat: 0.25)")
    turn_deg: float = Field(30.0, gt=0.0, le=180.0, description="angle of TURN_LEFT / TURN_RIGHT, degrees (Habitat: 30)")
    success_distance: float = Field(0.1, gt=0.0, description="STOP within this geodesic distance of a view point succeeds, metres (Habitat ObjectNav: 0.1)")
    viewpoint_radius: float = Field(
        1.0, gt=0.0, description="view points are navigable positions within this distance of the goal instance that see it, metres (Habitat: 1.0)"
    )
    start_geodesic_min: float = Field(2.0, ge=0.0, description="shortest start-to-goal geodesic distance of an episode, metres")
    start_geodesic_max: float = Field(30.0, gt=0.0, description="longest start-to-goal geodesic distance of an episode, metres (OVON: 30)")
    min_geo_to_euclid: float = Field(1.05, ge=1.0, description="reject starts whose geodesic / euclidean ratio is below this (OVON: 1.05)")
    goal_outside_start_room: bool = Field(
        True, description="start in a room that holds no instance of the goal category, so the agent has to search"
    )
    sighting_min_fraction: float = Field(
        0.001, gt=0.0, le=1.0, description="metrics only: a goal instance is sighted in a frame when at least this share of the "
        "frame's pixels (0.001 = 307 px at 640x480) shows it inside the depth range; first_sighting_step is the first such step"
    )
    episodes_file: Optional[str] = Field(
        None, description="read episodes from this Habitat ObjectNav json.gz instead of generating them"
    )
    nav_cell_m: float = Field(0.05, gt=0.0, le=0.2, description="cell size of the navigation grid (collisions, geodesics), metres")
    action_duration_s: float = Field(0.25, gt=0.0, description="simulated time a discrete action takes, seconds (for Observation.stamp_s)")
    render_threads: int = Field(
        1, ge=0, le=1024, description="rendering threads (open3d's ray casting; llvmpipe's LP_NUM_THREADS when the "
        "environment does not set it); 0 lets open3d use every core. 1 because the runner parallelises over episodes "
        "(one world per worker process) and extra threads then only oversubscribe the cores"
    )
    renderer: Literal["raster", "raycast"] = Field(
        "raster", description="'raster': OpenGL through EGL (Mesa's llvmpipe on a machine without a GPU), about 2.5x less CPU a step "
        "at 640x480 on one core; 'raycast': open3d's Embree ray caster, the renderer before it (used, with a one-line notice, "
        "where OpenGL through EGL is unavailable). Both give planar depth, instance and room ids and the shaded colour; "
        "their frames differ only at a few edge pixels and by a few colour levels on a few more (tests/sims/test_renderers_agree.py)"
    )
    adaptive_rays: bool = Field(
        True, description="cast every other pixel and refine only where neighbours hit different triangles (about 3.5x fewer rays; "
        "exact except for features under 2 px); False casts every pixel. Ray caster only"
    )
    frame_cache_mb: float = Field(
        90.0, ge=0.0, le=4096.0, description="memory for an LRU of rendered frames keyed by scene and exact pose, MB "
        "(a 640 x 480 frame takes 5.5 MB: its colour is kept unshaded, as the hits it is shaded from when read); revisited poses "
        "(blocked moves, undone turns) are served from it unchanged; 0 turns it off"
    )

    def target_categories(self) -> tuple[str, ...]:
        """Every category a target may name (``aecnav_cli.config.targets``' convention): all the object
        categories the houses hold, not only the default goal set."""
        from aecnav_plugins.sims.procedural.objects import CATEGORIES  # numpy only

        return tuple(CATEGORIES)

    @model_validator(mode="after")
    def _check(self) -> "ProceduralSettings":
        if self.min_rooms > self.max_rooms:
            raise ValueError(f"min_rooms ({self.min_rooms}) is larger than max_rooms ({self.max_rooms}); swap them")
        fields = type(self).model_fields
        if self.layout == "hm3d" and (self.min_rooms, self.max_rooms) != (fields["min_rooms"].default, fields["max_rooms"].default):
            raise ValueError("min_rooms and max_rooms do not apply to layout 'hm3d' (it draws 10 to 19 rooms); leave them at "
                             "their defaults or use layout 'flat'")
        if self.depth_min >= self.depth_max:
            raise ValueError(f"depth_min ({self.depth_min}) must be below depth_max ({self.depth_max})")
        if self.start_geodesic_min >= self.start_geodesic_max:
            raise ValueError("start_geodesic_min must be below start_geodesic_max")
        from aecnav_plugins.sims.procedural.objects import CATEGORIES  # numpy only

        unknown = [c for c in self.goal_categories if c not in CATEGORIES]
        if unknown or not self.goal_categories:
            raise ValueError(f"goal_categories {unknown or '[]'} are not categories of the procedural world; "
                             f"choose from: {', '.join(CATEGORIES)}")
        return self
