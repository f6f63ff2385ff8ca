import numpy as np

from dslam.robot.journal import KeyframeRecord, MessageRecord


def test_the_journal_keeps_a_keyframe_fix(tmp_path):
    from dslam.core.gnss import GnssFix
    from dslam.frontend.keyframes import Keyframe
    from dslam.robot.journal import Journal, read_journal

    j = Journal(tmp_path)
    fix = GnssFix(49.01, 8.41, 115.0, 0.03, 0.06)
    j.keyframe(Keyframe(0, 3, 0.3, np.eye(4), np.zeros((5, 3)), gnss=fix))
    j.keyframe(Keyframe(1, 9, 0.9, np.eye(4), np.zeros((5, 3))))
    j.close()
    a, b = (r.keyframe for r in read_journal(tmp_path))
    assert a.gnss == fix and b.gnss is None


def test_the_journal_replays_keyframes_and_messages_in_order(tmp_path):
    from dslam.frontend.keyframes import Keyframe
    from dslam.robot.journal import Journal, read_journal

    j = Journal(tmp_path)
    j.keyframe(Keyframe(0, 3, 0.3, np.eye(4), np.ones((4, 3))))
    j.message("r1", b"payload", 1.5)
    j.close()
    records = list(read_journal(tmp_path))
    assert [type(r) for r in records] == [KeyframeRecord, MessageRecord]
    assert records[0].keyframe.frame_index == 3 and records[1] == MessageRecord("r1", 1.5, b"payload")


# -- integrity (issue 18) -------------------------------------------------------------------------------
def _journal(tmp_path, n=4):
    from dslam.frontend.keyframes import Keyframe
    from dslam.robot.journal import Journal

    j = Journal(tmp_path)
    for k in range(n):
        j.keyframe(Keyframe(k, 3 * k, 0.3 * k, np.eye(4), np.full((6, 3), float(k))))
        j.message("r1", bytes([k]) * 20, 0.3 * k + 0.1)
    j.close()
    return (tmp_path / "journal.bin").read_bytes()


def _same(a, b) -> bool:
    if isinstance(a, KeyframeRecord) and isinstance(b, KeyframeRecord):
        return a.keyframe.id == b.keyframe.id and np.array_equal(a.keyframe.cloud, b.keyframe.cloud)
    return a == b


def test_every_single_bit_flip_is_either_a_cut_tail_or_a_named_error(tmp_path):
    """Before: 372 of 400 flips raised BadZipFile, ValueError or KeyError, some silently dropped records."""
    from dslam.robot.journal import JournalError, read_journal

    good = _journal(tmp_path)
    full = list(read_journal(tmp_path))
    rng = np.random.default_rng(0)
    outcomes = {"error": 0, "cut": 0}
    for bit in rng.choice(len(good) * 8, 400, replace=False):
        bad = bytearray(good)
        bad[bit // 8] ^= 1 << (bit % 8)
        (tmp_path / "journal.bin").write_bytes(bytes(bad))
        try:
            got = list(read_journal(tmp_path))
        except JournalError:
            outcomes["error"] += 1
            continue
        # what it yields is the journal up to the damaged record, and only the last record may be cut
        assert len(got) >= len(full) - 1 and all(_same(a, b) for a, b in zip(got, full)), bit
        outcomes["cut"] += 1
    assert outcomes["error"] > 300 and outcomes["cut"] > 0  # a flip in the last record cuts it


def test_a_torn_tail_is_cut_and_what_came_after_the_last_mark_is_not_replayed(tmp_path, caplog):
    from dslam.frontend.keyframes import Keyframe
    from dslam.robot.journal import Journal, read_journal, read_state

    good = _journal(tmp_path)
    (tmp_path / "journal.bin").write_bytes(good[:-7])  # a crash mid-write
    records = list(read_journal(tmp_path))
    assert len(records) == 7 and "the journal ends before it" in caplog.text
    (tmp_path / "journal.bin").write_bytes(good)
    j = Journal(tmp_path)
    j.mark(12, [np.eye(4)] * 12, {})
    j.keyframe(Keyframe(4, 12, 1.2, np.eye(4), np.zeros((3, 3))))  # made, then the robot died before its mark
    j.message("r1", b"late", 1.25)
    j.close()
    *_, upto = read_state(tmp_path)
    assert len(list(read_journal(tmp_path, upto=upto))) == 8  # the stale keyframe and message are not read
    Journal(tmp_path, truncate_to=upto).close()  # resuming cuts them off, so a second resume cannot see them
    assert len(list(read_journal(tmp_path))) == 8


def test_review_findings_a_corrupt_marked_record_is_an_error_and_a_stateless_resume_starts_afresh(tmp_path):
    import pytest

    from dslam.robot.journal import Journal, JournalError, read_journal

    good = _journal(tmp_path)
    bad = bytearray(good)
    bad[-3] ^= 1  # inside the last record: within a mark, that is disk corruption, not a torn write
    (tmp_path / "journal.bin").write_bytes(bytes(bad))
    with pytest.raises(JournalError, match="checksum"):
        list(read_journal(tmp_path, upto=len(bad)))
    # a crash before the first mark: no state; resuming starts the journal afresh (truncate_to=0)
    (tmp_path / "journal.bin").write_bytes(good[:-7])
    Journal(tmp_path, truncate_to=0).close()
    assert list(read_journal(tmp_path)) == []
