#!/usr/bin/python3
"""Builds the project's static maps (ROS map_server YAML + PGM) from a geometric description.

    /usr/bin/python3 -m dln.worlds.make_maps [--out DIR]     (default: worlds/maps/)

Deterministic: the same code always writes byte-identical files. Every map:
  * 0.05 m cells, origin [0, 0, 0]: the map's lower-left corner is world (0, 0), x to the
    right (east), y up (north), so world coordinates are always >= 0 inside the map;
  * trinary image, negate 0: pixel 0 (black) = occupied, 254 (white) = free;
    occupied_thresh 0.65, free_thresh 0.196;
  * closed: the outer walls run along the image border, so no free cell touches it.

Geometry is described in metres (x right, y up). A cell is occupied when its centre lies
inside a shape. See docs/scenarios.md for a description of each map.
"""
import argparse
import os

import numpy as np

from dln import REPO

RES = 0.05
FREE = 254
OCC = 0


class Canvas:
    """An occupancy grid in world coordinates: grid[iy, ix], iy = 0 at the bottom (y = 0)."""

    def __init__(self, width_m, height_m):
        self.w = int(round(width_m / RES))
        self.h = int(round(height_m / RES))
        self.occ = np.zeros((self.h, self.w), dtype=bool)
        self.xc = (np.arange(self.w) + 0.5) * RES   # cell centre x
        self.yc = (np.arange(self.h) + 0.5) * RES   # cell centre y

    def box(self, x0, y0, x1, y1, value=True):
        """Axis-aligned rectangle [x0, x1] x [y0, y1] (metres)."""
        cols = (self.xc >= min(x0, x1)) & (self.xc <= max(x0, x1))
        rows = (self.yc >= min(y0, y1)) & (self.yc <= max(y0, y1))
        self.occ[np.ix_(rows, cols)] = value

    def circle(self, cx, cy, r, value=True):
        xx, yy = np.meshgrid(self.xc, self.yc)
        self.occ[(xx - cx) ** 2 + (yy - cy) ** 2 <= r * r] = value

    def square(self, cx, cy, side, value=True):
        self.box(cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2, value)

    def outer_walls(self, t):
        """Walls of thickness t along the four borders of the map."""
        W, H = self.w * RES, self.h * RES
        self.box(0, 0, W, t)
        self.box(0, H - t, W, H)
        self.box(0, 0, t, H)
        self.box(W - t, 0, W, H)

    def image(self):
        """PGM pixels: image row 0 is the top of the map (highest y)."""
        img = np.where(self.occ, OCC, FREE).astype(np.uint8)
        return np.flipud(img)


def foyer():
    """Open foyer of a university building: 25.0 x 20.0 m inside 0.3 m walls."""
    c = Canvas(25.6, 20.6)          # 512 x 412 cells
    t = 0.3
    c.outer_walls(t)                # inside: x in [0.3, 25.3], y in [0.3, 20.3]
    # Main entrance (south wall, centred): a 3.5 m wide vestibule between two 2 m wall stubs.
    c.box(10.80, 0.3, 11.05, 2.3)
    c.box(14.55, 0.3, 14.80, 2.3)
    # Side entrance (east wall): a 2.5 m wide recess between two 1.5 m stubs.
    c.box(23.8, 12.50, 25.3, 12.75)
    c.box(23.8, 15.25, 25.3, 15.50)
    # Corridor mouth on the west wall: two 3 m stubs frame a 2.5 m wide dead-end corridor.
    c.box(0.3, 7.00, 3.3, 7.25)
    c.box(0.3, 9.75, 3.3, 10.00)
    # Stair and lift core in the north-west corner, with a lift alcove (2.6 x 1.6 m).
    c.box(0.3, 15.0, 5.0, 20.3)
    c.box(1.2, 14.9, 3.8, 16.6, value=False)
    # Reception desk (L-shaped) in front of the north wall, open behind at its west end.
    c.box(11.0, 16.6, 15.0, 17.3)
    c.box(14.3, 17.3, 15.0, 18.6)
    # Pillars: a row of 0.6 m square pillars and a row of 0.7 m round pillars.
    for x in (6.5, 12.8, 19.1):
        c.square(x, 6.0, 0.6)
        c.circle(x, 11.5, 0.35)
    # Free-standing notice wall (3 m x 0.2 m) in the east half.
    c.box(20.5, 4.0, 20.7, 7.0)
    # Bench against the south wall and a round planter in the south-east corner.
    c.box(3.0, 0.3, 6.0, 0.8)
    c.circle(22.3, 2.4, 0.6)
    return c


def lab():
    """Laboratory floor: rooms off a 2 m corridor, desks, 1.3-1.4 m doors and aisles.

    20.0 x 15.0 m inside 0.2 m walls. Every door is 1.3 m or wider and every aisle that
    leads somewhere is 1.4 m or wider, so the robot (circumscribed radius 0.45 m) fits
    with a margin (checked by test/pytest/test_worlds.py with 0.5 m inflation).
    """
    c = Canvas(20.4, 15.4)          # 408 x 308 cells
    t = 0.2
    c.outer_walls(t)                # inside: x in [0.2, 20.2], y in [0.2, 15.2]
    # Corridor y in [6.6, 8.6] along the whole floor.
    # South side: rooms A (office) and B (wet lab); the open lab C joins the corridor.
    c.box(0.2, 6.4, 13.2, 6.6)      # corridor wall, south
    c.box(2.5, 6.3, 3.8, 6.7, value=False)      # door A (1.3 m)
    c.box(9.0, 6.3, 10.3, 6.7, value=False)     # door B (1.3 m)
    c.box(6.4, 0.2, 6.6, 6.4)       # wall A | B
    c.box(13.0, 0.2, 13.2, 6.6)     # wall B | C
    c.box(12.9, 2.0, 13.3, 3.3, value=False)    # door B - C (1.3 m)
    # North side: rooms D (meeting), E (desk office), F (workshop).
    c.box(0.2, 8.6, 20.2, 8.8)      # corridor wall, north
    c.box(2.0, 8.5, 3.3, 8.9, value=False)      # door D (1.3 m)
    c.box(7.0, 8.5, 8.4, 8.9, value=False)      # door E west (1.4 m)
    c.box(11.5, 8.5, 12.9, 8.9, value=False)    # door E east (1.4 m)
    c.box(16.5, 8.5, 17.8, 8.9, value=False)    # door F (1.3 m)
    c.box(5.8, 8.8, 6.0, 15.2)      # wall D | E
    c.box(5.7, 12.5, 6.1, 13.8, value=False)    # door D - E (1.3 m)
    c.box(14.0, 8.8, 14.2, 15.2)    # wall E | F
    # Room A (office): two desks on the west wall, one on the south wall, a table.
    c.box(0.2, 1.0, 1.0, 2.6)
    c.box(0.2, 3.6, 1.0, 5.2)
    c.box(4.0, 0.2, 5.6, 1.0)
    c.box(2.6, 2.4, 4.6, 3.6)
    # Room B (wet lab): two 3.4 m benches, 1.4 m aisles.
    c.box(8.2, 1.6, 11.6, 2.4)
    c.box(8.2, 3.8, 11.6, 4.6)
    # Open lab C: two desk islands, a long bench and a cabinet on the east wall.
    c.box(14.6, 1.4, 16.2, 3.0)
    c.box(17.6, 1.4, 18.8, 3.0)
    c.box(14.6, 4.4, 18.2, 5.2)
    c.box(19.6, 4.0, 20.2, 6.0)
    # Room D (meeting): a big table.
    c.box(1.6, 10.6, 4.4, 13.2)
    # Room E (office): a full desk row and a split one.
    c.box(7.4, 10.4, 12.6, 11.2)
    c.box(7.4, 12.6, 9.4, 13.4)
    c.box(10.8, 12.6, 12.6, 13.4)
    # Room F (workshop): a machine, a round tank, a workbench on the north wall.
    c.box(15.6, 10.4, 17.0, 11.8)
    c.circle(18.8, 12.4, 0.5)
    c.box(15.0, 14.4, 18.0, 15.2)
    return c


MAPS = {"foyer": foyer, "lab": lab}


def write_pgm(path, img, comment):
    h, w = img.shape
    with open(path, "wb") as f:
        f.write(b"P5\n# " + comment.encode("ascii") + b"\n")
        f.write(("%d %d\n255\n" % (w, h)).encode("ascii"))
        f.write(img.tobytes())


def write_map(name, canvas, out_dir):
    img = canvas.image()
    pgm = os.path.join(out_dir, name + ".pgm")
    write_pgm(pgm, img, "deep_local_nav %s map, generated by dln/worlds/make_maps.py" % name)
    yml = os.path.join(out_dir, name + ".yaml")
    with open(yml, "w") as f:
        f.write("# %s map (%.2f x %.2f m, %d x %d cells), generated by dln/worlds/make_maps.py\n"
                % (name, canvas.w * RES, canvas.h * RES, canvas.w, canvas.h))
        f.write("# origin: world position of the lower-left corner of the image\n")
        f.write("image: %s.pgm\n" % name)
        f.write("mode: trinary\n")
        f.write("resolution: %.2f\n" % RES)
        f.write("origin: [0.0, 0.0, 0.0]\n")
        f.write("negate: 0\n")
        f.write("occupied_thresh: 0.65\n")
        f.write("free_thresh: 0.196\n")
    return yml, pgm


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(REPO, "worlds", "maps"), help="output folder")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for name, build in MAPS.items():
        canvas = build()
        yml, pgm = write_map(name, canvas, args.out)
        free = 100.0 * (1.0 - canvas.occ.mean())
        print("%s: %d x %d cells (%.2f x %.2f m), %.0f%% free -> %s"
              % (name, canvas.w, canvas.h, canvas.w * RES, canvas.h * RES, free, yml))


if __name__ == "__main__":
    main()
