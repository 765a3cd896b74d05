"""Which fairy chimneys can shadow which from the sun (numpy), once per scene: the chimneys take
the sun from each other by the same closed form as they take it from the land (each a column,
glsl/column_shadow.glsl), evaluated where a chimney's surface is (glsl/chimney_shadows.glsl).

A chimney's fragments loop over its own list: the few whose shadow can reach it at this sun
(most have none), not all of them; the list is found here by bounds on the column's form, so
that it leaves out only chimneys that hide none of the disc from any point of the chimney."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from renderer.frame.chimneys import Chimneys

# Each kind's mean radius over its height, of the foot's (chimneys.KINDS: the cone's taper, the
# column's COLUMN and CAP, the mushroom's slender stem and broad cap; glsl/chimney.vert).
SILHOUETTE = np.array([0.9, 0.75, 0.55])
TOP = 1.0  # its top, of its height: the cap's rim is at 0.9, its dome at 1.13
# Each kind's widest radius, of the foot's (glsl/chimney.vert): the cone at its sunk foot
# (CONE_FOOT), the column's foot, the mushroom's cap (1.4 times the cap's 0.9 rim).
WIDEST = np.array([1.8, 1.0, 1.26])


def columns(chimneys: Chimneys) -> np.ndarray:
    """Each chimney as the column its shadow is cast by: rows of (x, z, top y, radius)."""
    c = chimneys
    return np.column_stack(
        [c.base[:, 0], c.base[:, 2], c.base[:, 1] + TOP * c.height, SILHOUETTE[c.kinds] * c.foot]
    ).astype(np.float32)


@dataclass(frozen=True)
class Casters:
    spans: np.ndarray  # (n, 2): per chimney, its first row in `rows` and how many
    rows: np.ndarray  # (m, 4) float32: the casters' columns (x, z, top y, radius), list by list


def casters(chimneys: Chimneys, towards_sun: np.ndarray, radius: float) -> Casters:
    """Per chimney, the others whose column hides some of the sun's disc (angular `radius`)
    from some point of it: one towards the sun from it, within the disc's spread of its width
    sideways, and whose top, seen from its sunk foot at their nearest, is above the disc's
    lower edge."""
    cols = columns(chimneys).astype(np.float64)
    n = len(cols)
    level = float(np.hypot(towards_sun[0], towards_sun[2]))
    if n == 0 or level < 1e-9:  # none, or the sun overhead: a column's shadow is its foot
        return Casters(np.zeros((n, 2)), np.zeros((0, 4), np.float32))
    towards = np.array([towards_sun[0], towards_sun[2]]) / level
    low = float(np.arctan2(towards_sun[1], level)) - radius  # the disc's lower edge
    spread = np.tan(radius)
    widest = WIDEST[chimneys.kinds] * chimneys.foot  # the one shadowed (rows), each caster (cols)
    rel = cols[None, :, :2] - cols[:, None, :2]  # from each chimney to each caster
    ahead = rel @ towards
    aside = np.abs(rel[..., 1] * towards[0] - rel[..., 0] * towards[1])
    r, top, foot_y = cols[None, :, 3], cols[None, :, 2], chimneys.base[:, None, 1]
    w = widest[:, None]
    farthest = np.maximum(ahead + w, r)
    nearest = np.maximum(ahead - w, r)
    # Sideways: the disc's edge past the column's, tan(atan(r / far) + radius) · far, at most.
    beside = aside - w < (r + farthest * spread) / (1.0 - spread) + 1e-3
    above = (low <= 0.0) | (top - foot_y > nearest * np.tan(max(low, 0.0)))
    can = (ahead + w > r) & beside & above & ~np.eye(n, dtype=bool)
    counts = can.sum(axis=1)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rows = np.concatenate([cols[can[i]] for i in range(n)]).astype(np.float32)
    return Casters(np.column_stack([first, counts]).astype(np.float64), rows.reshape(-1, 4))
