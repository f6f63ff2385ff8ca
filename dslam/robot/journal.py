"""A robot's checkpoint: an append-only journal of everything that built its state, and a small state file.

- ``journal.bin``: ``DSLJ`` and a format version, then records in the order they happened: a keyframe
  (its id, frame, time, pose, cloud, labels; numpy ``.npz`` bytes read with ``allow_pickle=False``) or a
  received message, journaled once the robot has handled it (sender, time and the codec bytes exactly as
  received, decoded again, with all its checks, on restore). Each record is
  ``kind u8 | length u32 | crc32 u32 of the bytes | crc32 u32 of the three | bytes``, flushed as written.
- ``state.npz`` / ``state.json``, rewritten atomically at each keyframe (``mark``), the journal fsynced
  first: the next frame to process, the odometry poses so far, the per-peer sequence tracking (so that
  after a restart only what was missed is asked for again) and the journal's length at the mark.

On restore only the journal up to the last mark counts: what was written after it (a keyframe made again
after the restart, messages the peers resend) is cut off, so nothing is restored stale or delivered twice.
A record that fails its checksum at the end of the file (a crash mid-write) is cut with a warning; one in
the middle is a :class:`JournalError` naming the record, and the robot does not resume from it.

Nothing read back is unpickled or evaluated. Restoring replays the journal through the robot's own code
(keyframes re-enter the back end, the loop detector and the map; messages are handled again) with
publishing switched off, so the restored robot is the robot that crashed, up to its last keyframe.
"""

from __future__ import annotations

import io
import json
import logging
import os
import struct
import zlib
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np

from dslam.core.errors import DataError
from dslam.core.gnss import GnssFix
from dslam.frontend.keyframes import Keyframe

log = logging.getLogger(__name__)
KEYFRAME, MESSAGE = b"K", b"M"
FILE_HEAD = b"DSLJ\x02"  # magic and format version (1: records without a checksum)
MAX_RECORD_BYTES = 256 << 20


class JournalError(DataError):
    """A checkpoint that cannot be resumed from (a corrupt record before its end, an unknown format)."""


@dataclass(frozen=True)
class KeyframeRecord:
    """A keyframe the robot made (journaled before it is published)."""

    keyframe: Keyframe


@dataclass(frozen=True)
class MessageRecord:
    """A message a peer sent: its sender, the robot-clock time it arrived (s) and the codec bytes."""

    sender: str
    t: float
    payload: bytes


JournalRecord = KeyframeRecord | MessageRecord
_FIELDS = struct.Struct("<cII")  # kind, length, crc32 of the bytes
_HEAD = struct.Struct("<cIII")  # the fields and a crc32 of them: a flipped length is never trusted


def _npz(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


class Journal:
    """Appends to ``folder/journal.bin``; ``truncate_to`` first cuts it to that many bytes (the length at
    the last mark, when resuming)."""

    def __init__(self, folder: str | Path, truncate_to: int | None = None):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / "journal.bin"
        self._f = open(path, "r+b" if path.exists() else "w+b")
        if truncate_to is not None:
            self._f.truncate(truncate_to)
        self._f.seek(0, os.SEEK_END)
        if self._f.tell() == 0:
            self._f.write(FILE_HEAD)
            self._f.flush()

    def _append(self, kind: bytes, data: bytes) -> None:
        fields = _FIELDS.pack(kind, len(data), zlib.crc32(data))
        self._f.write(fields + struct.pack("<I", zlib.crc32(fields)) + data)
        self._f.flush()

    def keyframe(self, kf: Keyframe) -> None:
        arrays = {"meta": np.array([kf.id, kf.frame_index], np.int64), "t": np.array([kf.t]),
                  "T": kf.T_odom_lidar, "cloud": kf.cloud}
        if kf.labels is not None:
            arrays["labels"] = kf.labels
        if kf.gnss is not None:
            arrays["gnss"] = np.array(astuple(kf.gnss))
        self._append(KEYFRAME, _npz(**arrays))

    def message(self, sender: str, payload: bytes, t: float) -> None:
        s = sender.encode()
        self._append(MESSAGE, bytes([len(s)]) + s + struct.pack("<d", t) + payload)

    def mark(self, next_frame: int, poses: list[np.ndarray], peers: dict) -> None:
        """The state after a keyframe: the journal synced to disk, then the state written to temporary
        files, synced and renamed (atomic)."""
        self._f.flush()
        os.fsync(self._f.fileno())
        length = self._f.tell()
        poses = np.array(poses).reshape(-1, 4, 4)
        _write_synced(self.folder / "state.npz", lambda f: np.savez(f, poses=poses))
        state = {"next_frame": next_frame, "peers": peers, "journal_bytes": length}
        _write_synced(self.folder / "state.json", lambda f: f.write(json.dumps(state).encode()))

    def close(self) -> None:
        self._f.close()


def _write_synced(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class NullJournal:
    def keyframe(self, kf) -> None: ...
    def message(self, sender, payload, t) -> None: ...
    def mark(self, *a) -> None: ...
    def close(self) -> None: ...


def _record(kind: bytes, body: bytes, index: int) -> JournalRecord:
    try:
        if kind == KEYFRAME:
            z = np.load(io.BytesIO(body), allow_pickle=False)
            kid, frame = (int(v) for v in z["meta"])
            gnss = GnssFix(*(float(v) for v in z["gnss"])) if "gnss" in z.files else None
            return KeyframeRecord(Keyframe(kid, frame, float(z["t"][0]), z["T"], z["cloud"],
                                           z["labels"] if "labels" in z.files else None, gnss=gnss))
        m = body[0]
        (t,) = struct.unpack_from("<d", body, 1 + m)
        return MessageRecord(body[1 : 1 + m].decode(), t, body[1 + m + 8 :])
    except Exception as e:  # noqa: BLE001 (its checksum held: a record of a build that wrote it otherwise)
        raise JournalError(f"journal record {index}: unreadable ({type(e).__name__}: {e})") from e


def read_journal(folder: str | Path, upto: int | None = None):
    """Yield :class:`KeyframeRecord` and :class:`MessageRecord` in order, from the first ``upto`` bytes
    (all without it). A bad record that reaches the end (a torn write) ends the journal, with a warning;
    one followed by more records is a :class:`JournalError` naming it."""
    data = (Path(folder) / "journal.bin").read_bytes()
    if upto is not None:
        if upto > len(data):
            raise JournalError(f"journal of {len(data)} bytes is shorter than its last mark ({upto} bytes)")
        data = data[:upto]
    if not data.startswith(FILE_HEAD):
        raise JournalError(f"{folder}/journal.bin is not a journal of this version (start without --resume)")
    i, index = len(FILE_HEAD), 0
    while i < len(data):
        if i + _HEAD.size > len(data):
            log.warning("journal: record %d at byte %d is torn in its header; the journal ends before it",
                        index, i)
            return
        kind, n, crc, head_crc = _HEAD.unpack_from(data, i)
        if zlib.crc32(data[i : i + _FIELDS.size]) != head_crc:  # not torn (a torn header is short): corrupt
            raise JournalError(f"journal record {index} at byte {i} has a corrupt header")
        body = data[i + _HEAD.size : i + _HEAD.size + n]
        bad = ("an unknown kind" if kind not in (KEYFRAME, MESSAGE) else
               f"a length of {n} bytes" if n > MAX_RECORD_BYTES else
               f"{len(body)} of its {n} bytes" if len(body) < n else
               "a checksum that does not match" if zlib.crc32(body) != crc else None)
        if bad is not None:
            # it reaches the end: a torn or corrupted tail (up to a mark everything was synced: corruption)
            if i + _HEAD.size + n >= len(data) and upto is None:
                log.warning("journal: record %d at byte %d has %s; the journal ends before it", index, i,
                            bad)
                return
            raise JournalError(f"journal record {index} at byte {i} has {bad}, and records follow it")
        yield _record(kind, body, index)
        i += _HEAD.size + n
        index += 1


def read_state(folder: str | Path) -> tuple[int, np.ndarray, dict, int | None] | None:
    """(next frame, odometry poses, peers' sequence state, journal length at the mark), or None."""
    folder = Path(folder)
    if not (folder / "state.json").exists():
        return None
    try:
        meta = json.loads((folder / "state.json").read_text())
        poses = np.load(folder / "state.npz", allow_pickle=False)["poses"]
        return int(meta["next_frame"]), poses, meta["peers"], meta.get("journal_bytes")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise JournalError(f"{folder}: the checkpoint state is unreadable ({type(e).__name__}: {e})") from e
