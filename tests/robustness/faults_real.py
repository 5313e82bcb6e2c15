"""The fault-injecting embedded world and oracle encoder (settings and registration: :mod:`.faults`)."""

from __future__ import annotations

from aecnav_plugins.encoders.oracle.encoder import OracleEncoder
from aecnav_plugins.sims.procedural.world import ProceduralWorld
from tests.robustness.faults import _FaultMixin, _NanMixin


class FaultyProceduralWorld(_FaultMixin, ProceduralWorld):
    """The embedded world with a fault in one episode (:class:`~tests.robustness.faults._FaultMixin`)."""


class FaultyOracleEncoder(_NanMixin, OracleEncoder):
    """The oracle encoder with NaN scores in one episode (:class:`~tests.robustness.faults._NanMixin`)."""
