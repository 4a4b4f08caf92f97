#!/usr/bin/env python3
"""Write scenes/textures/fine-checker.png, the grazing-plane scene's texture (standard library
only): a 256x256 8-bit grey checker of 2x2-texel squares (bytes 16 and 240), with every 32nd
row and column a 1-texel line of byte 128, so every mip level up to 4 has structure. Run
from anywhere; the file is rewritten identically."""
import os
import struct
import zlib

N = 256


def texel(x, y):
    if x % 32 == 0 or y % 32 == 0:
        return 128
    return 240 if ((x // 2) + (y // 2)) % 2 == 0 else 16


def chunk(kind, data):
    c = kind + data
    return struct.pack(">I", len(data)) + c + struct.pack(">I", zlib.crc32(c) & 0xFFFFFFFF)


rows = b"".join(b"\x00" + bytes(texel(x, y) for x in range(N)) for y in range(N))
png = (
    b"\x89PNG\r\n\x1a\n"
    + chunk(b"IHDR", struct.pack(">IIBBBBB", N, N, 8, 0, 0, 0, 0))
    + chunk(b"IDAT", zlib.compress(rows, 9))
    + chunk(b"IEND", b"")
)
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "fine-checker.png")
with open(out, "wb") as f:
    f.write(png)
print(out, len(png), "bytes")
