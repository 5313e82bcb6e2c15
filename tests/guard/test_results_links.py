"""Symbolic links planted in a results folder are never followed: a run, a resume and a report
refuse the folder in one line before writing anything, and no link target changes or leaks."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from aecnav_cli.bench import results as R
from aecnav_cli.bench.benchmark import run_benchmark
from aecnav_cli.bench.lock import FolderLock
from aecnav_cli.bench.report import write_report
from aecnav_cli.errors import AecnavError
from aecnav_cli.files.userfiles import LinkRefused

from tests.robustness import faults

KW = {"registry": faults.faulty_registry(), "runner_factory": faults.make_runner}
NAMES = [*R.RESULT_FILES, "recordings", "recordings/ep000.mp4", "recordings/ep000"]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """A results folder of two finished episodes, recorded once for the module (copied per test)."""
    out = tmp_path_factory.mktemp("runs") / "run"
    run_benchmark(faults.faulty_config(episodes=2), out, resume=False, **KW)
    return out


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _plant(folder: Path, name: str, target: Path) -> Path:
    """Replace (or add) ``folder/name`` by a link to ``target``; returns the link's path."""
    link = folder / name
    link.parent.mkdir(parents=True, exist_ok=True)
    if link.is_dir() and not link.is_symlink():
        import shutil

        shutil.rmtree(link)
    elif os.path.lexists(link):
        link.unlink()
    link.symlink_to(target)
    return link


def _secret(tmp_path: Path, name: str) -> tuple[Path, bytes]:
    """A file (or, for a folder name, a folder with a file) the user owns, outside the results."""
    content = f"SECRET-{name}-do-not-touch\n".encode()
    if name in ("recordings", "recordings/ep000"):
        target = tmp_path / "mine"
        target.mkdir()
        (target / "notes.txt").write_bytes(content)
        return target, content
    target = tmp_path / "mine.txt"
    target.write_bytes(content)
    return target, content


def _unchanged(target: Path, content: bytes) -> None:
    if target.is_dir():
        assert sorted(p.name for p in target.iterdir()) == ["notes.txt"]
        assert (target / "notes.txt").read_bytes() == content
    else:
        assert target.read_bytes() == content
    assert oct(target.stat().st_mode)[-3:] in ("644", "755", "664", "775")  # not chmod-ed by us


def _refused(call, link: Path) -> str:
    with pytest.raises(AecnavError) as info:
        call()
    msg = str(info.value)
    assert "\n" not in msg and "symbolic link" in msg and str(link) in msg, msg
    return msg


@pytest.mark.parametrize("name", NAMES)
def test_a_link_anywhere_in_a_finished_run_is_refused_by_resume_run_and_report(tmp_path, finished_run, name):
    folder = _copy(finished_run, tmp_path / "run")
    target, content = _secret(tmp_path, name)
    link = _plant(folder, name, target)
    before = {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if not p.is_symlink()}
    _refused(lambda: run_benchmark(None, folder, resume=True, **KW), link)
    _refused(lambda: run_benchmark(faults.faulty_config(episodes=3), folder, resume=True, **KW), link)
    _refused(lambda: run_benchmark(faults.faulty_config(episodes=2), folder, resume=False, **KW), link)
    _refused(lambda: write_report(folder), link)
    _unchanged(target, content)
    assert link.is_symlink()  # not deleted or replaced either
    after = {p.name: p.stat().st_mtime_ns for p in folder.iterdir() if not p.is_symlink()}
    assert after == before  # nothing in the folder was written
    report = folder / "report.html"
    assert not os.path.lexists(report) or report.is_symlink() or "SECRET" not in report.read_text()


@pytest.mark.parametrize("name", [R.CONFIG_FILE, R.VERSIONS_FILE, R.EPISODES_FILE, "recordings/ep000.mp4"])
def test_a_report_of_a_clean_folder_carries_no_secret_and_the_links_variant_does_not_either(tmp_path, finished_run, name):
    folder = _copy(finished_run, tmp_path / "run")
    write_report(folder)
    assert "SECRET" not in (folder / "report.html").read_text()
    target, content = _secret(tmp_path, name)
    _plant(folder, name, target)
    before = (folder / "report.html").read_bytes()
    with pytest.raises(LinkRefused):
        write_report(folder)
    assert (folder / "report.html").read_bytes() == before  # the old report stays, untouched
    _unchanged(target, content)


def test_a_fresh_run_into_a_folder_holding_only_a_link_is_refused_before_anything_is_written(tmp_path):
    folder = tmp_path / "new"
    folder.mkdir()
    target, content = _secret(tmp_path, "lock")
    link = _plant(folder, ".aecnav.lock", target)
    _refused(lambda: run_benchmark(faults.faulty_config(episodes=2), folder, resume=False, **KW), link)
    assert sorted(p.name for p in folder.iterdir()) == [".aecnav.lock"]
    _unchanged(target, content)


def test_the_writers_and_readers_refuse_a_link_planted_after_the_folder_was_checked(tmp_path, finished_run):
    """O_NOFOLLOW: the check-then-open window cannot be used to redirect a write or a read."""
    folder = _copy(finished_run, tmp_path / "run")
    target, content = _secret(tmp_path, "late")
    for name, call in [
        (R.EPISODES_FILE, lambda: R.append_jsonl(folder / R.EPISODES_FILE, {"episode_id": "x"})),
        (R.EPISODES_FILE, lambda: R.read_episodes(folder / R.EPISODES_FILE)),
        (R.EPISODES_FILE, lambda: R.repair_jsonl(folder / R.EPISODES_FILE)),
        (R.VERSIONS_FILE, lambda: R.read_versions(folder)),
        (R.CONFIG_FILE, lambda: R.read_config_data(folder)),
        (".aecnav.lock", lambda: FolderLock(folder).acquire()),
    ]:
        link = _plant(folder, name, target)
        _refused(call, link)
        _unchanged(target, content)
    (folder / R.SUMMARY_FILE).unlink()
    _plant(folder, R.SUMMARY_FILE, target)
    R.atomic_write_text(folder / R.SUMMARY_FILE, "{}")  # an atomic write replaces the link itself...
    _unchanged(target, content)  # ...and never writes through it
    assert not (folder / R.SUMMARY_FILE).is_symlink()


def test_a_variant_folder_that_is_a_link_is_refused_by_the_ablation_report(tmp_path, finished_run):
    import json

    abl = tmp_path / "abl"
    abl.mkdir()
    elsewhere = _copy(finished_run, tmp_path / "elsewhere")
    (abl / "v0").symlink_to(elsewhere, target_is_directory=True)
    (abl / "ablation.json").write_text(json.dumps({"rows": [{"folder": "v0", "variant": "base"}]}))
    with pytest.raises(LinkRefused, match="v0"):
        write_report(abl)
    (abl / "ablation.json").write_text(json.dumps({"rows": [{"folder": "../elsewhere", "variant": "base"}]}))
    with pytest.raises(AecnavError, match="not inside"):
        write_report(abl)
    assert not (abl / "report.html").exists()
