#!/usr/bin/env python3
"""Writes the small seed inputs of the cloud, groundtruth and pointcloud2 fuzz targets (seeds/<target>/).
The pipeline and model targets are seeded from the repository's pipelines/ and models/ (run.sh).
Run from anywhere: python3 tests/fuzz/make_seeds.py"""
import math
import os
import struct

here = os.path.dirname(os.path.abspath(__file__))


def put(target, name, data):
    d = os.path.join(here, "seeds", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def lzf_literals(raw):
    """LZF stream of literal runs only (what lzfDecompress accepts)."""
    out = bytearray()
    for i in range(0, len(raw), 32):
        chunk = raw[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def pinhole(w, h, fx=4.0, cx=None, cy=None, nan_at=()):
    """Organized points of a plane at z ~ 1 seen by a pinhole camera: the reader fits intrinsics."""
    cx = (w - 1) / 2 if cx is None else cx
    cy = (h - 1) / 2 if cy is None else cy
    pts = []
    for v in range(h):
        for u in range(w):
            z = 1.0 + 0.01 * (u + v)
            if (u, v) in nan_at:
                pts.append((float("nan"),) * 3)
            else:
                pts.append(((u - cx) / fx * z, (v - cy) / fx * z, z))
    return pts


def header(fields, sizes, types, w, h, data):
    return ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            f"FIELDS {' '.join(fields)}\nSIZE {' '.join(map(str, sizes))}\n"
            f"TYPE {' '.join(types)}\nCOUNT {' '.join('1' for _ in fields)}\n"
            f"WIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {w * h}\nDATA {data}\n")


def rgbf(r, g, b):
    return struct.unpack("<f", struct.pack("<I", (r << 16) | (g << 8) | b))[0]


# ascii, unorganized, x y z rgb
pts = [(0.1 * i, 0.05 * i, 1.0 + 0.01 * i) for i in range(6)]
body = "".join(f"{x} {y} {z} {struct.unpack('<I', struct.pack('<f', rgbf(10 * i, 20, 30)))[0]}\n"
               for i, (x, y, z) in enumerate(pts))
put("cloud", "ascii_xyzrgb.pcd",
    header(["x", "y", "z", "rgb"], [4, 4, 4, 4], ["F", "F", "F", "U"], 6, 1, "ascii") + body)

# ascii, organized 4x3, x y z label (through PCL's reader), one NaN
pts = pinhole(4, 3, nan_at={(1, 1)})
body = "".join(f"{x} {y} {z} {i % 3}\n" for i, (x, y, z) in enumerate(pts))
put("cloud", "ascii_organized_label.pcd",
    header(["x", "y", "z", "label"], [4, 4, 4, 4], ["F", "F", "F", "U"], 4, 3, "ascii") + body)

# binary, organized 8x6, x y z rgb normal_x normal_y normal_z curvature label: intrinsics fit
w, h = 8, 6
pts = pinhole(w, h, nan_at={(0, 0), (5, 3)})
raw = b"".join(struct.pack("<fffIfffI", x, y, z, (i * 977) & 0xffffff, 0.0, 0.0, -1.0, i % 4)
               for i, (x, y, z) in enumerate(pts))
put("cloud", "binary_organized.pcd",
    header(["x", "y", "z", "rgb", "normal_x", "normal_y", "normal_z", "label"],
           [4] * 8, ["F", "F", "F", "U", "F", "F", "F", "U"], w, h, "binary").encode() + raw)

# binary, organized 4x4, x y z as doubles, padding field "_"
w, h = 4, 4
pts = pinhole(w, h)
raw = b"".join(struct.pack("<dddI", x, y, z, 0) for (x, y, z) in pts)
put("cloud", "binary_double_padding.pcd",
    header(["x", "y", "z", "_"], [8, 8, 8, 4], ["F", "F", "F", "U"], w, h, "binary").encode() + raw)

# binary_compressed, organized 6x4, x y z rgb (field-major LZF block)
w, h = 6, 4
pts = pinhole(w, h, nan_at={(2, 2)})
cols = [b"".join(struct.pack("<f", p[k]) for p in pts) for k in range(3)]
cols.append(b"".join(struct.pack("<I", (i * 4099) & 0xffffff) for i in range(len(pts))))
raw = b"".join(cols)
packed = lzf_literals(raw)
put("cloud", "binary_compressed_organized.pcd",
    header(["x", "y", "z", "rgb"], [4, 4, 4, 4], ["F", "F", "F", "U"], w, h,
           "binary_compressed").encode() + struct.pack("<II", len(packed), len(raw)) + packed)

# PLY ascii, x y z red green blue
pts = [(0.1 * i, -0.1 * i, 1.5) for i in range(5)]
body = "".join(f"{x} {y} {z} {40 * i} 100 200\n" for i, (x, y, z) in enumerate(pts))
put("cloud", "ascii_rgb.ply",
    "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
    "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
    "end_header\n" + body)

# PLY binary little endian, x y z nx ny nz
pts = [(0.02 * i, 0.01 * i, 0.8) for i in range(6)]
raw = b"".join(struct.pack("<ffffff", x, y, z, 0.0, 0.0, 1.0) for (x, y, z) in pts)
put("cloud", "binary_normals.ply",
    ("ply\nformat binary_little_endian 1.0\nelement vertex 6\nproperty float x\n"
     "property float y\nproperty float z\nproperty float nx\nproperty float ny\n"
     "property float nz\nend_header\n").encode() + raw)

# Ground truth: TUM (comments, commas) and Choi & Christensen .motion
put("groundtruth", "trajectory.tum",
    "# stamp tx ty tz qx qy qz qw\n"
    "1305031102.175304 0.1 0.2 1.0 0 0 0 1\n"
    "1305031102.211214, 0.1, 0.2, 1.01, 0, 0, 0.0499792, 0.99875\n"
    "\n1305031102.243211 0.11 0.2 1.02 0.01 0 0.0998334 0.995004  # moving\n")
c, s = math.cos(0.3), math.sin(0.3)
put("groundtruth", "object.motion",
    f"1 0 0 0.1 0 1 0 0.2 0 0 1 1.0 0 0 0 1\n"
    f"{c:.6f} {-s:.6f} 0 0.1 {s:.6f} {c:.6f} 0 0.2 0 0 1 1.0 0 0 0 1\n")


def pointcloud2_message(h, w, ps, rs, flags, fields, data):
    """fuzz_pointcloud2.cpp's input: header, fields (name index, offset, datatype, count), data."""
    b = struct.pack("<IIIIBB", h, w, ps, rs, flags, len(fields))
    for name, off, dt, cnt in fields:
        b += struct.pack("<BIBI", name, off, dt, cnt)
    return b + data


def pointcloud2_seeds():
    X, Y, Z, RGB, RGBA = 0, 1, 2, 3, 4  # fuzz_pointcloud2.cpp's kNames
    F32, U32 = 7, 6
    xyz = [(X, 0, F32, 1), (Y, 4, F32, 1), (Z, 8, F32, 1)]
    pts = b"".join(struct.pack("<ffff", 0.1 * i, -0.2 * i, 1.0 + 0.01 * i, 0) for i in range(6))
    rgb = b"".join(struct.pack("<fffI", 0.1 * i, 0.0, 1.0, 0x00FF8040) for i in range(6))
    nan = struct.pack("<ffff", float("nan"), 0, 0, 0)
    put("pointcloud2", "xyz_padded.bin", pointcloud2_message(1, 6, 16, 96, 2, xyz, pts))
    put("pointcloud2", "xyz_rgb_float.bin",
        pointcloud2_message(1, 6, 16, 96, 2, xyz + [(RGB, 12, F32, 1)], rgb))
    put("pointcloud2", "organized_2x3_rgba_u32.bin",
        pointcloud2_message(2, 3, 16, 48, 0, xyz + [(RGBA, 12, U32, 1)], rgb))
    put("pointcloud2", "nan_point_row_padding.bin",
        pointcloud2_message(1, 2, 16, 40, 0, xyz, nan + pts[:16] + b"\0" * 8))
    put("pointcloud2", "size_mismatch.bin", pointcloud2_message(1, 6, 16, 96, 0, xyz, pts[:80]))


pointcloud2_seeds()
