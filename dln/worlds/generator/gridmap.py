"""A map_server map as a grid: free cells, clearance to walls, the main free region."""
import functools
import math
import os

import cv2
import numpy as np
import yaml

from dln.worlds.generator.constants import INFLATION, MAPS_DIR, START_WALL_CLEARANCE
from dln.worlds.generator.errors import ScenarioError


class GridMap:
    """A map_server map as a grid: occ[iy, ix] with iy = 0 at the bottom (lowest y)."""

    def __init__(self, yaml_path):
        with open(yaml_path) as f:
            meta = yaml.safe_load(f)
        for key in ("image", "resolution", "origin", "free_thresh"):
            if not isinstance(meta, dict) or key not in meta:
                raise ScenarioError("%s: %s: missing (not a map_server map YAML?)" % (yaml_path, key))
        self.name = os.path.splitext(os.path.basename(yaml_path))[0]
        self.yaml_path = yaml_path
        self.res = float(meta["resolution"])
        self.origin = (float(meta["origin"][0]), float(meta["origin"][1]))
        img_path = os.path.join(os.path.dirname(yaml_path), meta["image"])
        img = cv2.imread(img_path, cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ScenarioError("%s: cannot read map image %s" % (yaml_path, img_path))
        if img.ndim == 3:
            img = img[:, :, :3].mean(axis=2)
        p = (255.0 - img.astype(np.float64)) / 255.0
        if int(meta.get("negate", 0)):
            p = 1.0 - p
        free = p < float(meta["free_thresh"])
        if not free.any():   # nothing could start or end anywhere on it
            raise ScenarioError("%s: no free cell: every pixel of %s is occupied or unknown (free_thresh %g, negate %d)"
                                % (yaml_path, meta["image"], float(meta["free_thresh"]), int(meta.get("negate", 0))))
        self.image = img
        self._derive(np.flipud(free).copy())        # unknown and occupied are not free

    @classmethod
    def from_free(cls, free, res, name="grid"):
        """The grid of a map not (yet) written: free[iy, ix] (iy = 0 at the bottom), origin
        (0, 0); the same fields as a map_server map of those cells read back from its files."""
        self = cls.__new__(cls)
        self.name, self.yaml_path = name, None
        self.res, self.origin = float(res), (0.0, 0.0)
        self.image = np.flipud(np.where(free, 254, 0).astype(np.uint8))
        self._derive(np.asarray(free, dtype=bool).copy())
        return self

    def _derive(self, free):
        """Clearance, the robot's free space, its main region and the start/goal cells."""
        self.free = free
        self.occ = ~self.free
        self.h, self.w = self.free.shape
        self.width_m, self.height_m = self.w * self.res, self.h * self.res
        # clearance: distance (m) from a cell centre to the nearest non-free cell's edge
        d = cv2.distanceTransform(self.free.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        self.clearance = np.maximum(d - 0.5, 0.0) * self.res
        self.robot_free = self.clearance >= INFLATION
        n, labels = cv2.connectedComponents(self.robot_free.astype(np.uint8), connectivity=4)
        counts = np.bincount(labels.ravel(), minlength=n)
        counts[0] = 0
        self.main = labels == int(np.argmax(counts))
        cand = self.main & (self.clearance >= START_WALL_CLEARANCE)
        iy, ix = np.nonzero(cand)
        keep = (ix % 2 == 0) & (iy % 2 == 0)            # every other cell: 0.1 m lattice
        self.candidates = np.stack([ix[keep], iy[keep]], axis=1)  # start/goal cells

    def cell(self, x, y):
        return (int(math.floor((x - self.origin[0]) / self.res)),
                int(math.floor((y - self.origin[1]) / self.res)))

    def cells(self, pts):
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        ix = np.floor((pts[:, 0] - self.origin[0]) / self.res).astype(np.int64)
        iy = np.floor((pts[:, 1] - self.origin[1]) / self.res).astype(np.int64)
        np.minimum(np.maximum(ix, 0, out=ix), self.w - 1, out=ix)
        np.minimum(np.maximum(iy, 0, out=iy), self.h - 1, out=iy)
        return ix, iy

    def center(self, ix, iy):
        return (self.origin[0] + (ix + 0.5) * self.res, self.origin[1] + (iy + 0.5) * self.res)

    def inside(self, x, y):
        ix, iy = self.cell(x, y)
        return 0 <= ix < self.w and 0 <= iy < self.h

    def clearance_at(self, pts):
        ix, iy = self.cells(pts)
        return self.clearance[iy, ix]

    def cell_centers(self, x0, y0, x1, y1):
        """Index window and cell-centre coordinates covering [x0, x1] x [y0, y1]."""
        ix0, iy0 = self.cell(x0, y0)
        ix1, iy1 = self.cell(x1, y1)
        ix0, iy0 = max(ix0, 0), max(iy0, 0)
        ix1, iy1 = min(ix1, self.w - 1), min(iy1, self.h - 1)
        xs = self.origin[0] + (np.arange(ix0, ix1 + 1) + 0.5) * self.res
        ys = self.origin[1] + (np.arange(iy0, iy1 + 1) + 0.5) * self.res
        return (slice(iy0, iy1 + 1), slice(ix0, ix1 + 1)), xs, ys


@functools.lru_cache(maxsize=None)
def load_map(name):
    path = name if name.endswith(".yaml") else os.path.join(MAPS_DIR, name + ".yaml")
    if not os.path.isfile(path):
        raise ScenarioError("%s: map not found" % path)
    return GridMap(path)
