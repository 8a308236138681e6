"""What the driver reads from rsmref's OpenEXR files, through the OpenEXR Python module (the project venv's
`distributed` set): the header's string attributes (rsmref writes its parameters and statistics there) and the
pixels, whose bytes decide whether two renders are the same.
"""
import json

_MAGIC = b"\x76\x2f\x31\x01"  # OpenEXR file layout, "Magic Number"


class ExrError(Exception):
    pass


def _open(path, header_only):
    try:
        import OpenEXR
    except ImportError:
        raise ExrError(f"{path}: the OpenEXR Python module is missing (install it with ./scripts/venv distributed)") \
            from None
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as e:
        raise ExrError(f"{path}: {e.strerror}") from None
    if magic != _MAGIC:
        raise ExrError(f"{path}: not an OpenEXR file")
    try:
        return OpenEXR.File(str(path), separate_channels=True, header_only=header_only)
    except Exception as e:  # the module raises RuntimeError or ValueError with the library's text
        reason = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ExrError(f"{path}: truncated or malformed EXR ({reason})") from None


def read_string_attributes(path):
    """The header's string attributes (rsmref:params, rsmref:stats, ...)."""
    return {name: value for name, value in _open(path, header_only=True).header().items() if isinstance(value, str)}


def read_stats(path):
    """rsmref's rsmref:stats header as a dict ({} when absent)."""
    text = read_string_attributes(path).get("rsmref:stats")
    return json.loads(text) if text else {}


def pixels(path):
    """(data window as (xmin, ymin, xmax, ymax), {channel name: pixel bytes}) of a single-part EXR."""
    f = _open(path, header_only=False)
    try:
        lo, hi = f.header()["dataWindow"]
        channels = {name: c.pixels.tobytes() for name, c in f.channels().items()}
    except (KeyError, ValueError, TypeError, AttributeError) as e:
        raise ExrError(f"{path}: EXR without a readable data window or pixels ({e})") from None
    if not channels:
        raise ExrError(f"{path}: truncated or malformed EXR (no pixel data read)")
    return (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1])), channels


def same_pixels(path_a, path_b):
    """True when both files hold the same channels, window and pixel bits (headers may differ; NaNs compare by
    their bits, so a NaN in both files at the same place is the same)."""
    return pixels(path_a) == pixels(path_b)
