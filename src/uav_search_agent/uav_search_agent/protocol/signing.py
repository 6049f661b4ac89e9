"""Application-level authenticity of the fleet's messages: Ed25519 signatures.

DDS Security (SROS2) is not available with the Fast DDS wheels we install, so
every estimate, plan, control and record (a UAV's own clears, with
estimator.byzantine_tolerance >= 1) is signed by the UAV that made it and every
observation by the world (sender id 0); receivers verify before use
(docs/security.md). The crypto is the ``cryptography`` package's Ed25519;
this module only fixes what is signed and where the keys live.

What is signed (``signed_bytes``): a fixed tag, then the message kind and the
mission id (each length-prefixed), the sender id and the step (fixed-width
unsigned big-endian), then the payload. The encoding is injective, so a
signature made for one (kind, mission, sender, step) cannot verify for any
other: no replay into another step or mission, no re-stamping.

Keystore (SROS2-like folder):
    <dir>/mission_id         the mission id, text
    <dir>/public/<id>.pub    raw 32-byte public key of each participant (0 = world)
    <dir>/private/<id>.key   raw 32-byte private key, mode 0600 (folder 0700)
"""
import numbers
import os
import secrets
import stat
import time

from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

TAG = b"uav-search/v1"
KINDS = ("estimate", "plan", "control", "observation", "mission", "notice", "record")   # the kinds the fleet signs
WORLD_ID = 0
SIGNATURE_BYTES = 64
MAX_ID = 2**32 - 1          # sender ids are encoded as 4-byte unsigned ints
MAX_STEP = 2**64 - 1        # steps as 8-byte unsigned ints
MAX_LABEL_BYTES = 255       # kind and mission id are 1-byte length-prefixed


class SignatureError(ValueError):
    """A message whose signature must be rejected; str() is the one-line reason."""


class KeystoreError(ValueError):
    """A keystore that cannot be created or read; str() is the one-line reason."""


def _bytes(name, value):
    """Bytes of a bytes-like ``value`` (bytes, bytearray, memoryview, array.array); never bytes(int)."""
    try:
        return memoryview(value).tobytes()
    except TypeError:
        raise ValueError(f"{name} must be bytes-like, got {type(value).__name__}") from None


def _label(name, value):
    data = value.encode("utf-8") if isinstance(value, str) else _bytes(name, value)
    if not 1 <= len(data) <= MAX_LABEL_BYTES:
        raise ValueError(f"{name} must be 1..{MAX_LABEL_BYTES} bytes, got {len(data)}")
    return len(data).to_bytes(1, "big") + data


def _is_int(value):
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _uint(name, value, top, width):
    if not _is_int(value) or not 0 <= value <= top:
        raise ValueError(f"{name} must be an integer in [0, {top}], got {value!r}")
    return int(value).to_bytes(width, "big")


def signed_bytes(kind, mission_id, sender, step, payload):
    """The exact bytes a signature covers: TAG | kind | mission_id | sender | step | payload."""
    return b"".join((TAG, _label("kind", kind), _label("mission_id", mission_id),
                     _uint("sender", sender, MAX_ID, 4), _uint("step", step, MAX_STEP, 8), _bytes("payload", payload)))


class Signer:
    """Signs the messages of one participant (``sender_id``) in one mission."""

    def __init__(self, private_key, mission_id, sender_id):
        if not isinstance(private_key, Ed25519PrivateKey):
            raise TypeError("private_key must be an Ed25519PrivateKey")
        _label("mission_id", mission_id)
        _uint("sender_id", sender_id, MAX_ID, 4)
        self.private_key, self.mission_id, self.sender_id = private_key, mission_id, sender_id

    def sign(self, kind, step, payload):
        """The 64-byte Ed25519 signature of signed_bytes(kind, mission, own id, step, payload)."""
        return self.private_key.sign(signed_bytes(kind, self.mission_id, self.sender_id, step, payload))


class Verifier:
    """Checks signatures against the fleet's public keys ({sender id: Ed25519PublicKey})."""

    def __init__(self, public_keys, mission_id):
        _label("mission_id", mission_id)
        self.public_keys, self.mission_id = dict(public_keys), mission_id

    def verify(self, kind, sender, step, payload, signature):
        """Return None or raise SignatureError (unknown sender, wrong length, bad signature)."""
        key = self.public_keys.get(int(sender)) if _is_int(sender) else None
        if key is None:
            raise SignatureError(f"unknown sender id {sender!r}")
        try:
            signature = _bytes("signature", signature)
        except ValueError as exc:
            raise SignatureError(str(exc)) from None
        if len(signature) != SIGNATURE_BYTES:
            raise SignatureError(f"signature has {len(signature)} bytes, expected {SIGNATURE_BYTES}")
        try:
            data = signed_bytes(kind, self.mission_id, sender, step, payload)
            key.verify(signature, data)
        except ValueError as exc:               # step out of range, bad kind or payload type
            raise SignatureError(f"unsignable message: {exc}") from None
        except InvalidSignature:
            raise SignatureError(f"bad signature from sender {sender} for {kind} step {step}") from None


# --- keystore --------------------------------------------------------------------------
def _raw_private(key):
    return key.private_bytes(serialization.Encoding.Raw, serialization.PrivateFormat.Raw,
                             serialization.NoEncryption())


def _raw_public(key):
    return key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def _write_private(path, data):
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        os.fchmod(f.fileno(), 0o600)        # the umask may not clear what O_CREAT asked for
        f.write(data)


def create_keystore(directory, uav_ids, mission_id=None, force=False):
    """Create keys for the world (0) and each UAV id; returns the mission id.

    Refuses (KeystoreError) to overwrite an existing keystore unless ``force``.
    """
    ids = list(uav_ids)
    if not ids or any(not _is_int(i) or not 1 <= i <= MAX_ID for i in ids):
        raise KeystoreError(f"uav ids must be integers in [1, {MAX_ID}], got {ids!r}")
    if len(set(ids)) != len(ids):
        raise KeystoreError(f"uav ids must be distinct, got {ids!r}")
    mission_id = secrets.token_hex(16) if mission_id is None else mission_id
    try:
        _label("mission_id", mission_id)
    except ValueError as exc:
        raise KeystoreError(str(exc)) from None
    public, private = _empty_keystore(directory, force)
    for i in [WORLD_ID] + [int(i) for i in ids]:
        key = Ed25519PrivateKey.generate()
        _write_private(os.path.join(private, f"{i}.key"), _raw_private(key))
        with open(os.path.join(public, f"{i}.pub"), "wb") as f:
            f.write(_raw_public(key.public_key()))
    with open(os.path.join(directory, "mission_id"), "w") as f:
        f.write(mission_id + "\n")
    return mission_id


def _empty_keystore(directory, force):
    """<dir>/public and <dir>/private (mode 0700), emptied; refuses (KeystoreError)
    to touch an existing keystore unless ``force``."""
    public, private = os.path.join(directory, "public"), os.path.join(directory, "private")
    found = os.path.exists(os.path.join(directory, "mission_id")) or any(
        os.path.isdir(d) and os.listdir(d) for d in (public, private))
    if found and not force:
        raise KeystoreError(f"keystore {directory} exists; pass force=True (--force) to overwrite it")
    for folder in (public, private):
        for name in os.listdir(folder) if os.path.isdir(folder) else ():
            os.remove(os.path.join(folder, name))
    os.makedirs(public, exist_ok=True)
    os.makedirs(private, mode=0o700, exist_ok=True)
    os.chmod(private, 0o700)
    return public, private


def export_keystore(source, directory, own_id, force=False):
    """Write into ``directory`` the keystore participant ``own_id`` needs on its own
    computer: the mission id, every public key and its own private key only.
    Refuses (KeystoreError) to overwrite an existing keystore unless ``force``."""
    mission_id, keys = read_mission_id(source), public_keys(source)
    if own_id not in keys:
        raise KeystoreError(f"no participant {own_id!r} in {source}")
    load_signer(source, own_id)                     # its private key is there, matches, and is private
    public, private = _empty_keystore(directory, force)
    for i, key in keys.items():
        with open(os.path.join(public, f"{i}.pub"), "wb") as f:
            f.write(_raw_public(key))
    with open(os.path.join(source, "private", f"{own_id}.key"), "rb") as f:
        _write_private(os.path.join(private, f"{own_id}.key"), f.read())
    with open(os.path.join(directory, "mission_id"), "w") as f:
        f.write(mission_id + "\n")
    return mission_id


def read_mission_id(directory):
    path = os.path.join(directory, "mission_id")
    try:
        with open(path) as f:
            mission_id = f.read().strip()
    except OSError as exc:
        raise KeystoreError(f"cannot read {path}: {exc.strerror}") from None
    if not mission_id:
        raise KeystoreError(f"{path} is empty")
    return mission_id


def _load_public(path):
    with open(path, "rb") as f:
        data = f.read()
    try:
        if len(data) == 32:
            return Ed25519PublicKey.from_public_bytes(data)
        key = serialization.load_pem_public_key(data)
    except ValueError:
        raise KeystoreError(f"{path} is not an Ed25519 public key (raw 32 bytes or PEM)") from None
    if not isinstance(key, Ed25519PublicKey):
        raise KeystoreError(f"{path} is not an Ed25519 public key")
    return key


def public_keys(directory):
    """{id: Ed25519PublicKey} of every <id>.pub in <dir>/public."""
    folder = os.path.join(directory, "public")
    try:
        names = sorted(os.listdir(folder))
    except OSError as exc:
        raise KeystoreError(f"cannot read {folder}: {exc.strerror}") from None
    keys = {}
    for name in names:
        stem, ext = os.path.splitext(name)
        if ext == ".pub" and stem.isdigit():
            keys[int(stem)] = _load_public(os.path.join(folder, name))
    if not keys:
        raise KeystoreError(f"no public keys in {folder}")
    return keys


def load_verifier(directory):
    """A Verifier with every public key of the keystore and its mission id."""
    return Verifier(public_keys(directory), read_mission_id(directory))


def load_signer(directory, own_id):
    """The Signer of participant ``own_id``; refuses a missing or group/other-readable key."""
    if not _is_int(own_id) or not 0 <= own_id <= MAX_ID:
        raise KeystoreError(f"own id must be an integer in [0, {MAX_ID}], got {own_id!r}")
    own_id = int(own_id)
    path = os.path.join(directory, "private", f"{own_id}.key")
    try:
        mode = os.stat(path).st_mode
    except OSError:
        raise KeystoreError(f"no private key for id {own_id}: {path} is missing") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeystoreError(f"{path} is accessible by group or others (mode {stat.S_IMODE(mode):04o}); "
                            f"chmod 600 it")
    with open(path, "rb") as f:
        data = f.read()
    try:
        key = (Ed25519PrivateKey.from_private_bytes(data) if len(data) == 32
               else serialization.load_pem_private_key(data, password=None))
    except (ValueError, TypeError):
        raise KeystoreError(f"{path} is not an Ed25519 private key (raw 32 bytes or PEM)") from None
    if not isinstance(key, Ed25519PrivateKey):
        raise KeystoreError(f"{path} is not an Ed25519 private key")
    mine = public_keys(directory).get(own_id)
    if mine is None or _raw_public(mine) != _raw_public(key.public_key()):
        raise KeystoreError(f"{path} does not match public/{own_id}.pub")
    return Signer(key, read_mission_id(directory), own_id)


# --- cost ------------------------------------------------------------------------------
def benchmark(payload_bytes=34 * 1024, repeats=200):
    """Mean (sign, verify) time in s for one payload of ``payload_bytes``; prints both."""
    key = Ed25519PrivateKey.generate()
    signer = Signer(key, "bench", 1)
    verifier = Verifier({1: key.public_key()}, "bench")
    payload = secrets.token_bytes(payload_bytes)
    t0 = time.perf_counter()
    for k in range(repeats):
        sig = signer.sign("estimate", k, payload)
    t1 = time.perf_counter()
    for k in range(repeats):
        verifier.verify("estimate", 1, repeats - 1, payload, sig)
    t2 = time.perf_counter()
    sign, verify = (t1 - t0) / repeats, (t2 - t1) / repeats
    print(f"Ed25519, {payload_bytes} B payload: sign {sign * 1e6:.0f} us, verify {verify * 1e6:.0f} us "
          f"(mean of {repeats})")
    return sign, verify


if __name__ == "__main__":
    benchmark()
