#!/usr/bin/env python3
"""Times Pillow's JPEG decode (libjpeg-turbo) of one file, the reference for `vfad bench decode`.

    python3 benches/pillow_jpeg.py FRAME.jpg ITERATIONS

Prints one line: "pillow <version> libjpeg-turbo <bool>: median M ms, best B ms".
"""
import io
import sys
import time

from PIL import Image, features


def main(path, iterations):
    data = open(path, "rb").read()
    times = []
    for _ in range(iterations + 1):
        t0 = time.perf_counter()
        img = Image.open(io.BytesIO(data))
        img.load()
        if img.mode != "RGB":
            img = img.convert("RGB")
        times.append((time.perf_counter() - t0) * 1e3)
    times = sorted(times[1:])
    turbo = features.check_feature("libjpeg_turbo")
    print(f"pillow {Image.__version__} libjpeg-turbo {turbo}: median {times[len(times) // 2]:.3f} ms, best {times[0]:.3f} ms")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
