"""Signed messages on the wire: the signature is the LAST field of every signed
message type (``uint8[] signature``), so the serialized message with an empty
signature is the serialized signed message with its last 68 bytes (the
4-byte sequence length and the 64 signature bytes) replaced by a zero length.
Senders serialize once, sign those bytes (signing.Signer) and publish the raw
signed bytes; receivers verify the raw bytes they got, without re-serializing.
"""
from rclpy.serialization import deserialize_message, serialize_message

from uav_search_agent.ros.codec import MessageError
from uav_search_agent.protocol.signing import SIGNATURE_BYTES, SignatureError

_TAIL = 4 + SIGNATURE_BYTES
_CDR_LE = (b"\x00\x01", b"\x00\x03")      # plain CDR or PL_CDR, little endian


def signed_bytes_of(msg, kind, step, signer):
    """``msg`` serialized with its signature field set by ``signer`` (raw bytes to publish)."""
    msg.signature = []
    raw = serialize_message(msg)
    if raw[:2] not in _CDR_LE or raw[-4:] != b"\x00\x00\x00\x00":
        raise RuntimeError("unexpected CDR layout: the signature must be the last field")
    return raw[:-4] + SIGNATURE_BYTES.to_bytes(4, "little") + signer.sign(kind, step, raw)


def split_signed(raw):
    """(the bytes that were signed, the signature) of a raw signed message; MessageError if unsigned."""
    if len(raw) < _TAIL + 4 or int.from_bytes(raw[-_TAIL:-SIGNATURE_BYTES], "little") != SIGNATURE_BYTES:
        raise MessageError("unsigned message (no 64-byte signature)")
    return raw[:-_TAIL] + b"\x00\x00\x00\x00", raw[-SIGNATURE_BYTES:]


def verified(raw, cls, kind, verifier, sender_of, step_of, max_bytes):
    """The message of raw signed bytes, once its size, CDR and signature are
    checked: the sender and step it claims (``sender_of(msg)``, ``step_of(msg)``)
    are those the signature covers. Raises MessageError with the reason."""
    if len(raw) > max_bytes:
        raise MessageError(f"{kind} of {len(raw)} bytes exceeds bounds.max_message_bytes {max_bytes}")
    try:
        msg = deserialize_message(raw, cls)
    except Exception as exc:  # a payload that is not a valid CDR message of this type
        raise MessageError(f"undeserializable {kind}: {exc}") from None
    payload, signature = split_signed(raw)
    try:
        verifier.verify(kind, sender_of(msg), step_of(msg), payload, signature)
    except SignatureError as exc:
        raise MessageError(f"{kind} rejected: {exc}") from None
    return msg
