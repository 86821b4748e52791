#!/usr/bin/env python3
"""Writes the raw matches of a COLMAP 3.8 database.db (its `matches` table, not
the verified inliers) as mvg's keypoints-and-matches text file
(docs/formats.md), so that mvg-essential and mvg-triangulate run on COLMAP's
features. Keypoints keep only their position (HAS_SHAPE 0, no descriptors);
image and camera ids are the database's, so a COLMAP model mapped from the same
database names the same cameras. A stop-gap until mvg-match imports databases
itself (issue #12); format conversion only.

Usage: colmap_db_matches.py DATABASE OUT.txt
"""
import os
import sqlite3
import struct
import sys

MAX_IMAGES = 2147483647


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    db_path, out = sys.argv[1:]
    if not os.path.isfile(db_path):
        print(f"error: {db_path}: no such database", file=sys.stderr)
        return 1
    try:
        db = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True)
        images = db.execute("SELECT image_id, camera_id, name FROM images ORDER BY image_id").fetchall()
        keypoints = {i: (r, c, d) for i, r, c, d in db.execute("SELECT image_id, rows, cols, data FROM keypoints")}
        matches = db.execute("SELECT pair_id, rows, cols, data FROM matches WHERE rows > 0 ORDER BY pair_id").fetchall()
    except sqlite3.Error as e:
        print(f"error: {db_path}: not a COLMAP database: {e}", file=sys.stderr)
        return 1
    if not images:
        print(f"error: {db_path}: no images", file=sys.stderr)
        return 1
    lines = [f"# colmap_db_matches.py: {' '.join(sys.argv)}\n"]
    counts = {}
    for image_id, camera_id, name in images:
        rows, cols, data = keypoints.get(image_id, (0, 2, b""))
        if len(data) != 4 * rows * cols or (rows and cols < 2):
            print(f"error: {db_path}: keypoints of image {image_id}: {len(data)} bytes for {rows} x {cols}",
                  file=sys.stderr)
            return 1
        values = struct.unpack(f"<{rows * cols}f", data)
        counts[image_id] = rows
        lines.append(f"IMAGE {image_id} {camera_id} {name} {rows} 0 0\n")
        lines.extend(f"{values[k * cols]!r} {values[k * cols + 1]!r}\n" for k in range(rows))
    for pair_id, rows, cols, data in matches:
        id1, id2 = pair_id // MAX_IMAGES, pair_id % MAX_IMAGES
        if cols != 2 or len(data) != 8 * rows or id1 not in counts or id2 not in counts:
            print(f"error: {db_path}: matches of pair {pair_id}: bad blob or unknown image", file=sys.stderr)
            return 1
        idx = struct.unpack(f"<{2 * rows}I", data)
        if max(idx[0::2]) >= counts[id1] or max(idx[1::2]) >= counts[id2]:
            print(f"error: {db_path}: matches of pair {pair_id}: index out of range", file=sys.stderr)
            return 1
        lines.append(f"PAIR {id1} {id2} {rows}\n")
        lines.extend(f"{idx[2 * k]} {idx[2 * k + 1]}\n" for k in range(rows))
    tmp = out + ".tmp"
    with open(tmp, "w") as f:
        f.writelines(lines)
    os.replace(tmp, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
