"""A minimal writer of 8-bit greyscale PNG files (the mask.png format)."""

import struct
import zlib

import numpy as np

from .files import write_bytes_atomic

_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind, payload):
    crc = zlib.crc32(kind + payload) & 0xFFFFFFFF
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", crc)


def encode_gray8(values):
    """PNG bytes of a (height, width) uint8 array, row 0 at the top."""
    values = np.asarray(values)
    if values.ndim != 2 or values.dtype != np.uint8:
        raise ValueError("expected a 2-D uint8 array, got %s %s" % (values.dtype, values.shape))
    height, width = values.shape
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    # Every row starts with filter type 0 (none).
    rows = np.concatenate([np.zeros((height, 1), np.uint8), values], axis=1)
    return (
        _SIGNATURE
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )


def write_gray8(path, values):
    """Writes a (height, width) uint8 array as a greyscale PNG, atomically."""
    write_bytes_atomic(path, encode_gray8(values))


def read_gray8(path):
    """Reads an 8-bit greyscale PNG whose rows all use filter 0, as
    `encode_gray8` writes them (for tests)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != _SIGNATURE:
        raise ValueError("%s: not a PNG" % path)
    pos, idat, width, height = 8, b"", 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        payload = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", payload[:10])
            if (depth, colour) != (8, 0):
                raise ValueError("%s: not 8-bit greyscale" % path)
        elif kind == b"IDAT":
            idat += payload
        pos += 12 + length
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, width + 1)
    if raw[:, 0].any():
        raise ValueError("%s: rows use PNG filters other than 0" % path)
    return raw[:, 1:].copy()
