"""Atomic file writes: data goes to a temporary file next to the target, is
flushed to disk and renamed over it, so no half-written file ever appears
under the final name."""

import os


def write_bytes_atomic(path, data):
    """Writes `data` (bytes) to `path` atomically; errors name the path."""
    path = os.fspath(path)
    directory = os.path.dirname(path) or "."
    tmp = os.path.join(directory, ".%s.tmp%d" % (os.path.basename(path), os.getpid()))
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.remove(tmp)
        except OSError:
            pass
        raise OSError("%s: %s" % (path, e.strerror or e)) from e
