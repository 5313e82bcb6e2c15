"""Registration only: the settings model and the hook. Nothing heavy is imported here."""

from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl


class ColorPriorSettings(BaseModel):
    """Settings of the color-prior encoder."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    rgb: tuple[int, int, int] = Field((200, 60, 60), description="the target colour, RGB 0-255")
    tolerance: float = Field(60.0, description="pixels within this RGB distance of the colour count as matches")
    patch: int = Field(32, description="patch edge in pixels for the patch-score grid")


@hookimpl
def register_backends(register):
    register(
        "encoder",
        "color-prior",
        settings=ColorPriorSettings,
        factory="aecnav_example.encoder:ColorPriorEncoder",
        description="example plugin: share of pixels near a target colour (no weights)",
    )
