"""A receiver's gate for signed messages, ROS-free: size, head, admission and
signature, in that order, all on the raw bytes and before any deserialization.

  head = gate.read(raw, kind)                 # size and head (cdr_head), or MessageError
  ... the receiver's own checks of head.uav and head.step (cheap) ...
  gate.begin(step, oldest)                    # the receiver's step: the budgets count in it
  gate.check(kind, head, lo, hi, signer)      # admission (admission.py) and the signature
  ... then deserialize and decode the content ...
  gate.accepted(kind, head)                   # remembered: its replays are dropped unverified

``signer``: the participant whose key must have signed it (the world: the UAV
whose topic it came on; an agent: the sender the head names, or the world).
"""
from .admission import Admission
from .cdr_head import HeadError, read_head
from .signing import SignatureError
from .wire import MessageError


class Inbound:
    def __init__(self, verifier, bounds, newer_only=False):
        """``bounds``: a MessageBounds (max_message_bytes, max_per_step)."""
        self.verifier, self.max_bytes = verifier, bounds.max_message_bytes
        self.admission = Admission(bounds.max_per_step, newer_only)

    def read(self, raw, kind):
        if len(raw) > self.max_bytes:
            raise MessageError(f"{kind} of {len(raw)} bytes exceeds bounds.max_message_bytes {self.max_bytes}")
        try:
            return read_head(raw, kind)
        except HeadError as exc:
            raise MessageError(str(exc)) from None

    def begin(self, step, oldest):
        """The receiver is at ``step``; what it took before ``oldest`` may be forgotten."""
        self.admission.begin(step, oldest)

    def check(self, kind, head, lo, hi, signer):
        """Admitted and signed by ``signer``, or MessageError with the reason."""
        reason = self.admission.refusal(kind, head, lo, hi)
        if reason is not None:
            raise MessageError(f"dropped unverified: {reason}")
        try:
            self.verifier.verify(kind, signer, head.step, head.signed, head.signature)
        except SignatureError as exc:
            raise MessageError(f"{kind} rejected: {exc}") from None

    def accepted(self, kind, head):
        """``head``'s message was taken (relayed, fused): a newer-only link moves on, a replay is dropped."""
        self.admission.verified(kind, head)
