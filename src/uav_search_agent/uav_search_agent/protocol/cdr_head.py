"""The head of a signed message, read from its raw CDR bytes, ROS-free.

A receiver decides from the head alone, before any deserialization, whether a
message can be dropped (protocol/admission.py) and verifies the signature over
the raw bytes. Every signed type (docs/security.md) starts with a std_msgs/Header
and ends with ``uint8[] signature``:

  SharedEstimate (an estimate or a record), PlannedInputs, ControlCommand, Observation, RelayNotice:
      Header header; uint32 <UAV id>; uint64 step; ...; uint8[] signature
  MissionState (the world's, sender 0):
      Header header; uint8 state; string status; string mission_id; string mode;
      float64 period; uint64 step; ...; uint8[] signature

Plain CDR, little endian (encapsulation 0x0001) or PL_CDR LE (0x0003): a 4-byte
encapsulation header, then the body, each primitive aligned to its size
relative to the body's start. The signed bytes are the raw bytes with the
trailing 4-byte sequence length and 64 signature bytes replaced by a zero
length: no re-serialization.
"""
from dataclasses import dataclass

from .signing import SIGNATURE_BYTES, WORLD_ID

_TAIL = 4 + SIGNATURE_BYTES
_BODY = 4                                   # the encapsulation header
ENCAPSULATIONS = (b"\x00\x01", b"\x00\x03")


class HeadError(ValueError):
    """Raw bytes that are not a signed message of the expected layout; str() is the reason."""


@dataclass(frozen=True)
class Head:
    """What admission and verification need: the UAV the message names (the
    sender of an estimate or plan, the UAV of a control or observation; 0 for
    the mission) and its step, the
    bytes that were signed and the signature (the message's digest: Ed25519
    is deterministic, so a replay carries the same one)."""
    uav: int
    step: int
    signature: bytes
    raw: bytes

    @property
    def signed(self):
        """The bytes the signature covers (built only when it is verified)."""
        return self.raw[:-_TAIL] + b"\x00\x00\x00\x00"


class _Cursor:
    """Reads CDR primitives from ``data`` at body offsets, aligned."""

    def __init__(self, data):
        self.data, self.at = data, 0

    def _take(self, size, align):
        self.at += -self.at % align
        start = _BODY + self.at
        if start + size > len(self.data):
            raise HeadError("truncated message head")
        self.at += size
        return self.data[start:start + size]

    def uint(self, size):
        return int.from_bytes(self._take(size, size), "little")

    def skip_string(self):
        n = self.uint(4)
        self._take(n, 1)

    def skip_header(self):
        self.uint(4)                        # stamp.sec
        self.uint(4)                        # stamp.nanosec
        self.skip_string()                  # frame_id


def _uav_and_step(c):
    c.skip_header()
    return c.uint(4), c.uint(8)


def _mission(c):
    c.skip_header()
    c.uint(1)                               # state
    for _ in range(3):                      # status, mission_id, mode
        c.skip_string()
    c.uint(8)                               # period (float64)
    return WORLD_ID, c.uint(8)


_LAYOUTS = {"estimate": _uav_and_step, "record": _uav_and_step, "plan": _uav_and_step, "control": _uav_and_step,
            "observation": _uav_and_step, "mission": _mission, "notice": _uav_and_step}


def _signature_tail(raw):
    if len(raw) < _BODY + _TAIL or int.from_bytes(raw[-_TAIL:-SIGNATURE_BYTES], "little") != SIGNATURE_BYTES:
        raise HeadError("unsigned message (no 64-byte signature)")


def read_head(raw, kind):
    """The Head of raw signed bytes of ``kind`` (signing.KINDS); HeadError with the reason."""
    raw = bytes(raw)
    if raw[:2] not in ENCAPSULATIONS:
        raise HeadError(f"undeserializable {kind}: not little-endian CDR (encapsulation {raw[:2].hex() or 'none'})")
    _signature_tail(raw)
    try:
        uav, step = _LAYOUTS[kind](_Cursor(memoryview(raw)[:-_TAIL]))
    except HeadError as exc:
        raise HeadError(f"undeserializable {kind}: {exc}") from None
    return Head(uav, step, raw[-SIGNATURE_BYTES:], raw)
