"""riga.atomic: outputs staged and committed together, rolled back whole, never left half there."""

from __future__ import annotations

import os
import stat

import pytest

from riga import atomic
from riga.errors import InputError


def _names(d) -> set[str]:
    return {p.name for p in d.iterdir()}


def test_a_transaction_commits_every_output_at_its_end(tmp_path):
    with atomic.transaction() as tx:
        atomic.atomic_write_text(tmp_path / "a.txt", "A")
        with atomic.atomic_path(tmp_path / "page.html", keep_name=True) as tmp:
            assert tmp.name == "page.html" and tmp.parent != tmp_path  # a writer may read the name
            tmp.write_text("<html>")
        assert not (tmp_path / "a.txt").exists() and not (tmp_path / "page.html").exists()  # staged only
        tx.commit()
    assert (tmp_path / "a.txt").read_text() == "A" and (tmp_path / "page.html").read_text() == "<html>"
    assert _names(tmp_path) == {"a.txt", "page.html"}  # no temporary file or folder left


def test_a_failed_run_leaves_nothing_of_its_own(tmp_path):
    (tmp_path / "old.txt").write_text("old")
    with pytest.raises(RuntimeError), atomic.transaction():
        out = atomic.make_dirs(tmp_path / "new" / "deeper")
        atomic.atomic_write_text(out / "x.txt", "x")
        atomic.atomic_write_text(tmp_path / "old.txt", "new")
        raise RuntimeError("the run fails after its outputs were staged")
    assert _names(tmp_path) == {"old.txt"} and (tmp_path / "old.txt").read_text() == "old"


def test_discard_all_removes_every_temporary(tmp_path):
    """What the signal handler does before os._exit: temporaries of writes in progress go too."""
    with atomic.transaction():
        atomic.make_dirs(tmp_path / "made")
        atomic.atomic_write_text(tmp_path / "made" / "staged.txt", "s")
        with atomic.atomic_path(tmp_path / "busy.bin") as tmp:
            tmp.write_bytes(b"half")
            (tmp.parent / f".{tmp.name}.1234.tmp").write_bytes(b"a writer's own temporary")
            atomic.discard_all()
            assert _names(tmp_path) == set()
            tmp.write_bytes(b"")  # (the block must still end: the process would have exited here)


def test_links_are_followed_and_special_files_written_into_or_refused(tmp_path):
    (tmp_path / "link.txt").symlink_to("real.txt")
    atomic.atomic_write_text(tmp_path / "link.txt", "through the link")
    assert (tmp_path / "link.txt").is_symlink() and (tmp_path / "real.txt").read_text() == "through the link"
    from test_hostile_commands import null_device

    dev = null_device(tmp_path)
    atomic.atomic_write_text(dev, "gone")
    assert stat.S_ISCHR(os.stat(dev).st_mode)
    os.mkfifo(tmp_path / "f")
    with pytest.raises(InputError, match="no process reads"):
        atomic.atomic_write_text(tmp_path / "f", "nobody listens")
    (tmp_path / "loop").symlink_to("loop")
    with pytest.raises(InputError, match="symbolic link loop"):
        atomic.check_target(tmp_path / "loop")
    with pytest.raises(InputError, match="is a directory"):
        atomic.check_target(tmp_path)
    assert {p.name for p in tmp_path.iterdir()} - {"null"} == {"link.txt", "real.txt", "f", "loop"}


def test_a_signal_during_the_commit_waits_for_its_end(tmp_path):
    seen = []
    atomic.AFTER_COMMIT.append(lambda: seen.append(atomic.committing()))
    try:
        with atomic.transaction() as tx:
            atomic.atomic_write_text(tmp_path / "a", "a")
            tx.commit()
    finally:
        atomic.AFTER_COMMIT.pop()
    assert seen == [False] and not atomic.committing()
