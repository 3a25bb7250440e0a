"""Per-instance autosave journals: unique names, locks with the pid, orphans after a crash."""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

from hairsketch.core.frame import View
from hairsketch.session.instance import JournalSlot, find_orphans, journal_dir, pid_alive, retire
from hairsketch.session.journal import recover_journal
from hairsketch.session.session import Session

ROOT = Path(__file__).resolve().parents[1]

# A second instance in its own process: it journals two view steps, says so, then waits to be killed.
INSTANCE = textwrap.dedent(
    """
    import sys
    from hairsketch.core.frame import View
    from hairsketch.session.instance import JournalSlot
    from hairsketch.session.session import Session

    slot = JournalSlot(sys.argv[1])
    slot.set_file(sys.argv[2])
    s = Session(journal=slot.journal, overwrite=True)
    for yaw in (20.0, 40.0):
        s.do("view", View(yaw).to_dict())
    print(slot.journal, flush=True)
    sys.stdin.read()
    """
)


def spawn_instance(folder, file):
    """(process, journal path) of a live instance journaling in ``folder``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    p = subprocess.Popen(
        [sys.executable, "-c", INSTANCE, str(folder), str(file)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    return p, Path(p.stdout.readline().strip())


def test_journal_dir_respects_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("HAIRSKETCH_JOURNAL_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert journal_dir() == tmp_path / "xdg" / "hairsketch"
    monkeypatch.setenv("HAIRSKETCH_JOURNAL_DIR", str(tmp_path / "j"))
    assert journal_dir() == tmp_path / "j"


def test_two_instances_at_once_keep_their_own_journals(tmp_path):
    a, b = JournalSlot(tmp_path), JournalSlot(tmp_path)
    assert a.journal != b.journal and a.lock.exists() and b.lock.exists()
    assert json.loads(a.lock.read_text())["pid"] == os.getpid()
    sa = Session(journal=a.journal, overwrite=True)
    sb = Session(journal=b.journal, overwrite=True)
    sa.do("view", View(10.0).to_dict())
    sb.do("view", View(50.0).to_dict())
    sb.do("view", View(60.0).to_dict())
    assert len(recover_journal(a.journal)["operations"]) == 1
    assert len(recover_journal(b.journal)["operations"]) == 2
    assert find_orphans(tmp_path, exclude=[a.journal]) == []  # b is alive (this process)
    sa.close()
    sb.close()
    a.release(keep_journal=False)
    b.release(keep_journal=True)  # exit on unsaved work: the journal stays, its lock goes
    assert not a.journal.exists() and not a.lock.exists()
    (orphan,) = find_orphans(tmp_path)
    assert orphan.journal == b.journal and orphan.pid is None


def test_a_killed_instance_leaves_an_orphan_and_a_live_one_does_not(tmp_path):
    mine = JournalSlot(tmp_path)
    p, journal = spawn_instance(tmp_path, tmp_path / "theirs.hairsession")
    try:
        assert pid_alive(p.pid) and journal.exists()
        assert find_orphans(tmp_path, exclude=[mine.journal]) == []  # running: not offered
        before = journal.read_bytes()
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        p.kill()
    (orphan,) = find_orphans(tmp_path, exclude=[mine.journal])
    assert orphan.journal == journal and orphan.pid == p.pid and not pid_alive(p.pid)
    assert orphan.file == (tmp_path / "theirs.hairsession").resolve()
    assert journal.read_bytes() == before  # looking never touches it
    doc = recover_journal(journal)
    assert [op["params"]["yaw"] for op in doc["operations"]] == [20.0, 40.0]
    bak = retire(orphan)
    assert bak.read_bytes() == before and not journal.exists() and not orphan.lock.exists()
    # a second backup of the same name never overwrites the first
    journal.write_bytes(b"again")
    orphan2 = find_orphans(tmp_path, exclude=[mine.journal])[0]
    bak2 = retire(orphan2)
    assert bak2 != bak and bak.read_bytes() == before and bak2.read_bytes() == b"again"


def test_set_file_records_the_session_file(tmp_path):
    slot = JournalSlot(tmp_path)
    slot.set_file(tmp_path / "a.hairsession")
    assert json.loads(slot.lock.read_text())["file"] == str((tmp_path / "a.hairsession").resolve())
    slot.set_file(None)
    assert json.loads(slot.lock.read_text())["file"] is None
    slot.release(keep_journal=False)
