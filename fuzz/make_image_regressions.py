#!/usr/bin/env python3
"""Hand-made inputs for tests/fuzz-regressions/image/ (docs/hardening.md): small valid images in every format
`rsmref compare` reads (names starting with ok-) and broken or absurd ones that must be refused before a decoder
allocates anything. Needs oiiotool. Usage: make_image_regressions.py DIR"""
import os, struct, subprocess, sys, tempfile, zlib

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
tmp = tempfile.mkdtemp()
NO_DATES = ['--nosoftwareattrib', '--attrib', 'DateTime', '2000:01:01 00:00:00']


def write(name, data):
    with open(os.path.join(out, name), 'wb') as f:
        f.write(data)


def chunk(kind, payload):
    return struct.pack('>I', len(payload)) + kind + payload + struct.pack('>I', zlib.crc32(kind + payload))


def png(w, h, bits, colour_type, rows):
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, bits, colour_type, 0, 0, 0)) +
            chunk(b'IDAT', zlib.compress(rows)) + chunk(b'IEND', b''))


def made(args, name):
    path = os.path.join(tmp, name)
    subprocess.check_call(['oiiotool', *args, *NO_DATES, '-o', path])
    return open(path, 'rb').read()


# Valid: 4x3 RGBA 8-bit, 16-bit grey, JPEG, 16-bit TIFF, Radiance HDR, a two-part EXR.
rgba = png(4, 3, 8, 6, b''.join(b'\0' + bytes(sum(([40 * x, 60 * y, 200, 255 - 50 * x] for x in range(4)), []))
                                 for y in range(3)))
write('ok-rgba8-4x3.png', rgba)
grey16 = png(4, 3, 16, 0, b''.join(b'\0' + b''.join(struct.pack('>H', 1000 * (x + 4 * y)) for x in range(4))
                                   for y in range(3)))
write('ok-grey16-4x3.png', grey16)
fill = ['--create', '4x3', '3', '--fill:color=0.8,0.4,0.2', '4x3']
write('ok-rgb-4x3.jpg', made(fill + ['-d', 'uint8'], 'a.jpg'))
write('ok-rgb16-4x3.tif', made(fill + ['-d', 'uint16'], 'a.tif'))
hdr = made(fill, 'a.hdr')
write('ok-rgb-4x3.hdr', hdr)
a = made(fill + ['--attrib', 'oiio:subimagename', 'beauty'], 'p0.exr')
b = made(['--create', '4x3', '1', '--chnames', 'Z', '--fill:color=2', '4x3'], 'p1.exr')
write('ok-two-parts-4x3.exr', made([os.path.join(tmp, 'p0.exr'), os.path.join(tmp, 'p1.exr'), '--siappend'],
                                   'mp.exr'))
# Three parts: "beauty" and "other" both R,G,B (float, half) and "small", a 2x2 data window in the same 4x3
# display window (OpenEXR requires one display window for all parts), left out when read.
a = made(['--create', '4x3', '3', '--fill:color=0.25,0.25,0.25', '4x3', '--attrib', 'oiio:subimagename', 'beauty'],
         'q0.exr')
b = made(['--create', '4x3', '3', '--fill:color=0.5,0.5,0.5', '4x3', '-d', 'half', '--attrib', 'oiio:subimagename',
          'other'], 'q1.exr')
c = made(['--create', '2x2', '1', '--chnames', 'Z', '--fill:color=1', '2x2', '--fullsize', '4x3+0+0', '--attrib', 'oiio:subimagename',
          'small'], 'q2.exr')
write('ok-three-parts-colliding-names.exr',
      made([os.path.join(tmp, f) for f in ('q0.exr', 'q1.exr', 'q2.exr')] + ['--siappend', '--siappend'], 'mp3.exr'))

# PNG: cut inside IDAT (the OpenImageIO leak of docs/hardening.md finding 1), no IEND, a chunk length past the
# end, IHDR of 2^30 x 2^30 (valid CRC; libpng refuses sides over 10^6) and 10^5 x 10^5 (refused by the pixel
# limit before any allocation), a zero width, an invalid bit depth.
write('png-truncated-idat.png', rgba[:60])
write('png-no-iend.png', rgba[:-12])
write('png-chunk-length-past-end.png', rgba[:33] + struct.pack('>I', 0x7ffffff0) + rgba[37:])
write('png-ihdr-2e30-square.png', png(1 << 30, 1 << 30, 8, 2, b'\0\0\0\0'))
write('png-ihdr-1e5-square.png', png(100000, 100000, 8, 2, b'\0\0\0\0'))  # within libpng's limits, over ours
write('png-ihdr-zero-width.png', png(0, 3, 8, 2, b'\0'))
# Issue 35: 16384² RGB (768 MiB) declared over 2000 bytes of zeros: deflate's 1032-fold bound says it cannot hold them.
write('png-ihdr-16384-square-short-idat.png', png(16384, 16384, 8, 2, bytes(2000)))
write('png-ihdr-bad-depth.png', png(4, 3, 7, 2, b'\0' * 40))

# TIFF: ImageWidth/ImageLength patched to 2^31 - 1, and the file cut short.
tif = made(fill + ['-d', 'uint16', '--compression', 'none'], 'b.tif')
write('tiff-truncated.tif', tif[:len(tif) // 2])


def patch_tiff_dims(data, value):
    # Little-endian classic TIFF: the IFD offset at byte 4, 12-byte entries (tag, type, count, value).
    assert data[:2] == b'II'
    ifd = struct.unpack('<I', data[4:8])[0]
    n = struct.unpack('<H', data[ifd:ifd + 2])[0]
    d = bytearray(data)
    for i in range(n):
        e = ifd + 2 + 12 * i
        tag, typ = struct.unpack('<HH', d[e:e + 4])
        if tag in (256, 257):
            d[e + 2:e + 4] = struct.pack('<H', 4)  # LONG
            d[e + 8:e + 12] = struct.pack('<I', value)
    return bytes(d)


write('tiff-dims-2e31.tif', patch_tiff_dims(tif, 0x7fffffff))

# JPEG cut in its entropy-coded data, and one with only its SOI marker.
jpg = made(['--create', '64x48', '3', '--fill:top=0,0,0:bottom=1,0.5,0.2', '64x48', '-d', 'uint8'], 'c.jpg')
write('jpeg-soi-only.jpg', jpg[:3] + b'\xd9')
write('jpeg-truncated.jpg', jpg[:len(jpg) // 2])
# Issue 35: cut halfway through its scan with its end-of-image marker put back (libjpeg's "premature end" warning), no scan at all,
# and a frame header declaring 16000² over the 64x48 data (a Huffman bit per 8x8 block would need 122 KiB).
write('jpeg-cut-half-eoi-appended.jpg', jpg[:(jpg.index(b'\xff\xda') + len(jpg)) // 2] + b'\xff\xd9')
write('jpeg-no-scan.jpg', jpg[:jpg.index(b'\xff\xda')] + b'\xff\xd9')
sof = jpg.index(b'\xff\xc0')
write('jpeg-sof-16000-square.jpg', jpg[:sof + 5] + struct.pack('>HH', 16000, 16000) + jpg[sof + 9:])

# Radiance HDR: a resolution line of 10^9 x 10^9, and pixels cut short.
head = hdr[:hdr.index(b'\n-Y ') + 1]
write('hdr-resolution-1e9-square.hdr', head + b'-Y 1000000000 +X 1000000000\n' + b'\0' * 16)
write('hdr-truncated-pixels.hdr', hdr[:len(hdr) - 10])

# Formats compare does not read (told by the first bytes): a BMP, a PPM, text, nothing.
write('bmp-not-read.bmp', b'BM' + bytes(60))
write('ppm-not-read.ppm', b'P6\n4 3\n255\n' + bytes(36))
write('text.txt', b'not an image\n')
write('empty.png', b'')
