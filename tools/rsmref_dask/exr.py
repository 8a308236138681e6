"""The parts of an OpenEXR file the driver needs, without an image library: the header's attributes (rsmref writes
its parameters and statistics there as strings) and the raw pixel chunks, whose equality is bit-identity of the
pixels for two files written by the same rsmref (its compression is deterministic).

Single-part scanline files only, which is what rsmref writes (OpenEXR 2 file layout, "Version Field" and
"Header" in the OpenEXR file-layout document).
"""
import json
import struct

_MAGIC = 20000630
_MULTIPART = 0x1000
_NONIMAGE = 0x800
_TILED = 0x200
# Scanlines per chunk for each compression (OpenEXR file layout, "Line Offset Table").
_LINES_PER_CHUNK = {0: 1, 1: 1, 2: 1, 3: 16, 4: 32, 5: 16, 6: 32, 7: 32, 8: 16, 9: 32}


class ExrError(Exception):
    pass


def _read_cstring(data, pos, path):
    end = data.find(b"\0", pos)
    if end < 0 or end - pos > 255:
        raise ExrError(f"{path}: truncated or malformed EXR header")
    return data[pos:end].decode("latin-1"), end + 1


def _parse_header(data, path):
    if len(data) < 8 or struct.unpack_from("<i", data, 0)[0] != _MAGIC:
        raise ExrError(f"{path}: not an OpenEXR file")
    version = struct.unpack_from("<I", data, 4)[0]
    if version & (_MULTIPART | _NONIMAGE | _TILED):
        raise ExrError(f"{path}: a tiled, deep or multi-part EXR (rsmref writes single-part scanline files)")
    attrs, pos = {}, 8
    while True:
        name, pos = _read_cstring(data, pos, path)
        if not name:
            return attrs, pos
        kind, pos = _read_cstring(data, pos, path)
        if pos + 4 > len(data):
            raise ExrError(f"{path}: truncated EXR header")
        size = struct.unpack_from("<i", data, pos)[0]
        pos += 4
        if size < 0 or pos + size > len(data):
            raise ExrError(f"{path}: truncated EXR header (attribute '{name}')")
        attrs[name] = (kind, data[pos:pos + size])
        pos += size


def read_attributes(path):
    """Every attribute of the header: name -> (type name, raw bytes)."""
    with open(path, "rb") as f:
        data = f.read()
    return _parse_header(data, path)[0]


def read_string_attributes(path):
    """The header's string attributes (rsmref:params, rsmref:stats, ...) decoded as UTF-8."""
    return {name: raw.decode("utf-8", "replace")
            for name, (kind, raw) in read_attributes(path).items() if kind == "string"}


def read_stats(path):
    """rsmref's rsmref:stats header as a dict ({} when absent)."""
    text = read_string_attributes(path).get("rsmref:stats")
    return json.loads(text) if text else {}


def pixel_chunks(path):
    """(channel list attribute, data window, [(first line, compressed bytes)] in file order) of a scanline EXR."""
    with open(path, "rb") as f:
        data = f.read()
    attrs, pos = _parse_header(data, path)
    try:
        compression = attrs["compression"][1][0]
        xmin, ymin, xmax, ymax = struct.unpack("<4i", attrs["dataWindow"][1])
        channels = attrs["channels"][1]
    except (KeyError, IndexError, struct.error):
        raise ExrError(f"{path}: EXR header lacks compression, dataWindow or channels") from None
    if compression not in _LINES_PER_CHUNK:
        raise ExrError(f"{path}: unknown EXR compression {compression}")
    per_chunk = _LINES_PER_CHUNK[compression]
    count = (ymax - ymin + per_chunk) // per_chunk
    if count <= 0 or pos + 8 * count > len(data):
        raise ExrError(f"{path}: truncated EXR line offset table")
    offsets = struct.unpack_from(f"<{count}Q", data, pos)
    chunks = []
    for offset in offsets:
        if offset + 8 > len(data):
            raise ExrError(f"{path}: a chunk offset points past the end of the file")
        y, size = struct.unpack_from("<ii", data, offset)
        if size < 0 or offset + 8 + size > len(data):
            raise ExrError(f"{path}: truncated pixel chunk at line {y}")
        chunks.append((y, data[offset + 8:offset + 8 + size]))
    return channels, (xmin, ymin, xmax, ymax), sorted(chunks)


def same_pixels(path_a, path_b):
    """True when both files hold the same channels, window and pixel bytes (headers may differ)."""
    return pixel_chunks(path_a) == pixel_chunks(path_b)
