"""``keys``: create or show a mission keystore (the fleet's Ed25519 keys, docs/security.md).

    keys create --out DIR --uavs 4 [--mission-id ID] [--force]
    keys show DIR
    keys export DIR --id 2 --out DIR2 [--force]

``create`` writes keys for the world (id 0) and UAVs 1..N; each node is then
started with the keystore folder and loads its own private key from it.
``export`` writes the keystore of one participant's computer (docs/deployment.md):
the mission id, every public key and that participant's private key only.
Exit code 2 with a one-line reason on bad input.
"""
import argparse
import hashlib
import os
import stat
import sys

from cryptography.hazmat.primitives import serialization

from uav_search_agent.protocol.signing import KeystoreError, create_keystore, export_keystore, load_verifier

MAX_UAVS = 1000          # ScenarioParams.uav_count's cap


def _parser():
    ap = argparse.ArgumentParser(prog="keys", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    c = sub.add_parser("create", help="create a keystore for the world and UAVs 1..N")
    c.add_argument("--out", required=True, help="keystore folder (created)")
    c.add_argument("--uavs", required=True, type=int, help=f"number of UAVs N (1..{MAX_UAVS}); ids are 1..N")
    c.add_argument("--mission-id", default=None, help="mission id (default: 32 random hex digits)")
    c.add_argument("--force", action="store_true", help="overwrite an existing keystore")
    s = sub.add_parser("show", help="print a keystore's mission id, participants and key files")
    s.add_argument("directory")
    e = sub.add_parser("export", help="the keystore one participant needs: public keys and its own private key")
    e.add_argument("directory", help="the mission keystore")
    e.add_argument("--id", required=True, type=int, help="the participant: 0 (world) or a UAV id")
    e.add_argument("--out", required=True, help="keystore folder for that participant (created)")
    e.add_argument("--force", action="store_true", help="overwrite an existing keystore")
    return ap


def create(args):
    if not 1 <= args.uavs <= MAX_UAVS:
        raise KeystoreError(f"--uavs must be in [1, {MAX_UAVS}], got {args.uavs}")
    mission = create_keystore(args.out, range(1, args.uavs + 1), mission_id=args.mission_id, force=args.force)
    print(f"keys: keystore {args.out}: mission {mission}, world (0) and UAVs 1..{args.uavs}")


def show(args):
    verifier = load_verifier(args.directory)
    print(f"mission_id: {verifier.mission_id}")
    for i, key in sorted(verifier.public_keys.items()):
        raw = key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)
        private = os.path.join(args.directory, "private", f"{i}.key")
        if os.path.exists(private):
            mode = stat.S_IMODE(os.stat(private).st_mode)
            note = f"private {mode:04o}" + ("" if mode & 0o077 == 0 else " (TOO OPEN: chmod 600)")
        else:
            note = "no private key here"
        who = "world" if i == 0 else f"uav{i}"
        print(f"{i:>4} {who:<8} public sha256:{hashlib.sha256(raw).hexdigest()[:16]}  {note}")


def export(args):
    mission = export_keystore(args.directory, args.out, args.id, force=args.force)
    who = "the world" if args.id == 0 else f"UAV {args.id}"
    print(f"keys: keystore {args.out}: mission {mission}, every public key, the private key of {who} only")


def main(argv=None):
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        {"create": create, "show": show, "export": export}[args.command](args)
    except (KeystoreError, OSError) as exc:
        print(f"keys: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
