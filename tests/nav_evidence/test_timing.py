"""The stage timer records, per step, only the stages that ran."""

from aecnav_cli.nav.timing import StageTimer


def test_last_step_holds_only_the_stages_that_ran_in_it():
    timer = StageTimer(("mapping", "planning"))
    with timer.stage("mapping"):
        pass
    with timer.stage("planning"):
        pass
    timer.end_step()
    with timer.stage("mapping"):
        pass
    step = timer.end_step()
    assert set(timer.last) == {"mapping"} and timer.last == step
    assert len(timer.ms["mapping"]) == 2 and len(timer.ms["planning"]) == 1
    timer.reset()
    assert timer.last == {} and timer.ms == {"mapping": [], "planning": []}
