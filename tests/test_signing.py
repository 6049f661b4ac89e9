"""Ed25519 message signing and the keystore (uav_search_agent.protocol.signing)."""
import array
import itertools
import os
import re
import stat
import time

import numpy as np
import pytest
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

from uav_search_agent.protocol.signing import (KeystoreError, SignatureError, Signer, Verifier, benchmark, create_keystore,
                                      load_signer, load_verifier, read_mission_id, signed_bytes)


@pytest.fixture
def fleet():
    keys = {i: Ed25519PrivateKey.generate() for i in range(3)}
    signers = {i: Signer(k, "m1", i) for i, k in keys.items()}
    verifier = Verifier({i: k.public_key() for i, k in keys.items()}, "m1")
    return signers, verifier


def test_signed_bytes_is_injective_over_headers():
    headers = itertools.product(["estimate", "plan", "estimat"], ["m1", "m", "m1x"], [0, 1, 256], [0, 1, 2**32])
    payloads = [b"", b"e", b"\x00"]
    seen = {}
    for (kind, mission, sender, step), payload in itertools.product(headers, payloads):
        data = signed_bytes(kind, mission, sender, step, payload)
        assert data not in seen, (seen.get(data), (kind, mission, sender, step, payload))
        seen[data] = (kind, mission, sender, step, payload)


def test_signed_bytes_moving_bytes_between_fields_changes_the_encoding():
    assert signed_bytes("ab", "c", 1, 2, b"") != signed_bytes("a", "bc", 1, 2, b"")


@pytest.mark.parametrize("args, name", [(("", "m", 1, 0, b""), "kind"), (("k", "", 1, 0, b""), "mission_id"),
                                        (("k", "m", -1, 0, b""), "sender"), (("k", "m", 2**32, 0, b""), "sender"),
                                        (("k", "m", 1, -1, b""), "step"), (("k", "m", 1, 2**64, b""), "step"),
                                        (("k", "m", True, 0, b""), "sender"), (("k", "m", 1, 0, 10**9), "payload"),
                                        (("k", "m", 1, 0.0, b""), "step"), (("k" * 256, "m", 1, 0, b""), "kind")])
def test_signed_bytes_rejects_bad_headers(args, name):
    with pytest.raises(ValueError, match=name):
        signed_bytes(*args)


def test_sign_verify_roundtrip_with_bytes_like_payloads(fleet):
    signers, verifier = fleet
    for payload in (b"abc", bytearray(b"abc"), array.array("B", b"abc"), memoryview(b"abc")):
        sig = signers[1].sign("estimate", 7, payload)
        assert len(sig) == 64
        verifier.verify("estimate", 1, 7, payload, sig)
        verifier.verify("estimate", 1, 7, b"abc", array.array("B", sig))


@pytest.mark.parametrize("change, reason", [
    ({"kind": "plan"}, "bad signature"), ({"step": 8}, "bad signature"), ({"sender": 2}, "bad signature"),
    ({"payload": b"abd"}, "bad signature"), ({"sender": 9}, "unknown sender"), ({"sender": "1"}, "unknown sender"),
    ({"signature": b"\x00" * 63}, "63 bytes"), ({"signature": 64}, "bytes-like"), ({"step": -1}, "step"),
])
def test_verify_rejects_every_change(fleet, change, reason):
    signers, verifier = fleet
    msg = {"kind": "estimate", "sender": 1, "step": 7, "payload": b"abc"}
    msg["signature"] = signers[1].sign(msg["kind"], msg["step"], msg["payload"])
    msg.update(change)
    with pytest.raises(SignatureError, match=reason) as exc:
        verifier.verify(**msg)
    assert "\n" not in str(exc.value)


def test_numpy_ids_and_steps_are_integers_too(fleet):
    signers, verifier = fleet
    sig = signers[2].sign("plan", np.uint64(9), b"p")
    verifier.verify("plan", np.uint32(2), np.uint64(9), b"p", sig)
    verifier.verify("plan", 2, 9, b"p", sig)


def test_verify_rejects_another_mission(fleet):
    signers, verifier = fleet
    other = Verifier(verifier.public_keys, "m2")
    sig = signers[0].sign("observation", 3, b"x")
    verifier.verify("observation", 0, 3, b"x", sig)
    with pytest.raises(SignatureError, match="bad signature"):
        other.verify("observation", 0, 3, b"x", sig)


def test_keystore_layout_and_modes(tmp_path):
    d = str(tmp_path / "keys")
    mission = create_keystore(d, [1, 2, 3, 4])
    assert len(mission) == 32 and read_mission_id(d) == mission
    assert sorted(os.listdir(os.path.join(d, "public"))) == [f"{i}.pub" for i in range(5)]
    assert sorted(os.listdir(os.path.join(d, "private"))) == [f"{i}.key" for i in range(5)]
    assert stat.S_IMODE(os.stat(os.path.join(d, "private")).st_mode) == 0o700
    for i in range(5):
        assert stat.S_IMODE(os.stat(os.path.join(d, "private", f"{i}.key")).st_mode) == 0o600
        assert os.path.getsize(os.path.join(d, "public", f"{i}.pub")) == 32
    verifier = load_verifier(d)
    assert sorted(verifier.public_keys) == [0, 1, 2, 3, 4] and verifier.mission_id == mission
    for i in range(5):
        signer = load_signer(d, i)
        verifier.verify("control", i, 5, b"u", signer.sign("control", 5, b"u"))
    with pytest.raises(SignatureError, match="bad signature"):
        verifier.verify("control", 2, 5, b"u", load_signer(d, 1).sign("control", 5, b"u"))


def test_random_mission_ids_differ(tmp_path):
    assert create_keystore(str(tmp_path / "a"), [1]) != create_keystore(str(tmp_path / "b"), [1])
    assert create_keystore(str(tmp_path / "c"), [1], mission_id="fixed") == "fixed"


def test_keystore_is_not_overwritten_unless_forced(tmp_path):
    d = str(tmp_path)
    create_keystore(d, [1, 2], mission_id="first")
    before = open(os.path.join(d, "public", "1.pub"), "rb").read()
    with pytest.raises(KeystoreError, match="exists.*force"):
        create_keystore(d, [1, 2], mission_id="second")
    assert read_mission_id(d) == "first" and open(os.path.join(d, "public", "1.pub"), "rb").read() == before
    create_keystore(d, [1], mission_id="second", force=True)
    assert read_mission_id(d) == "second"
    assert sorted(load_verifier(d).public_keys) == [0, 1]          # the old UAV 2 key is gone
    assert open(os.path.join(d, "public", "1.pub"), "rb").read() != before


def test_a_partial_keystore_is_not_overwritten_unless_forced(tmp_path):
    os.makedirs(tmp_path / "public")
    (tmp_path / "public" / "7.pub").write_bytes(b"x" * 32)
    with pytest.raises(KeystoreError, match="exists"):
        create_keystore(str(tmp_path), [1])
    create_keystore(str(tmp_path), [1], force=True)
    assert not (tmp_path / "public" / "7.pub").exists()


@pytest.mark.parametrize("ids", [[], [0], [1, 1], [True], ["1"], [2**32]])
def test_create_keystore_rejects_bad_ids(tmp_path, ids):
    with pytest.raises(KeystoreError, match="uav ids"):
        create_keystore(str(tmp_path), ids)
    assert not os.path.exists(tmp_path / "mission_id")


def test_load_signer_refuses_missing_or_exposed_key(tmp_path):
    d = str(tmp_path)
    create_keystore(d, [1, 2])
    with pytest.raises(KeystoreError, match="no private key for id 3"):
        load_signer(d, 3)
    for mode in (0o640, 0o604, 0o660):
        os.chmod(os.path.join(d, "private", "1.key"), mode)
        with pytest.raises(KeystoreError, match=f"mode {mode:04o}.*chmod 600") as exc:
            load_signer(d, 1)
        assert "\n" not in str(exc.value)
    os.chmod(os.path.join(d, "private", "1.key"), 0o600)
    assert load_signer(d, 1).sender_id == 1
    with pytest.raises(KeystoreError, match="own id"):
        load_signer(d, "../1")


def test_load_signer_refuses_a_key_that_is_not_the_published_one(tmp_path):
    d = str(tmp_path)
    create_keystore(d, [1, 2])
    os.replace(os.path.join(d, "private", "2.key"), os.path.join(d, "private", "1.key"))
    with pytest.raises(KeystoreError, match="does not match public/1.pub"):
        load_signer(d, 1)


def test_pem_keys_are_accepted(tmp_path):
    d = str(tmp_path)
    create_keystore(d, [1])
    key = Ed25519PrivateKey.generate()
    with open(os.path.join(d, "private", "1.key"), "wb") as f:
        f.write(key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                  serialization.NoEncryption()))
    with open(os.path.join(d, "public", "1.pub"), "wb") as f:
        f.write(key.public_key().public_bytes(serialization.Encoding.PEM, serialization.PublicFormat.SubjectPublicKeyInfo))
    load_verifier(d).verify("plan", 1, 0, b"p", load_signer(d, 1).sign("plan", 0, b"p"))


def test_garbage_public_key_is_a_keystore_error(tmp_path):
    d = str(tmp_path)
    create_keystore(d, [1])
    with open(os.path.join(d, "public", "1.pub"), "wb") as f:
        f.write(b"not a key")
    with pytest.raises(KeystoreError, match="1.pub is not an Ed25519 public key"):
        load_verifier(d)


def test_missing_keystore_is_a_keystore_error(tmp_path):
    with pytest.raises(KeystoreError, match="mission_id"):
        read_mission_id(str(tmp_path / "none"))
    with pytest.raises(KeystoreError, match="public"):
        load_verifier(str(tmp_path / "none"))


def test_benchmark_prints_what_it_measured(capsys):
    """The printed figures are the returned ones, and they time real work: the
    mean cannot be below a tenth of the fastest direct sign or verify of the
    same payload (load only makes the benchmark slower)."""
    sign, verify = benchmark(payload_bytes=34 * 1024, repeats=5)
    printed = re.fullmatch(r"Ed25519, 34816 B payload: sign (\d+) us, verify (\d+) us \(mean of 5\)\n",
                           capsys.readouterr().out)
    assert printed, "the benchmark's line changed"
    assert [int(x) for x in printed.groups()] == [round(sign * 1e6), round(verify * 1e6)]
    key = Ed25519PrivateKey.generate()
    signer, verifier = Signer(key, "bench", 1), Verifier({1: key.public_key()}, "bench")
    payload = os.urandom(34 * 1024)
    direct_sign, direct_verify = [], []
    for k in range(5):
        t0 = time.perf_counter()
        sig = signer.sign("estimate", k, payload)
        t1 = time.perf_counter()
        verifier.verify("estimate", 1, k, payload, sig)
        direct_sign.append(t1 - t0)
        direct_verify.append(time.perf_counter() - t1)
    assert sign >= min(direct_sign) / 10 and verify >= min(direct_verify) / 10
