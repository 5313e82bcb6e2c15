"""Registration only: the settings models and the hook. Nothing heavy is imported here."""

from pydantic import BaseModel, ConfigDict, Field, model_validator

from aecnav_cli.hookspecs import hookimpl


class ColorPriorSettings(BaseModel):
    """Settings of the color-prior encoder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    rgb: tuple[int, int, int] = Field((200, 60, 60), description="the target colour, RGB 0-255")
    tolerance: float = Field(60.0, description="pixels within this RGB distance of the colour count as matches")
    patch: int = Field(32, description="patch edge in pixels for the patch-score grid")


class OneRoomSettings(BaseModel):
    """Settings of the one-room world: a square room with one box-shaped object per category."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    objects: tuple[str, ...] = Field(("chair", "plant", "tv_monitor"), description="the objects along the walls (snake_case categories)")
    goal_categories: tuple[str, ...] = Field(("chair", "plant", "tv_monitor"), description="categories episodes ask for (a subset of objects); `aecnav run --target` sets it")
    episodes: int = Field(4, ge=1, description="episodes in the set")
    seed: int = Field(0, description="seed of the start poses: same seed, same episodes")
    size_m: float = Field(6.0, ge=3.0, description="side of the square room, metres")
    width: int = Field(80, ge=16, description="image width, pixels")
    height: int = Field(60, ge=16, description="image height, pixels")
    success_distance: float = Field(1.0, gt=0.0, description="STOP with the agent's centre this close to the goal's footprint succeeds, metres")

    @model_validator(mode="after")
    def _goals_are_objects(self) -> "OneRoomSettings":
        extra = [c for c in self.goal_categories if c not in self.objects]
        if extra or not self.goal_categories:
            raise ValueError(f"goal_categories {extra or '[]'} are not objects of the room; choose from: {', '.join(self.objects)}")
        return self

    def target_categories(self) -> tuple[str, ...]:
        """What `aecnav run --target` may name here (the convention of aecnav_cli/config/targets.py)."""
        return self.objects


class ColorBlobSettings(BaseModel):
    """Settings of the colour-blob detector."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    tolerance: float = Field(40.0, gt=0.0, description="pixels within this RGB distance of a prompt's colour belong to it")
    min_pixels: int = Field(12, ge=1, description="connected blobs with fewer pixels are not returned")


@hookimpl
def register_backends(register):
    register(
        "encoder",
        "color-prior",
        settings=ColorPriorSettings,
        factory="aecnav_example.encoder:ColorPriorEncoder",
        description="example plugin: share of pixels near a target colour (no weights)",
    )
    register(
        "sim",
        "one-room",
        settings=OneRoomSettings,
        factory="aecnav_example.room:OneRoomWorld",
        description="example plugin: one square room with flat-coloured box objects (numpy ray casting)",
    )
    register(
        "detector",
        "color-blob",
        settings=ColorBlobSettings,
        factory="aecnav_example.detector:ColorBlobDetector",
        description="example plugin: connected blobs of the prompt's colour in the one-room world (no weights)",
    )
