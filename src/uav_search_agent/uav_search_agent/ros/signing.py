"""Signed messages on the wire: the signature is the LAST field of every signed
message type (``uint8[] signature``), so the serialized message with an empty
signature is the serialized signed message with its last 68 bytes (the
4-byte sequence length and the 64 signature bytes) replaced by a zero length.
Senders serialize once, sign those bytes (signing.Signer) and publish the raw
signed bytes; receivers read the head and verify the raw bytes they got
(protocol/inbound.py), without re-serializing, and deserialize only then.
"""
from rclpy.serialization import deserialize_message, serialize_message

from uav_search_agent.ros.codec import MessageError
from uav_search_agent.protocol.cdr_head import ENCAPSULATIONS
from uav_search_agent.protocol.signing import SIGNATURE_BYTES


def signed_bytes_of(msg, kind, step, signer):
    """``msg`` serialized with its signature field set by ``signer`` (raw bytes to publish)."""
    msg.signature = []
    raw = serialize_message(msg)
    if raw[:2] not in ENCAPSULATIONS or raw[-4:] != b"\x00\x00\x00\x00":
        raise RuntimeError("unexpected CDR layout: the signature must be the last field")
    return raw[:-4] + SIGNATURE_BYTES.to_bytes(4, "little") + signer.sign(kind, step, raw)


def deserialized(raw, cls, kind):
    """The ``cls`` message of raw bytes already verified (protocol/inbound.py); MessageError if not CDR of it."""
    try:
        return deserialize_message(raw, cls)
    except Exception as exc:  # a payload that is not a valid CDR message of this type
        raise MessageError(f"undeserializable {kind}: {exc}") from None
