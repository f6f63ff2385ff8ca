"""The authenticated envelope every networked message travels in.

Layout (little endian)::

    magic "DSE1" | kind u8 | sender_len u8 | sender utf-8 | seq u64 | stamp f64 | topic_len u8 | topic utf-8
    | payload_len u32 | payload | HMAC-SHA256 (32 bytes) over everything before it

Kinds: ``DATA`` (a codec message, :mod:`dslam.comm.codec`), ``NACK`` (payload: the sequence numbers the
sender of the NACK misses from the addressee, u64 each, preceded by the addressee's name) and
``HEARTBEAT`` (payload: the sender's latest sequence number, so a receiver sees losses at the tail).

Why HMAC with a team key and not Zenoh's TLS and access control: TLS authenticates links, not messages,
and needs a certificate authority and files on every robot; a message relayed by a third robot, or
replayed later, would pass. A per-message HMAC authenticates the sender named inside the message end to
end across any relay, costs one SHA-256 per message, and the sequence number under it makes replays
detectable. It does not encrypt: submaps are not secret here; TLS can be added on the links as well.

Checks, cheapest first and before anything is allocated: the size bound, the magic, the layout, then
the HMAC (constant-time comparison). Every failure raises a specific :class:`EnvelopeError`.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from dslam.comm.codec import MAX_MESSAGE_BYTES, DecodeError
from dslam.core.errors import ConfigError

MAGIC = b"DSE1"
TAG_BYTES = 32
MAX_ENVELOPE_BYTES = MAX_MESSAGE_BYTES + 1024
_SEQ = struct.Struct("<Qd")
_LEN = struct.Struct("<I")


class EnvKind(IntEnum):
    DATA = 1
    NACK = 2
    HEARTBEAT = 3


class EnvelopeError(DecodeError):
    """The envelope is not acceptable; the subclass says why."""


class Oversized(EnvelopeError):
    pass


class Malformed(EnvelopeError):
    pass


class BadSignature(EnvelopeError):
    pass


@dataclass(frozen=True)
class Envelope:
    kind: EnvKind
    sender: str
    seq: int
    stamp: float
    topic: str
    payload: bytes


MIN_KEY_BITS = 64


def key_bits(key: str) -> float:
    """An estimate of a key's entropy (bits): its length times the Shannon entropy of its characters'
    frequencies. Sixteen spaces have none, a random hex string of 32 characters about 120."""
    if not key:
        return 0.0
    _, counts = np.unique(list(key), return_counts=True)
    p = counts / counts.sum()
    return float(len(key) * -(p * np.log2(p)).sum())


def team_key(key, key_env: str | None) -> bytes:
    """The team key from the config (a ``SecretStr`` or a plain string), else from the environment
    variable it names; a key with less than ``MIN_KEY_BITS`` of entropy (:func:`key_bits`) is refused."""
    if key is not None and hasattr(key, "get_secret_value"):
        key = key.get_secret_value()
    value = key if key else (os.environ.get(key_env) if key_env else None)
    if not value:
        raise ConfigError("no team key: set comm.auth.key or the environment variable "
                          f"{key_env or '(none named)'}")
    if key_bits(value) < MIN_KEY_BITS:
        raise ConfigError(f"the team key is too weak (about {key_bits(value):.0f} bits; at least "
                          f"{MIN_KEY_BITS}): use e.g. 32 random hex characters (python -c 'import secrets; "
                          "print(secrets.token_hex(16))')")
    return value.encode()


def seal(env: Envelope, key: bytes) -> bytes:
    s, t = env.sender.encode(), env.topic.encode()
    if len(s) > 255 or len(t) > 255:
        raise ValueError("sender and topic names are at most 255 bytes")
    body = b"".join([MAGIC, bytes([env.kind, len(s)]), s, _SEQ.pack(env.seq, env.stamp), bytes([len(t)]), t,
                     _LEN.pack(len(env.payload)), env.payload])
    return body + hmac.new(key, body, hashlib.sha256).digest()


def open_envelope(data: bytes, key: bytes) -> Envelope:
    if len(data) > MAX_ENVELOPE_BYTES:
        raise Oversized(f"envelope of {len(data)} bytes exceeds {MAX_ENVELOPE_BYTES}")
    if len(data) < len(MAGIC) + 2 + _SEQ.size + 1 + _LEN.size + TAG_BYTES or data[:4] != MAGIC:
        raise Malformed("not a dslam envelope")
    body, tag = data[:-TAG_BYTES], data[-TAG_BYTES:]
    if not hmac.compare_digest(tag, hmac.new(key, body, hashlib.sha256).digest()):
        raise BadSignature("the HMAC does not match: not from a team member, or altered")
    try:
        kind, n = EnvKind(body[4]), body[5]
        i = 6
        sender = body[i : i + n].decode()
        i += n
        seq, stamp = _SEQ.unpack_from(body, i)
        i += _SEQ.size
        m = body[i]
        topic = body[i + 1 : i + 1 + m].decode()
        i += 1 + m
        (plen,) = _LEN.unpack_from(body, i)
        i += _LEN.size
    except (ValueError, IndexError, struct.error, UnicodeDecodeError) as e:
        raise Malformed(f"bad envelope layout ({e})") from e
    if i + plen != len(body):
        raise Malformed(f"payload length {plen} does not match the envelope")
    return Envelope(kind, sender, seq, stamp, topic, body[i:])
