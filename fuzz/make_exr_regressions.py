#!/usr/bin/env python3
"""Hand-made EXR inputs for tests/fuzz-regressions/exr/ (docs/hardening.md): a valid 4x3 dump and byte-patched
copies that must be refused before OpenEXR allocates anything. Needs oiiotool. Usage: make_exr_regressions.py DIR"""
import os, struct, subprocess, sys, tempfile

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
tmp = os.path.join(tempfile.mkdtemp(), 'ok.exr')
subprocess.check_call(['oiiotool', '--create', '4x3', '3', '--chnames', 'flux.R,flux.G,flux.B',
                       '--fill:color=1,0.5,0.25', '4x3', '-d', 'float', '--compression', 'none', '-o', tmp])
ok = open(tmp, 'rb').read()
# oiiotool stamps the date and command line into the header; drop neither, the bytes are committed once.

def write(name, data):
    with open(os.path.join(out, name), 'wb') as f:
        f.write(data)

def patch_box(data, name, box):
    i = data.index(name + b'\0box2i\0') + len(name) + 7 + 4
    return data[:i] + struct.pack('<4i', *box) + data[i + 16:]

write('ok-4x3-flux.exr', ok)
one = struct.pack('<f', 1.0)
last = ok.rindex(one)  # flux.R of pixel (3, 2): channels are stored B, G, R per scan line
write('nan-pixel-3-2.exr', ok[:last] + struct.pack('<f', float('nan')) + ok[last + 4:])
write('inf-pixel-3-2.exr', ok[:last] + struct.pack('<f', float('inf')) + ok[last + 4:])
write('data-window-2e9-square.exr', patch_box(ok, b'dataWindow', (0, 0, 2000000000, 2000000000)))
write('data-window-1x2e9.exr', patch_box(ok, b'dataWindow', (0, 0, 0, 2000000000)))
write('data-window-inverted.exr', patch_box(ok, b'dataWindow', (0, 0, -5, 2)))
write('data-window-int-overflow.exr', patch_box(ok, b'dataWindow', (-2147483647, 0, 2147483647, 2)))
write('deep-flag.exr', ok[:4] + struct.pack('<i', 2 | 0x800) + ok[8:])
write('truncated-header.exr', ok[:300])
write('truncated-pixels.exr', ok[:-40])
i = ok.index(b'channels\0chlist\0') + 16
write('attribute-size-negative.exr', ok[:i] + struct.pack('<i', -1) + ok[i + 4:])
write('attribute-size-past-end.exr', ok[:i] + struct.pack('<i', 1 << 30) + ok[i + 4:])
write('empty.exr', b'')
write('not-exr.exr', b'P6\n4 3\n255\n' + bytes(36))

# Headers built field by field (issue 19: which checks of checkExrHeader OpenEXR 3.1.5 makes itself), each valid
# but for one thing; 4x3 float R, G, B, uncompressed scan lines. docs/hardening.md, "The EXR header check", says
# what OpenEXR does with each when rsmref's check lets it through.
W, H = 4, 3
def attr(name, typ, value, size=None):
    return name.encode() + b'\0' + typ.encode() + b'\0' + struct.pack('<i', len(value) if size is None else size) + value
def chlist(chs):
    return b''.join(n.encode() + b'\0' + struct.pack('<iBBBBii', t, 0, 0, 0, 0, xs, ys) for n, t, xs, ys in chs) + b'\0'
def box(*b): return struct.pack('<4i', *b)
RGB = [('B', 2, 1, 1), ('G', 2, 1, 1), ('R', 2, 1, 1)]
EIGHT = [('c%d' % i, 2, 1, 1) for i in range(8)]
def header(chs=RGB, comp=0, window=(0, 0, W - 1, H - 1), extra=b'', skip=()):
    a = b''
    if 'channels' not in skip: a += attr('channels', 'chlist', chlist(chs))
    a += attr('compression', 'compression', bytes([comp]))
    if 'dataWindow' not in skip: a += attr('dataWindow', 'box2i', box(*window))
    a += attr('displayWindow', 'box2i', box(0, 0, W - 1, H - 1)) + attr('lineOrder', 'lineOrder', b'\0')
    a += attr('pixelAspectRatio', 'float', struct.pack('<f', 1)) + attr('screenWindowCenter', 'v2f', struct.pack('<2f', 0, 0))
    a += attr('screenWindowWidth', 'float', struct.pack('<f', 1))
    return a + extra + b'\0'
def scanlines(hdr, version=2, channels=3, lines=H):
    head = b'v/1\x01' + struct.pack('<i', version) + hdr
    first = len(head) + 8 * lines
    data = struct.pack('<%df' % (W * channels), *([0.5] * (W * channels)))
    chunk = lambda y: struct.pack('<ii', y, len(data)) + data
    return head + b''.join(struct.pack('<Q', first + y * len(chunk(y))) for y in range(lines)) + b''.join(chunk(y) for y in range(lines))
def tiles(tw, th): return attr('tiles', 'tiledesc', struct.pack('<IIB', tw, th, 0))
# Kept checks: without each, OpenEXR allocates over 1 GiB, misreads a whole file, or says something misleading.
# A float vector of 6 bytes: OpenEXR reads one float and takes the 2 bytes left, the next name and 4 bytes of the
# next type as an attribute of 1.3 GB, which it allocates.
write('oom-floatvector-6-bytes.exr', scanlines(header(extra=attr('fv', 'floatvector', b'\0' * 4 + b'a\0', 6) +
                                                      b'string\0\x01\x01\x01\x50\0' + struct.pack('<i', 0))))
write('idmanifest-pixels-whole.exr', scanlines(header(extra=attr('idm', 'idmanifest', struct.pack('<i', 0) + bytes(8)))))
write('oom-string-size-1GiB-past-end.exr', scanlines(header(extra=attr('s', 'string', b'abc', 1 << 30))))
write('oom-window-268435457x1-scanline-buffer.exr',
      scanlines(header(chs=[('R', 2, 1, 1)], window=(0, 0, 268435456, 0)), channels=1, lines=1))
write('tile-4000-square-8-channels.exr', scanlines(header(chs=EIGHT, extra=tiles(4000, 4000)), version=2 | 0x200, channels=8))
write('no-data-window.exr', scanlines(header(skip=('dataWindow',))))
write('chlist-1025-channels.exr', scanlines(header(chs=[('c%04d' % i, 2, 1, 1) for i in range(1025)]), channels=1025))
# Dropped checks: OpenEXR (or OpenImageIO) refuses each itself, with a message of its own.
write('version-3.exr', scanlines(header(), version=3))
write('version-flag-unknown.exr', scanlines(header(), version=2 | 0x4000))
write('preview-1e5-square-in-8-bytes.exr', scanlines(header(extra=attr('preview', 'preview', struct.pack('<II', 100000, 100000)))))
write('stringvector-negative-length.exr', scanlines(header(extra=attr('sv', 'stringvector', struct.pack('<i', -5) + b'abcd'))))
write('chlist-pixel-type-7.exr', scanlines(header(chs=[('B', 7, 1, 1)] + RGB[1:])))
write('chlist-subsampled.exr', scanlines(header(chs=[('B', 2, 2, 2)] + RGB[1:])))
write('chlist-empty.exr', scanlines(header(chs=[])))
write('compression-42.exr', scanlines(header(comp=42)))
write('tiled-without-tiles.exr', scanlines(header(), version=2 | 0x200))
write('tile-2e30-square.exr', scanlines(header(extra=tiles(1 << 30, 1 << 30)), version=2 | 0x200))
write('window-1x134217728-chunk-table-past-end.exr', scanlines(header(window=(0, 0, 0, (1 << 27) - 1)), lines=1))
