"""A minimal OpenEXR reader and writer for uncompressed scanline files.

Reading covers what Blender 5 writes with `exr_codec = 'NONE'`: a
multi-part file (one part per render pass, e.g. `ViewLayer.Depth` with
channel `ViewLayer.Depth.Z`) or a single-part file, HALF, FLOAT or UINT
channels. Writing produces sarnet's depth file: one part, one FLOAT channel
`Z`, uncompressed. Compressed or tiled input is refused with a clear error.
"""

import struct

import numpy as np

from .files import write_bytes_atomic

MAGIC = 20000630
_FLAG_TILED = 0x200
_FLAG_LONG_NAMES = 0x400
_FLAG_DEEP = 0x800
_FLAG_MULTIPART = 0x1000
# EXR pixel types: 0 UINT, 1 HALF, 2 FLOAT.
_DTYPES = {0: np.dtype("<u4"), 1: np.dtype("<f2"), 2: np.dtype("<f4")}
_COMPRESSION_NAMES = ["NONE", "RLE", "ZIPS", "ZIP", "PIZ", "PXR24", "B44", "B44A", "DWAA", "DWAB"]


class ExrError(ValueError):
    """An EXR file could not be read; the message names the file."""


def _cstring(data, pos, path):
    end = data.find(b"\0", pos)
    if end < 0:
        raise ExrError("%s: truncated header" % path)
    return data[pos:end].decode("latin-1"), end + 1


def _read_header(data, pos, path):
    """Attributes of one header as {name: (type, raw bytes)}; returns the
    position after the header's terminating null byte."""
    attrs = {}
    while True:
        if pos >= len(data):
            raise ExrError("%s: truncated header" % path)
        if data[pos] == 0:
            return attrs, pos + 1
        name, pos = _cstring(data, pos, path)
        kind, pos = _cstring(data, pos, path)
        (size,) = struct.unpack_from("<i", data, pos)
        pos += 4
        attrs[name] = (kind, data[pos:pos + size])
        pos += size


def _channels(raw, path):
    """(name, pixel type) of a chlist attribute, in file order."""
    out, pos = [], 0
    while pos < len(raw) and raw[pos] != 0:
        name, pos = _cstring(raw, pos, path)
        ptype, _linear, xs, ys = struct.unpack_from("<iB3xii", raw, pos)
        pos += 16
        if (xs, ys) != (1, 1):
            raise ExrError("%s: channel %s is subsampled, which is not supported" % (path, name))
        if ptype not in _DTYPES:
            raise ExrError("%s: channel %s has unknown pixel type %d" % (path, name, ptype))
        out.append((name, ptype))
    return out


def _part(attrs, path):
    """The facts of one part needed to read its pixels."""
    for required in ("channels", "compression", "dataWindow"):
        if required not in attrs:
            raise ExrError("%s: header lacks the '%s' attribute" % (path, required))
    compression = attrs["compression"][1][0]
    if compression != 0:
        name = _COMPRESSION_NAMES[compression] if compression < len(_COMPRESSION_NAMES) else str(compression)
        raise ExrError(
            "%s: compression %s is not supported (only NONE; have Blender write exr_codec='NONE')" % (path, name)
        )
    if "type" in attrs and not attrs["type"][1].startswith(b"scanlineimage"):
        raise ExrError("%s: only scanline images are supported (got %r)" % (path, attrs["type"][1]))
    xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"][1])
    layer = attrs["name"][1].decode("latin-1") if "name" in attrs else ""
    return {
        "layer": layer,
        "channels": _channels(attrs["channels"][1], path),
        "xmin": xmin,
        "ymin": ymin,
        "width": xmax - xmin + 1,
        "height": ymax - ymin + 1,
    }


def read(path):
    """Reads every channel of an uncompressed scanline EXR.

    Returns {channel name: (height, width) numpy array}, row 0 at the top
    of the data window. Channel names are as stored (Blender stores full
    names such as `ViewLayer.Depth.Z`).
    """
    with open(path, "rb") as f:
        data = f.read()
    if len(data) < 8:
        raise ExrError("%s: not an EXR file (too short)" % path)
    magic, version = struct.unpack_from("<iI", data, 0)
    if magic != MAGIC:
        raise ExrError("%s: not an EXR file" % path)
    flags = version & ~0xFF
    if flags & (_FLAG_TILED | _FLAG_DEEP):
        raise ExrError("%s: tiled or deep EXR files are not supported" % path)
    multipart = bool(flags & _FLAG_MULTIPART)
    pos, parts = 8, []
    while True:
        attrs, pos = _read_header(data, pos, path)
        parts.append(_part(attrs, path))
        if not multipart or data[pos] == 0:
            pos += 1 if multipart else 0
            break
    # Offset tables (one uint64 per scanline chunk and part); chunks carry
    # their own part number and y, so the tables are skipped.
    pos += 8 * sum(p["height"] for p in parts)
    images = {}
    for p in parts:
        for name, ptype in p["channels"]:
            images[name] = np.zeros((p["height"], p["width"]), _DTYPES[ptype].newbyteorder("="))
    while pos < len(data):
        index = 0
        if multipart:
            (index,) = struct.unpack_from("<i", data, pos)
            pos += 4
        y, size = struct.unpack_from("<ii", data, pos)
        pos += 8
        if not 0 <= index < len(parts):
            raise ExrError("%s: chunk names part %d of %d" % (path, index, len(parts)))
        p = parts[index]
        row = y - p["ymin"]
        expected = sum(_DTYPES[t].itemsize for _, t in p["channels"]) * p["width"]
        if size != expected or not 0 <= row < p["height"] or pos + size > len(data):
            raise ExrError("%s: bad scanline chunk at y = %d (compressed or truncated?)" % (path, y))
        offset = pos
        # Within a scanline, channels follow one another in file order.
        for name, ptype in p["channels"]:
            dtype = _DTYPES[ptype]
            images[name][row] = np.frombuffer(data, dtype, p["width"], offset)
            offset += dtype.itemsize * p["width"]
        pos += size
    return images


def find_channel(images, suffixes, path):
    """The first channel whose full name equals or ends with one of
    `suffixes` (e.g. `.Depth.Z`); a clear error listing the channels."""
    for suffix in suffixes:
        for name, values in images.items():
            if name == suffix.lstrip(".") or name.endswith(suffix):
                return values
    raise ExrError("%s: no channel %s (channels: %s)" % (path, " or ".join(suffixes), ", ".join(sorted(images))))


def _attr(name, kind, payload):
    return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(payload)) + payload


def encode_depth(depth, channel="Z"):
    """Bytes of a single-part, uncompressed EXR with one FLOAT channel."""
    depth = np.ascontiguousarray(depth, dtype="<f4")
    if depth.ndim != 2:
        raise ValueError("expected a 2-D depth array, got shape %s" % (depth.shape,))
    height, width = depth.shape
    chlist = channel.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) + b"\0"
    window = struct.pack("<iiii", 0, 0, width - 1, height - 1)
    header = b"".join(
        [
            struct.pack("<iI", MAGIC, 2),
            _attr("channels", "chlist", chlist),
            _attr("compression", "compression", b"\0"),
            _attr("dataWindow", "box2i", window),
            _attr("displayWindow", "box2i", window),
            _attr("lineOrder", "lineOrder", b"\0"),
            _attr("pixelAspectRatio", "float", struct.pack("<f", 1.0)),
            _attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0)),
            _attr("screenWindowWidth", "float", struct.pack("<f", 1.0)),
            b"\0",
        ]
    )
    line_bytes = 4 * width
    first = len(header) + 8 * height
    offsets = np.arange(height, dtype="<u8") * (8 + line_bytes) + first
    lines = [struct.pack("<ii", y, line_bytes) + depth[y].tobytes() for y in range(height)]
    return header + offsets.tobytes() + b"".join(lines)


def write_depth(path, depth, channel="Z"):
    """Writes a (height, width) float32 depth map as an EXR, atomically."""
    write_bytes_atomic(path, encode_depth(depth, channel))
