import numpy as np
import pytest
from matplotlib.path import Path

from fisheye_follow.sim.scene_types import Material


def _material_at(ground, points):
    """Material under each point as the painter leaves it (last polygon containing the point wins),
    computed independently of the rasteriser."""
    out = np.full(len(points), int(Material.GRASS))
    for poly, mat in ground.polygons:
        lo, hi = poly.min(0), poly.max(0)
        sel = np.all((points >= lo) & (points <= hi), axis=1)
        if sel.any():
            idx = np.nonzero(sel)[0][Path(poly).contains_points(points[sel])]
            out[idx] = int(mat)
    return out


@pytest.fixture(name="material_at")
def material_at_fixture():
    return _material_at
