"""Every built-in backend that needs no weights passes the conformance checker."""

import pytest

from aecnav_cli.checker import check_backend


@pytest.mark.parametrize("kind,name", [("sim", "procedural"), ("encoder", "oracle"), ("detector", "oracle")])
def test_builtin_backend_conforms(kind, name):
    report = check_backend(kind, name, {"num_scenes": 1, "episodes_per_scene": 2} if kind == "sim" else None)
    assert report.ok, report.failed
