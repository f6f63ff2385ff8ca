"""The encrypted, authenticated envelope every networked message travels in.

Layout (little endian)::

    magic "DSE2" | kind u8 | sender_len u8 | sender utf-8 | seq u64 | stamp f64 | topic_len u8 | topic utf-8
    | nonce (12 bytes) | ChaCha20-Poly1305(payload) with its 16-byte tag

Everything before the nonce is the associated data: authenticated, not encrypted (the receiver routes and
replay-checks by it); the payload (a submap, with its poses and GNSS fixes) is encrypted. The key is
derived with HKDF-SHA256 from the team key and the team name (``comm.zenoh.team``), so teams that share a
key by mistake still cannot read or inject into each other, and the team key itself never keys a cipher.
Nonces are random (96 bits). Version 1 (HMAC, payload in plain text) is refused with its reason.

Kinds: ``DATA`` (a codec message, :mod:`dslam.comm.codec`), ``NACK`` (payload: the sequence numbers the
sender of the NACK misses from the addressee, u64 each, preceded by the addressee's name) and
``HEARTBEAT`` (payload: the sender's first and latest sequence numbers).

Why a team key and not Zenoh's TLS: TLS protects links, not messages, and needs a certificate authority
and files on every robot; a message relayed by a third robot, or replayed later, would pass. A per-message
AEAD authenticates the sender named inside the message end to end across any relay, and the sequence
numbers under it make replays detectable (:mod:`dslam.comm.reliable`). What it does not do:
docs/security.md.

Checks, cheapest first and before anything is allocated: the size bound, the magic, the layout, then the
tag. Every failure raises a specific :class:`EnvelopeError`.
"""

from __future__ import annotations

import functools
import os
import struct
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from cryptography.exceptions import InvalidTag
from cryptography.hazmat.primitives import hashes
from cryptography.hazmat.primitives.ciphers.aead import ChaCha20Poly1305
from cryptography.hazmat.primitives.kdf.hkdf import HKDF

from dslam.comm.codec import MAX_MESSAGE_BYTES, DecodeError
from dslam.core.errors import ConfigError

MAGIC = b"DSE2"
OLD_MAGIC = b"DSE1"
NONCE_BYTES, TAG_BYTES = 12, 16
MAX_ENVELOPE_BYTES = MAX_MESSAGE_BYTES + 1024
_SEQ = struct.Struct("<Qd")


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


class TeamCipher:
    """The team's AEAD: ChaCha20-Poly1305 under a key derived with HKDF-SHA256 from the team key and the
    team name."""

    def __init__(self, team_key: bytes, team: str = "dslam"):
        derived = HKDF(algorithm=hashes.SHA256(), length=32, salt=b"dslam envelope v2",
                       info=b"team " + team.encode()).derive(bytes(team_key))
        self.aead, self.team = ChaCha20Poly1305(derived), team


@functools.lru_cache(maxsize=8)
def _default_cipher(team_key: bytes) -> TeamCipher:
    return TeamCipher(team_key)


def _cipher(key) -> TeamCipher:
    """A :class:`TeamCipher`, or raw team-key bytes (then for the default team name)."""
    return key if isinstance(key, TeamCipher) else _default_cipher(bytes(key))


def seal(env: Envelope, key) -> bytes:
    s, t = env.sender.encode(), env.topic.encode()
    if len(s) > 255 or len(t) > 255:
        raise ValueError("sender and topic names are at most 255 bytes")
    head = b"".join([MAGIC, bytes([env.kind, len(s)]), s, _SEQ.pack(env.seq, env.stamp), bytes([len(t)]), t])
    nonce = os.urandom(NONCE_BYTES)
    return head + nonce + _cipher(key).aead.encrypt(nonce, env.payload, head)


def open_envelope(data: bytes, key) -> Envelope:
    if len(data) > MAX_ENVELOPE_BYTES:
        raise Oversized(f"envelope of {len(data)} bytes exceeds {MAX_ENVELOPE_BYTES}")
    if data[:4] == OLD_MAGIC:
        raise Malformed("envelope version 1 (payload in plain text) is no longer accepted: every robot of "
                        "the team must run a dslam with envelope version 2")
    if len(data) < len(MAGIC) + 2 + _SEQ.size + 1 + NONCE_BYTES + TAG_BYTES or data[:4] != MAGIC:
        raise Malformed("not a dslam envelope")
    try:
        kind, n = EnvKind(data[4]), data[5]
        i = 6
        sender = data[i : i + n].decode()
        i += n
        seq, stamp = _SEQ.unpack_from(data, i)
        i += _SEQ.size
        m = data[i]
        topic = data[i + 1 : i + 1 + m].decode()
        i += 1 + m
    except (ValueError, IndexError, struct.error, UnicodeDecodeError) as e:
        raise Malformed(f"bad envelope layout ({e})") from e
    if i + NONCE_BYTES + TAG_BYTES > len(data):
        raise Malformed("envelope too short for its nonce and tag")
    head, nonce, sealed = data[:i], data[i : i + NONCE_BYTES], data[i + NONCE_BYTES :]
    try:
        payload = _cipher(key).aead.decrypt(nonce, sealed, head)
    except InvalidTag:
        raise BadSignature("the tag does not match: not from a team member, or altered") from None
    return Envelope(kind, sender, seq, stamp, topic, payload)
