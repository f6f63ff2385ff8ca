"""Versioned binary wire format of dslam's messages.

Layout (little endian)::

    magic "DSLM" | version u8 | kind u8 | flags u8 | reserved u8 | body_len u32
    body: robot_len u8, robot utf-8 | keyframe_id u32 | stamp f64 | pose 3x4 f64 | covariance 21 f32
          (upper triangle) | [gnss: lat f64, lon f64, alt f64, sigma_h f32, sigma_v f32]
          | [frame: reference_len u8, reference utf-8, hops u8, T_reference_odom 3x4 f64] | kind payload
    crc32 u32 over everything before it

Version 2 added the optional shared frame (flag 0x02); a message without one is written as version 1, so
robots of either version read it.

Kind payloads: 2.5D ``nx u16, ny u16, cell f32, zstd(heights u16 cm, 0xFFFF unknown | free bitmask)``;
2D ``nx u16, ny u16, cell f32, zstd(occupancy i8)``; 3D ``n u32, zstd(xyz i16 cm)``. Heights are
quantised to centimetres (0 to ``MAX_CELL_HEIGHT_M``, clipped there), 3D points to centimetres within
+-327 m of the keyframe.

Decoding never trusts the input: sizes are checked before anything is allocated, decompression is
bounded to the exact expected size, and every problem raises a specific :class:`DecodeError`. Beyond the
format, a message must be physically plausible, since what it holds is expanded downstream (a cell height
into a column of map points, a pose into a raster's extent): heights within ``MAX_CELL_HEIGHT_M``, a rigid
pose within ``MAX_POSE_OFFSET_M`` of the robot's first scan, a symmetric positive semi-definite
covariance, GNSS sigmas of at least a millimetre (:func:`dslam.core.gnss.plausible`).
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import zstandard

from dslam.comm.messages import Cloud3D, Header, Message, MsgKind, SharedFrame, Submap2D, Submap25D
from dslam.core.errors import DslamError
from dslam.core.geometry import is_rigid
from dslam.core.gnss import GnssFix, plausible

MAGIC = b"DSLM"
VERSION = 2
READABLE_VERSIONS = (1, 2)
FLAG_GNSS = 0x01
FLAG_FRAME = 0x02  # version 2 on
MAX_FRAME_OFFSET_M = 1e7
MAX_HOPS = 64  # links from the reference robot a shared frame may have come over
MAX_MESSAGE_BYTES = 4 << 20
MAX_GRID_SIDE = 1024
MAX_CELL_HEIGHT_M = 100.0  # above the local ground: taller than any street's buildings (a column per 0.25 m)
MAX_POSE_OFFSET_M = 1e5  # a keyframe this far from its robot's first scan is no mission of ours
MAX_POINTS = 400_000
UNKNOWN_CM = 0xFFFF
_FIXED = struct.Struct("<4sBBBBI")
_CRC = struct.Struct("<I")
_COMPRESSOR = zstandard.ZstdCompressor(level=9)


class DecodeError(DslamError):
    """A message could not be decoded; the subclass says why."""


class TruncatedMessage(DecodeError):
    pass


class ChecksumMismatch(DecodeError):
    pass


class UnsupportedVersion(DecodeError):
    pass


class LimitExceeded(DecodeError):
    """Oversized message, absurd dimensions, or a payload that decompresses beyond what it declares."""


class MalformedMessage(DecodeError):
    pass


# -- encoding ------------------------------------------------------------------------------------------
def _name_bytes(name: str) -> bytes:
    b = name.encode("utf-8")
    if not 0 < len(b) < 256:
        raise ValueError("robot name must be 1 to 255 bytes")
    return struct.pack("<B", len(b)) + b


def _header_bytes(h: Header) -> bytes:
    cov = np.asarray(h.covariance, np.float32)[np.triu_indices(6)]
    out = _name_bytes(h.robot) + struct.pack("<Id", h.keyframe_id, h.stamp)
    out += np.asarray(h.T_odom_lidar, "<f8")[:3, :4].tobytes() + cov.astype("<f4").tobytes()
    if h.gnss is not None:
        g = h.gnss
        out += struct.pack("<dddff", g.lat_deg, g.lon_deg, g.alt_m, g.sigma_h_m, g.sigma_v_m)
    if h.frame is not None:
        f = h.frame
        if not 0 <= f.hops < 256:
            raise ValueError(f"hops {f.hops} out of 0-255")
        out += _name_bytes(f.reference) + struct.pack("<B", f.hops)
        out += np.asarray(f.T_reference_odom, "<f8")[:3, :4].tobytes()
    return out


def _payload(msg: Message) -> bytes:
    if isinstance(msg, Submap25D):
        ny, nx = msg.heights.shape
        cm = np.where(np.isnan(msg.heights), UNKNOWN_CM,
                      np.clip(np.round(np.nan_to_num(msg.heights) * 100), 0, MAX_CELL_HEIGHT_M * 100))
        raw = cm.astype("<u2").tobytes() + np.packbits(msg.free.astype(bool).ravel()).tobytes()
        return struct.pack("<HHf", nx, ny, msg.cell_m) + _COMPRESSOR.compress(raw)
    if isinstance(msg, Submap2D):
        ny, nx = msg.occupancy.shape
        raw = msg.occupancy.astype("i1").tobytes()
        return struct.pack("<HHf", nx, ny, msg.cell_m) + _COMPRESSOR.compress(raw)
    if isinstance(msg, Cloud3D):
        q = np.clip(np.round(np.asarray(msg.points) * 100), -32768, 32767).astype("<i2")
        return struct.pack("<I", len(q)) + _COMPRESSOR.compress(q.tobytes())
    raise TypeError(f"not a dslam message: {type(msg).__name__}")


def encode(msg: Message) -> bytes:
    h = msg.header
    flags = (FLAG_GNSS if h.gnss is not None else 0) | (FLAG_FRAME if h.frame is not None else 0)
    body = _header_bytes(msg.header) + _payload(msg)
    version = VERSION if h.frame is not None else 1  # without a frame, robots of version 1 read it too
    head = _FIXED.pack(MAGIC, version, int(msg.kind), flags, 0, len(body))
    data = head + body
    if len(data) + _CRC.size > MAX_MESSAGE_BYTES:
        raise ValueError(f"message of {len(data)} bytes exceeds the {MAX_MESSAGE_BYTES}-byte limit")
    return data + _CRC.pack(zlib.crc32(data))


# -- decoding ------------------------------------------------------------------------------------------
class _Reader:
    def __init__(self, data: bytes, offset: int):
        self.data, self.pos = data, offset

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise TruncatedMessage(f"needs {n} more bytes at offset {self.pos}, message has {len(self.data)}")
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt: str) -> tuple:
        s = struct.Struct(fmt)
        return s.unpack(self.take(s.size))

    def rest(self) -> bytes:
        return self.take(len(self.data) - self.pos)


def _decompress(blob: bytes, expected: int) -> bytes:
    """Decompress at most ``expected`` bytes; more (a bomb) or less (corrupt) is an error."""
    try:
        reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(blob))
        chunks, total = [], 0
        while total <= expected:  # never hold more than expected + one chunk
            chunk = reader.read(min(1 << 16, expected + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        out = b"".join(chunks)
    except zstandard.ZstdError as e:
        raise MalformedMessage(f"payload does not decompress: {e}") from None
    if len(out) > expected:
        raise LimitExceeded(f"payload decompresses beyond its declared {expected} bytes")
    if len(out) < expected:
        raise MalformedMessage(f"payload decompresses to {len(out)} bytes, expected {expected}")
    return out


def _grid_dims(r: _Reader) -> tuple[int, int, float]:
    nx, ny, cell = r.unpack("<HHf")
    if not (0 < nx <= MAX_GRID_SIDE and 0 < ny <= MAX_GRID_SIDE):
        raise LimitExceeded(f"grid of {nx} x {ny} cells exceeds {MAX_GRID_SIDE} x {MAX_GRID_SIDE}")
    if not (np.isfinite(cell) and 0.01 <= cell <= 100.0):
        raise MalformedMessage(f"cell size {cell} m is not plausible")
    return nx, ny, float(cell)


def _read_name(r: _Reader, what: str) -> str:
    (n,) = r.unpack("<B")
    try:
        name = r.take(n).decode("utf-8")
    except UnicodeDecodeError:
        raise MalformedMessage(f"{what} name is not UTF-8") from None
    if not name:
        raise MalformedMessage(f"empty {what} name")
    return name


def _pose(rows: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :4] = rows
    return T


def _read_frame(r: _Reader) -> SharedFrame:
    reference = _read_name(r, "reference robot")
    (hops,) = r.unpack("<B")
    if hops > MAX_HOPS:
        raise MalformedMessage(f"shared frame over {hops} links exceeds {MAX_HOPS}")
    T = _pose(np.frombuffer(r.take(96), "<f8").reshape(3, 4))
    if not np.all(np.isfinite(T)) or np.abs(T[:3, 3]).max() > MAX_FRAME_OFFSET_M:
        raise MalformedMessage("shared frame is not finite or lies absurdly far")
    if not is_rigid(T, tol=1e-6):
        raise MalformedMessage("shared frame's rotation is not a rotation")
    return SharedFrame(reference, T, int(hops))


def _read_header(r: _Reader, flags: int) -> Header:
    robot = _read_name(r, "robot")
    kf, stamp = r.unpack("<Id")
    pose = np.frombuffer(r.take(96), "<f8").reshape(3, 4)
    cov_u = np.frombuffer(r.take(84), "<f4").astype(float)
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(cov_u)) and np.isfinite(stamp)):
        raise MalformedMessage("pose, covariance or stamp is not finite")
    T = _pose(pose)
    if not is_rigid(T, tol=1e-6):
        raise MalformedMessage("pose's rotation is not a rotation")
    if np.abs(T[:3, 3]).max() > MAX_POSE_OFFSET_M:
        raise LimitExceeded(f"pose {np.abs(T[:3, 3]).max():.3g} m from the robot's first scan exceeds "
                            f"{MAX_POSE_OFFSET_M:.0f} m")
    cov = np.zeros((6, 6))
    cov[np.triu_indices(6)] = cov_u
    cov = cov + np.triu(cov, 1).T
    if np.linalg.eigvalsh(cov).min() < -1e-6 * max(1.0, np.abs(cov).max()):
        raise MalformedMessage("covariance is not positive semi-definite")
    gnss = GnssFix(*r.unpack("<dddff")) if flags & FLAG_GNSS else None
    if gnss is not None and (why := plausible(gnss)) is not None:
        raise MalformedMessage(why)
    frame = _read_frame(r) if flags & FLAG_FRAME else None
    return Header(robot, int(kf), float(stamp), T, cov, gnss, frame)


def decode(data: bytes) -> Message:
    """Decode one message; raises a :class:`DecodeError` subclass on any problem."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise MalformedMessage(f"expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) > MAX_MESSAGE_BYTES:
        raise LimitExceeded(f"message of {len(data)} bytes exceeds the {MAX_MESSAGE_BYTES}-byte limit")
    if len(data) < _FIXED.size + _CRC.size:
        raise TruncatedMessage(f"message of {len(data)} bytes is shorter than the fixed header")
    magic, version, kind, flags, _, body_len = _FIXED.unpack_from(data)
    if magic != MAGIC:
        raise MalformedMessage("not a dslam message (bad magic)")
    if version not in READABLE_VERSIONS:
        raise UnsupportedVersion(f"wire format version {version}, this build reads versions "
                                 f"{', '.join(map(str, READABLE_VERSIONS))}")
    if version < 2 and flags & FLAG_FRAME:
        raise MalformedMessage("a version 1 message cannot carry a shared frame")
    if _FIXED.size + body_len + _CRC.size != len(data):
        raise TruncatedMessage(f"header declares {body_len} body bytes, "
                               f"message carries {len(data) - _FIXED.size - _CRC.size}")
    (crc,) = _CRC.unpack_from(data, len(data) - _CRC.size)
    if zlib.crc32(data[: -_CRC.size]) != crc:
        raise ChecksumMismatch("checksum does not match: the message was corrupted")
    r = _Reader(data[: -_CRC.size], _FIXED.size)
    header = _read_header(r, flags)
    if kind == MsgKind.SUBMAP_25D:
        nx, ny, cell = _grid_dims(r)
        raw = _decompress(r.rest(), nx * ny * 2 + (nx * ny + 7) // 8)
        cm = np.frombuffer(raw[: nx * ny * 2], "<u2").reshape(ny, nx)
        known = cm[cm != UNKNOWN_CM]
        if known.size and known.max() > MAX_CELL_HEIGHT_M * 100:
            raise LimitExceeded(f"cell height {known.max() / 100:.2f} m exceeds {MAX_CELL_HEIGHT_M:.0f} m")
        heights = np.where(cm == UNKNOWN_CM, np.nan, cm / 100.0).astype(np.float32)
        bits = np.unpackbits(np.frombuffer(raw[nx * ny * 2 :], np.uint8))
        free = bits[: nx * ny].reshape(ny, nx).astype(bool)
        return Submap25D(header, cell, heights, free)
    if kind == MsgKind.SUBMAP_2D:
        nx, ny, cell = _grid_dims(r)
        occ = np.frombuffer(_decompress(r.rest(), nx * ny), "i1").reshape(ny, nx).copy()
        return Submap2D(header, cell, occ)
    if kind == MsgKind.CLOUD_3D:
        (n,) = r.unpack("<I")
        if n > MAX_POINTS:
            raise LimitExceeded(f"cloud of {n} points exceeds {MAX_POINTS}")
        q = np.frombuffer(_decompress(r.rest(), n * 6), "<i2").reshape(n, 3)
        return Cloud3D(header, q / 100.0)
    raise MalformedMessage(f"unknown message kind {kind}")
