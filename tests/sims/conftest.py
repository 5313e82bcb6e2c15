import pytest

from aecnav_plugins.sims.procedural import ProceduralSettings
from aecnav_plugins.sims.procedural.world import ProceduralWorld

SMALL = dict(num_scenes=2, episodes_per_scene=4, width=160, height=120)


@pytest.fixture(scope="session")
def small_settings() -> ProceduralSettings:
    return ProceduralSettings(**SMALL)


@pytest.fixture(scope="session")
def small_world(small_settings) -> ProceduralWorld:
    return ProceduralWorld(small_settings)
