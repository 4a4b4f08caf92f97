#!/usr/bin/env python3
"""Compare two luch images byte for byte, but for their render time.

    python3 deploy/image_cmp.py A.exr B.exr      # exit 0: the same bytes but for renderSeconds

luch writes the render time into every image (EXR attribute `renderSeconds`, a float; PNG tEXt
chunk `renderSeconds`, a 16-character number, and the chunk's CRC). It is the one field in
which a farm's merge and a one-process render of the same samples differ, so the farm tests
blank it in both files (as luch::film::untimed does) and then compare every other byte.
Exits 1 naming the first differing offset, 2 on bad input (a file missing, not EXR or PNG).
An image without the field is compared as it is.
"""

import sys

KEY = b"renderSeconds"


def die(msg):
    print(f"image_cmp: {msg}", file=sys.stderr)
    sys.exit(2)


def untimed(data: bytes, name: str) -> bytes:
    b = bytearray(data)
    if b.startswith(b"\x76\x2f\x31\x01"):  # OpenEXR magic
        key = KEY + b"\0float\0\x04\0\0\0"
        i = b.find(key)
        if i >= 0:  # (an image without the field is compared as it is)
            j = i + len(key)
            b[j:j + 4] = b"\0\0\0\0"
    elif b.startswith(b"\x89PNG\r\n\x1a\n"):
        key = b"tEXt" + KEY + b"\0"
        i = b.find(key)
        if i >= 0:
            j = i + len(key)
            b[j:j + 16 + 4] = b"\0" * 20  # the 16-character value and the chunk's CRC
    else:
        die(f"{name}: neither EXR nor PNG")
    return bytes(b)


def main():
    if len(sys.argv) != 3:
        die("usage: image_cmp.py A B")
    a, b = sys.argv[1], sys.argv[2]
    try:
        da, db = open(a, "rb").read(), open(b, "rb").read()
    except OSError as e:
        die(str(e))
    ua, ub = untimed(da, a), untimed(db, b)
    if ua == ub:
        return 0
    first = next((i for i, (x, y) in enumerate(zip(ua, ub)) if x != y), min(len(ua), len(ub)))
    print(f"image_cmp: {a} and {b} differ at byte {first} (sizes {len(da)} and {len(db)}), "
          "not only in renderSeconds")
    return 1


if __name__ == "__main__":
    sys.exit(main())
