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


# Doors of the office, (name, x0, y0, x1, y1): the opening cut through a 0.2 m wall; the
# longer side is its clear width. Every one is 1.1 m or wider (1.05 m is the narrowest the
# robot's centre can pass with the generator's 0.5 m inflation at 0.05 m cells), so each
# is a route (checked by test/pytest/test_worlds.py).
OFFICE_DOORS = [
    ("W1", 5.0, 5.0, 5.2, 6.2),         # open-plan office W <-> west corridor (1.2 m)
    ("W2", 5.0, 9.8, 5.2, 11.0),        # open-plan office W <-> west corridor (1.2 m)
    ("S1", 7.8, 4.2, 8.9, 4.4),         # office S1 (1.1 m)
    ("S1-S2", 9.8, 2.4, 10.0, 3.5),     # office S1 <-> kitchen S2 (1.1 m)
    ("S2", 11.6, 4.2, 12.8, 4.4),       # kitchen S2 (1.2 m)
    ("S3", 15.4, 4.2, 16.5, 4.4),       # office S3 (1.1 m)
    ("N1a", 6.0, 12.0, 7.8, 12.2),      # seminar room N1, double door (1.8 m)
    ("N1b", 9.4, 12.0, 10.6, 12.2),     # seminar room N1 (1.2 m)
    ("N2", 12.6, 12.0, 13.7, 12.2),     # office N2 (1.1 m)
    ("N3", 17.2, 12.0, 18.3, 12.2),     # print and store room N3 (1.1 m)
    ("N3-M", 19.2, 14.0, 19.4, 15.1),   # N3 <-> meeting room M (1.1 m)
    ("M", 20.0, 11.0, 21.2, 11.2),      # lobby L <-> meeting room M (1.2 m)
    ("L", 19.2, 6.6, 19.4, 9.6),        # lobby L <-> east corridor, open (3.0 m)
]


def office():
    """Office floor: a 1.8 m ring corridor around two service cores, rooms on all sides.

    24.0 x 16.0 m inside 0.2 m walls. The corridor rings the cores (lifts, stairs, WCs;
    a 1.6 m passage between them, a lift lobby recess) and has a water cooler; west of it an
    open-plan office W (desk rows and islands), south an office S1, a kitchen S2 and an
    office S3, north a seminar room N1, an office N2 and a print and store room N3, east
    a lobby L (reception desk, sofas, a column, a planter) open to the corridor and a
    meeting room M. Doors (OFFICE_DOORS) are 1.1-1.2 m, one 1.8 m double door; aisles
    that lead somewhere are 1.1 m or wider.
    """
    c = Canvas(24.4, 16.4)          # 488 x 328 cells
    t = 0.2
    c.outer_walls(t)                # inside: x in [0.2, 24.2], y in [0.2, 16.2]
    # Ring corridor: x in [5.2, 19.2], y in [4.4, 12.0] around the cores.
    c.box(5.0, 0.2, 5.2, 16.2)      # wall W | corridor and rooms
    c.box(19.2, 0.2, 19.4, 16.2)    # wall corridor and rooms | L, M
    c.box(5.2, 4.2, 19.2, 4.4)      # corridor wall, south
    c.box(5.2, 12.0, 19.2, 12.2)    # corridor wall, north
    c.box(7.0, 6.2, 11.4, 10.2)     # core A (lifts, stairs)
    c.box(13.0, 6.2, 17.4, 10.2)    # core B (WCs, shafts)
    c.box(8.2, 9.0, 10.6, 10.2, value=False)    # lift lobby recess, open to the north
    c.box(9.8, 0.2, 10.0, 4.2)      # wall S1 | S2
    c.box(14.4, 0.2, 14.6, 4.2)     # wall S2 | S3
    c.box(11.0, 12.2, 11.2, 16.2)   # wall N1 | N2
    c.box(15.0, 12.2, 15.2, 16.2)   # wall N2 | N3
    c.box(19.4, 11.0, 24.2, 11.2)   # wall L | M
    for _name, x0, y0, x1, y1 in OFFICE_DOORS:
        if x1 - x0 > y1 - y0:       # in a wall along x: cut 0.1 m beyond it on both sides
            c.box(x0, y0 - 0.1, x1, y1 + 0.1, value=False)
        else:
            c.box(x0 - 0.1, y0, x1 + 0.1, y1, value=False)
    c.box(17.4, 8.6, 17.8, 9.0)     # water cooler in the east corridor (1.4 m left)
    # Open-plan office W: desk rows on the west wall, three double-desk islands, cabinets.
    for y0, y1 in ((0.8, 3.2), (4.2, 6.6), (8.0, 10.4), (12.4, 14.8)):
        c.box(0.2, y0, 1.0, y1)
    for y0, y1 in ((1.4, 3.8), (6.8, 9.0), (12.0, 14.4)):
        c.box(2.2, y0, 3.6, y1)
    c.box(2.0, 15.6, 4.4, 16.2)
    # Office S1: two desks, a cabinet, a round table.
    c.box(5.6, 0.2, 7.6, 1.0)
    c.box(5.2, 2.2, 6.0, 3.8)
    c.box(8.4, 0.2, 9.8, 0.8)
    c.circle(7.8, 2.3, 0.45)
    # Kitchen S2: an L-shaped counter, a fridge, a round table.
    c.box(10.0, 0.2, 14.4, 0.8)
    c.box(13.8, 0.8, 14.4, 2.6)
    c.box(13.7, 3.4, 14.4, 4.2)
    c.circle(11.6, 2.2, 0.4)
    # Office S3: an L-shaped desk, a desk on the west wall, a round table.
    c.box(17.0, 0.2, 19.2, 1.0)
    c.box(18.4, 1.0, 19.2, 3.0)
    c.box(14.6, 0.6, 15.4, 2.6)
    c.circle(17.0, 2.6, 0.5)
    # Seminar room N1: a conference table and a lectern.
    c.box(6.6, 13.6, 9.6, 14.8)
    c.box(10.2, 15.2, 10.8, 15.8)
    # Office N2: a desk on the north wall, one on the east wall, a shelf on the west wall.
    c.box(11.2, 15.4, 13.2, 16.2)
    c.box(14.2, 13.0, 15.0, 15.0)
    c.box(11.2, 12.2, 11.6, 14.6)
    # Print and store room N3: wall shelving, a free-standing shelf, a printer.
    c.box(15.2, 12.6, 15.8, 16.2)
    c.box(16.9, 13.4, 17.3, 16.2)
    c.box(18.2, 15.4, 19.2, 16.2)
    # Meeting room M: a table.
    c.box(20.8, 12.8, 22.8, 14.6)
    # Lobby L: reception desk, sofas on the east and south walls, coffee table, column, planter.
    c.box(21.8, 7.6, 23.6, 8.3)
    c.box(23.4, 2.0, 24.2, 4.4)
    c.box(21.0, 0.2, 23.0, 0.9)
    c.circle(21.8, 3.2, 0.4)
    c.circle(22.4, 5.4, 0.3)
    c.circle(23.6, 10.4, 0.4)
    return c


# The plaza holds the UCY zara01 recording (test/data/crowds_zara01.txt, about 15.6 x 12.8 m)
# shifted by PLAZA_OFFSET: its pedestrians walk x in [2.16, 17.78], y in [2.33, 15.09], about
# 2 m from every wall. Benches and planters stand only in that margin, where nobody walks.
PLAZA_OFFSET = (2.3, 2.7)   # m, added to the recording's (x, y)


def plaza():
    """Open pedestrian plaza for the recorded crowds: 19.6 x 17.0 m inside 0.2 m walls.

    The recording's pedestrians cross it east-west (a pavement in front of a shop in the
    original video, whose door was near the north-east); a bench stands against the west and
    the east wall and a round planter in each corner, all in the 2 m margin round the walked
    area. The robot's starts and goals lie in the south and north margins
    (dln/worlds/crowds).
    """
    c = Canvas(20.0, 17.4)          # 400 x 348 cells
    t = 0.2
    c.outer_walls(t)                # inside: x in [0.2, 19.8], y in [0.2, 17.2]
    c.box(0.2, 6.5, 0.8, 10.5)      # bench, west wall
    c.box(19.2, 6.5, 19.8, 10.5)    # bench, east wall
    for x, y in ((1.2, 1.2), (18.8, 1.2), (1.2, 16.2), (18.8, 16.2)):
        c.circle(x, y, 0.5)         # planters
    return c


MAPS = {"foyer": foyer, "lab": lab, "office": office, "plaza": plaza}
DOORS = {"office": OFFICE_DOORS}


def write_pgm(path, img, comment):
    h, w = img.shape
    with open(path, "wb") as f:
        f.write(b"P5\n# " + comment.encode("ascii") + b"\n")
        f.write(("%d %d\n255\n" % (w, h)).encode("ascii"))
        f.write(img.tobytes())


def write_map(name, canvas, out_dir, source="dln/worlds/make_maps.py"):
    """<out_dir>/<name>.pgm and .yaml of the canvas; `source` names the code that drew it."""
    img = canvas.image()
    pgm = os.path.join(out_dir, name + ".pgm")
    write_pgm(pgm, img, "deep_local_nav %s map, generated by %s" % (name, source))
    yml = os.path.join(out_dir, name + ".yaml")
    with open(yml, "w") as f:
        f.write("# %s map (%.2f x %.2f m, %d x %d cells), generated by %s\n"
                % (name, canvas.w * RES, canvas.h * RES, canvas.w, canvas.h, source))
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
