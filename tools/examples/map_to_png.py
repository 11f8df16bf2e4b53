#!/usr/bin/env python3
"""Ground station: a traversability map from an r2d log as numpy arrays, and a PNG of it.

    map_to_png.py LOG OUT.png [--channel R2D_TRAVERSABILITY] [--index -1] [--heading 0]

Reads the chosen traversability_map_t (default: the last) from an LCM log
with the `lcm` package from PyPI and r2d's installed Python bindings (r2d-dev:
PREFIX/lib/python3/dist-packages on PYTHONPATH), turns every layer into a
float array of shape (nheadings, rows, cols) in radians (NaN where unknown),
prints a summary and writes predicted roll | pitch | P(deform) for one
heading bin side by side as a PNG (row 0 of the map at the bottom).
Exit: 0 written, 1 usage, 2 no such map in the log.
"""
import argparse
import struct
import sys
import zlib

import lcm
import numpy as np

import r2d

UNKNOWN = -32768


def read_maps(path, channel):
    log = lcm.EventLog(path, "r")
    try:
        return [r2d.traversability_map_t.decode(e.data) for e in log if e.channel == channel]
    finally:
        log.close()


def as_arrays(m):
    """The map's layers as (nheadings, rows, cols) float arrays."""
    shape = (m.nheadings, m.rows, m.cols)

    def layer(values, scale):
        q = np.asarray(values, dtype=np.int16).reshape(shape)
        out = q.astype(np.float64) * scale
        out[q == UNKNOWN] = np.nan
        return out

    known = np.asarray(m.roll, dtype=np.int16).reshape(shape) != UNKNOWN
    p = np.frombuffer(bytes(m.p_deform), dtype=np.uint8).reshape(shape) / 255.0
    return {
        "roll": layer(m.roll, m.angle_scale),
        "pitch": layer(m.pitch, m.angle_scale),
        "bogie_left": layer(m.bogie_left, m.angle_scale),
        "bogie_right": layer(m.bogie_right, m.angle_scale),
        "roll_std": layer(m.roll_std, m.std_scale),
        "pitch_std": layer(m.pitch_std, m.std_scale),
        "p_deform": np.where(known, p, np.nan),
    }


def colour(a, lo, hi):
    """Blue (lo) - white - red (hi); unknown cells grey. a: (rows, cols) -> RGB."""
    t = np.clip((a - lo) / (hi - lo), 0.0, 1.0)
    t = np.nan_to_num(t, nan=0.5)
    rgb = np.empty(a.shape + (3,))
    rgb[..., 0] = np.where(t < 0.5, 2 * t, 1.0)
    rgb[..., 1] = 1.0 - 2 * np.abs(t - 0.5)
    rgb[..., 2] = np.where(t < 0.5, 1.0, 2 * (1 - t))
    rgb[np.isnan(a)] = 0.6
    return (rgb * 255).astype(np.uint8)


def write_png(path, rgb):
    """8-bit RGB PNG (no imaging library needed)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[r].tobytes() for r in range(h))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
           chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    with open(path, "wb") as f:
        f.write(png)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("out")
    ap.add_argument("--channel", default="R2D_TRAVERSABILITY")
    ap.add_argument("--index", type=int, default=-1, help="which map in the log (default: the last)")
    ap.add_argument("--heading", type=int, default=0, help="heading bin to draw")
    ap.add_argument("--scale", type=int, default=4, help="pixels per map node")
    args = ap.parse_args()

    maps = read_maps(args.log, args.channel)
    if not maps or not -len(maps) <= args.index < len(maps):
        print(f"map_to_png: {args.log}: no map {args.index} on {args.channel} ({len(maps)} maps)",
              file=sys.stderr)
        return 2
    m = maps[args.index]
    if not 0 <= args.heading < m.nheadings:
        print(f"map_to_png: --heading must be in [0, {m.nheadings})", file=sys.stderr)
        return 1
    layers = as_arrays(m)
    roll, pitch, p = (layers[k][args.heading] for k in ("roll", "pitch", "p_deform"))
    known = ~np.isnan(layers["roll"])
    source = "R2D-TTE" if m.source == r2d.traversability_map_t.SOURCE_R2D else "rigid only"
    print(f"map {args.index % len(maps) + 1} of {len(maps)}: utime {m.utime}, "
          f"{m.nheadings} x {m.rows} x {m.cols} at {m.resolution:.3f} m, {source}, "
          f"{100 * known.mean():.0f}% known")
    if known.any():
        print(f"  |roll| max {np.degrees(np.nanmax(np.abs(layers['roll']))):.2f} deg, "
              f"|pitch| max {np.degrees(np.nanmax(np.abs(layers['pitch']))):.2f} deg, "
              f"roll sigma median {np.degrees(np.nanmedian(layers['roll_std'])):.2f} deg, "
              f"P(deform) max {np.nanmax(layers['p_deform']):.2f}")

    lim = np.radians(15.0)
    gap = np.full((m.rows, 2, 3), 255, dtype=np.uint8)
    image = np.concatenate([colour(roll, -lim, lim), gap, colour(pitch, -lim, lim), gap,
                            colour(p, -1.0, 1.0)], axis=1)
    image = image[::-1].repeat(args.scale, axis=0).repeat(args.scale, axis=1)
    write_png(args.out, image)
    print(f"wrote {args.out}: roll | pitch (+-15 deg) | P(deform), heading bin {args.heading}, "
          f"{image.shape[1]} x {image.shape[0]} px")
    return 0


if __name__ == "__main__":
    sys.exit(main())
