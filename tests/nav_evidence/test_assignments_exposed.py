"""Which cluster each detection joined is exposed, aligned with the detections (for recordings)."""

from aecnav_cli.nav.evidence import Evidence
from aecnav_cli.nav.params import EvidenceConfig

from .scene import CHAIR, det, frame, pose


def test_last_assignments_follow_the_detections_and_mark_dropped_ones():
    obs, ids = frame([CHAIR], pose(0.0, 0.0))
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.2, 0.1), det(ids, 1, 0.70, 0.45)], obs, gate_open=True)
    assert ev.last_assignments == [None, ev.clusters[0].id]
    ev.update([], obs, gate_open=False)
    assert ev.last_assignments == []
