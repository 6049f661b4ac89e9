"""Result files that a full disk cannot corrupt, ROS-free (the world's results,
the agents' stats).

- ``ReservedFile``: a file written once at the end (summary.json, an agent's
  stats), whose space is taken when the mission starts: ``<path>.tmp`` is
  preallocated to ``size`` bytes (posix_fallocate), overwritten in place at
  the end, cut to its length and renamed over ``path``. On a file system that
  allocates in place (ext4, xfs, tmpfs) the end needs no new block; a
  copy-on-write one (btrfs, zfs) may still fail.
- ``LineFile``: a JSON-lines file that holds whole lines only: a write that
  fails (ENOSPC, EROFS, EIO, EFBIG, EDQUOT) cuts the file back to its last
  whole line and raises the error, with the path, as ``WriteFailure``.
"""
import json
import os

RESERVE_BYTES = 256 << 10        # space taken for a file written at the end: 256 KiB (a summary: ~1-20 KB)


class WriteFailure(OSError):
    """A result file could not be written; str() is the one-line reason with the path."""

    def __str__(self):
        return self.strerror


def _failure(exc, path):
    return WriteFailure(exc.errno, f"{exc.strerror or exc} writing {path}")


def _write_all(fd, data):
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


class ReservedFile:
    def __init__(self, path, size=RESERVE_BYTES):
        """Take ``size`` bytes for ``path`` now; WriteFailure if the disk has not that much."""
        self.path, self.size = path, size
        self.fd = os.open(path + ".tmp", os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.posix_fallocate(self.fd, 0, size)
        except OSError as exc:
            os.close(self.fd)
            os.unlink(path + ".tmp")
            raise _failure(exc, path + ".tmp") from None

    def write(self, data):
        """``data`` (bytes) into the reserved space, then renamed over ``path``, once."""
        fd, self.fd = self.fd, None
        try:
            os.lseek(fd, 0, os.SEEK_SET)
            _write_all(fd, data)
            os.ftruncate(fd, len(data))
        except OSError as exc:
            raise _failure(exc, self.path) from None
        finally:
            os.close(fd)
        os.replace(self.path + ".tmp", self.path)

    def write_json(self, obj):
        self.write(json.dumps(obj, indent=2).encode())


class LineFile:
    def __init__(self, path):
        self.path = path
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.size = 0                  # bytes of whole lines on disk

    def append(self, obj):
        """``obj`` as one JSON line, on disk when this returns (no buffer)."""
        data = (json.dumps(obj) + "\n").encode()
        try:
            _write_all(self.fd, data)
        except OSError as exc:
            try:
                os.ftruncate(self.fd, self.size)        # a shorter file needs no space
            except OSError:
                pass                                    # not a regular file (a device): nothing to cut
            raise _failure(exc, self.path) from None
        self.size += len(data)

    def close(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
