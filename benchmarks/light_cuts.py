"""How far can an error-bounded light tree go? The smallest light cuts an oracle finds.

    python benchmarks/light_cuts.py [--counts 100,1000] [--pixels 300] [--size 320x180]

Every burner light reaches the whole valley, so a fragment sums every light. A light tree (a
binary tree over the frame's lights, each node a representative light: the node's summed colour
at its intensity-weighted centroid, one per colour channel so that the first-order error cancels)
lets a fragment sum a cut of it instead. This measures the best such a cut can do while the
picture stays within half an 8-bit step of the exact sum, by cheating: per sampled pixel it knows
every light's true contribution (diffuse, from the frame's own positions, normals and albedos
read back from the GPU) and refines greedily, node with the largest true error first, until the
errors' sum is under half a step at that pixel's brightness (`pixel`) or where the display curve
is steepest (`dark`, a budget that holds whatever the pixel shows). A method that must bound its
error conservatively (for every point of a cluster, every normal, the specular lobe) needs larger
cuts than these.
Prints, per balloon count and budget, the cut's median, mean and 90th percentile over the pixels.

`--cells`: a practical light tree instead of the oracle. The lit pixels of a frame's
G-buffer are grouped by world cells (cubes of 4 and 8 units); each cell sums a cut of the tree
chosen for the whole cell, a node standing for its lights (per-channel representatives, three
evaluations) where it holds more than three and its radius R is at most theta times its gap to
the cell, every other light summed exactly; the full Phong terms of each kind of surface. Prints
the evaluations per pixel and the error in 8-bit steps against the exact sum (to first order:
the error times the display curve's slope at the pixel's shown value, haze ignored, so an upper
estimate), per kind of surface.

The budget this is held to is relative, the loosest that holds for any pixel: the display curve
has x * d(display)/dx <= 0.286 everywhere (ACES then sRGB, any exposure), so an error of a
fraction e of the lights' own sum, which is at most the pixel's radiance, moves the pixel by at
most 255 * 0.286 * e = 73 e steps: half a step is e = 0.7%.
"""

from __future__ import annotations

import argparse
import heapq
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.run import scene_at  # noqa: E402
from renderer.frame.exposure import exposure as metered_exposure  # noqa: E402
from renderer.frame.state import frame_state  # noqa: E402
from renderer.frame.surfaces import SURFACE_LIST, surface_index  # noqa: E402
from renderer.frame.tonemap import STEP, display, srgb_to_linear, steepest_slope  # noqa: E402
from renderer.gl.context import create_context  # noqa: E402
from renderer.gl.renderer import _FLIP_Y, Renderer  # noqa: E402


def surface(ctx, scene, t: float):
    """Per pixel: world position, normal, linear albedo, displayed beauty value; and the state."""
    w, h = scene.output.width, scene.output.height
    state = frame_state(scene, t, 0)
    images = {}
    for name in ("beauty", "normals", "albedo"):
        renderer = Renderer(ctx, scene, name)
        images[name] = renderer.render(state)[..., :3].reshape(-1, 3) / 255.0
        if name == "normals":
            raw = renderer.canvas.resolved.read(components=1, attachment=-1, dtype="f4")
            depth = np.frombuffer(raw, "f4")
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, (ys + 0.5) / h * 2 - 1], -1).reshape(-1, 2)
    clip = np.c_[ndc, depth * 2 - 1, np.ones(len(depth))]
    world = clip @ np.linalg.inv(_FLIP_Y @ state.camera.projection @ state.camera.view).T
    normals = images["normals"] * 2 - 1
    normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
    albedo = srgb_to_linear(images["albedo"])
    return world[:, :3] / world[:, 3:], normals, albedo, images["beauty"], depth < 1.0, state


def display_slope(shown: np.ndarray, exposure: float) -> np.ndarray:
    """d display / d radiance at the radiance that displays as `shown` (bisection, then a
    forward difference)."""
    lo, hi = np.zeros_like(shown), np.full_like(shown, 50.0)
    target = np.clip(shown, 0.0, 0.999)
    for _ in range(50):
        mid = (lo + hi) / 2
        above = display(mid, exposure) > target
        lo, hi = np.where(above, lo, mid), np.where(above, mid, hi)
    x = (lo + hi) / 2
    dx = 0.01 * x + 1e-5
    return (display(x + dx, exposure) - display(x, exposure)) / dx


def build_tree(positions: np.ndarray):
    """Median splits along the widest axis: (order, nodes) with each node (lo, hi, kids) a range
    of `order`."""
    order, nodes = [], []

    def split(ids: np.ndarray) -> int:
        index = len(nodes)
        nodes.append(None)
        if len(ids) == 1:
            nodes[index] = (len(order), len(order) + 1, ())
            order.append(int(ids[0]))
            return index
        axis = np.argmax(np.ptp(positions[ids], axis=0))
        ids = ids[np.argsort(positions[ids, axis], kind="stable")]
        start = len(order)
        kids = (split(ids[: len(ids) // 2]), split(ids[len(ids) // 2 :]))
        nodes[index] = (start, len(order), kids)
        return index

    split(np.arange(len(positions)))
    return np.array(order), nodes


def cut_sizes(ctx, count: int, size, pixels: int, t: float = 4.0) -> dict[str, np.ndarray]:
    scene = scene_at(size, f"balloons.count={count}")
    world, normals, albedo, shown, covered, state = surface(ctx, scene, t)
    order, nodes = build_tree(state.light_position)
    pos = state.light_position[order]
    color = (srgb_to_linear(state.light_color) * state.light_intensity[:, None])[order]
    inv_r2 = 1.0 / state.light_range[order] ** 2
    inv_f2 = 1.0 / scene.balloons.light.falloff**2
    # Per node and channel: summed colour, centroid, and the window's polynomial terms (the sum of
    # c·(1 - d⁴/R⁴)² at one distance d is C - 2d⁴·Σc/R⁴ + d⁸·Σc/R⁸ while d is inside every range).
    prefix = lambda v: np.concatenate([np.zeros((1, *v.shape[1:])), np.cumsum(v, 0)])  # noqa: E731
    sums = [prefix(color), prefix(color[:, :, None] * pos[:, None, :])]
    sums += [prefix(color * inv_r2[:, None] ** 2), prefix(color * inv_r2[:, None] ** 4)]
    rng = np.random.default_rng(1)
    sample = rng.choice(np.flatnonzero(covered), pixels, replace=False)
    exposure = metered_exposure(scene)
    pixel = 0.5 * STEP / display_slope(shown[sample], exposure)
    budgets = {"pixel": pixel, "dark": np.full_like(pixel, 0.5 * STEP / steepest_slope(exposure))}
    result = {name: [] for name in budgets}

    def error(node: int, P: np.ndarray, N: np.ndarray, A: np.ndarray, exact) -> np.ndarray:
        """|the node's lights - its representatives| at P (per channel, diffuse, albedo A)."""
        lo, hi, kids = nodes[node]
        if not kids:
            return np.zeros(3)
        c, moment, k4, k8 = (s[hi] - s[lo] for s in sums)
        centroid = moment / np.maximum(c, 1e-12)[:, None]  # (channel, xyz)
        ray = centroid - P
        d2 = np.einsum("ij,ij->i", ray, ray)
        cos = np.maximum(ray @ N, 0) / np.sqrt(d2)
        approx = (c - 2 * d2**2 * k4 + d2**4 * k8) * cos / (1 + d2 * inv_f2) * A
        return np.abs(exact[hi] - exact[lo] - approx)

    for k, i in enumerate(sample):
        P, N, A = world[i], normals[i], albedo[i]
        ray = pos - P
        d2 = np.einsum("ij,ij->i", ray, ray)
        window = np.clip(1 - (d2 * inv_r2) ** 2, 0, 1) ** 2
        cos = np.maximum(ray @ N, 0) / np.sqrt(d2)
        exact = prefix(color * (window * cos / (1 + d2 * inv_f2))[:, None] * A)
        for name, allowed in budgets.items():
            # A heap of (-worst channel's error / budget, node); the errors' sum kept alongside.
            first = error(0, P, N, A, exact)
            cut, total = [(-float(np.max(first / allowed[k])), 0, first)], first.copy()
            while np.any(total > allowed[k] * (1 + 1e-9)):
                _, worst, err = heapq.heappop(cut)
                total -= err
                for kid in nodes[worst][2]:
                    e = error(kid, P, N, A, exact)
                    total += e
                    heapq.heappush(cut, (-float(np.max(e / allowed[k])), kid, e))
            result[name].append(len(cut))
    return {name: np.array(v) for name, v in result.items()}


def gbuffer_surface(ctx, scene, t: float):
    """The lit pixels of the frame's own G-buffer (deferred path): world position, normal,
    linear albedo, kind of surface, displayed beauty value; and the state."""
    w, h = scene.output.width, scene.output.height
    state = frame_state(scene, t, 0)
    renderer = Renderer(ctx, scene)
    shown = renderer.render(state)[..., :3].reshape(-1, 3) / 255.0  # rows from the top
    g = [np.frombuffer(x.read(), "f4").reshape(h, w, 4)[::-1].reshape(-1, 4)
         for x in renderer.canvas.gbuffer.textures]  # fmt: skip
    kind = g[0][:, 3].round().astype(int)
    lit = kind > 0
    P, N, A = (x[lit, :3].astype(np.float64) for x in g)
    return P, N, A, kind[lit], shown[lit], state


# Each kind's material as the shaders have it: (k_s, shininess), by its G-buffer index
MATERIALS = {surface_index(s): (s.specular, s.shininess) for s in SURFACE_LIST}


def shaded(P, N, V, A, ks, shininess, lights) -> np.ndarray:
    """Σ over lights of Phong's diffuse and specular at each point (glsl/lighting.glsl)."""
    position, color, inv_r2, inv_f2 = lights
    ray = position[None] - P[:, None]
    d2 = np.maximum((ray**2).sum(-1), 1e-8)
    a = np.clip(1 - (d2 * inv_r2[None]) ** 2, 0, 1) ** 2 / (1 + d2 * inv_f2)
    L = ray / np.sqrt(d2)[..., None]
    n_dot_l = (L * N[:, None]).sum(-1)
    r_dot_v = 2 * n_dot_l * (N * V).sum(-1)[:, None] - (L * V[:, None]).sum(-1)
    facing = (n_dot_l > 0) * a
    spec = np.maximum(r_dot_v, 0) ** shininess[:, None]
    return ((facing * n_dot_l) @ color) * A + ks[:, None] * ((facing * spec) @ color)


def cell_cuts(ctx, count: int, size, thetas=(0.05, 0.1, 0.2, 0.3), cells=(4.0, 8.0), t=4.0):
    scene = scene_at(size, f"balloons.count={count}")
    P, N, A, kind, shown, state = gbuffer_surface(ctx, scene, t)
    V = state.camera.position - P
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    ks = np.array([MATERIALS[k][0] for k in kind])
    shininess = np.array([MATERIALS[k][1] for k in kind])
    pos = state.light_position.astype(np.float64)
    color = srgb_to_linear(state.light_color) * state.light_intensity[:, None]
    inv_r2, inv_f2 = 1 / state.light_range**2, 1 / scene.balloons.light.falloff**2
    slope = display_slope(shown, metered_exposure(scene))

    def sums(px, lights):
        return shaded(P[px], N[px], V[px], A[px], ks[px], shininess[px], (*lights, inv_f2))

    exact = np.concatenate(
        [sums(slice(s, s + 2000), (pos, color, inv_r2)) for s in range(0, len(P), 2000)]
    )
    order, nodes = build_tree(pos)
    prefix = lambda v: np.concatenate([np.zeros((1, *v.shape[1:])), np.cumsum(v, 0)])  # noqa: E731
    lo, hi = np.array([n[0] for n in nodes]), np.array([n[1] for n in nodes])
    c, moment, windows = (prefix(v[order]) for v in (color, color[:, :, None] * pos[:, None],
                                                     color * inv_r2[:, None]))  # fmt: skip
    C = c[hi] - c[lo]  # (node, channel)
    mu = (moment[hi] - moment[lo]) / C[:, :, None]  # per channel centroid
    inv_r2_node = (windows[hi] - windows[lo]) / C
    centre = (mu * C[:, :, None]).sum(1) / C.sum(1)[:, None]
    radius = np.array([
        np.linalg.norm(pos[order[a:b]] - centre[k], axis=1).max()
        + np.linalg.norm(mu[k] - centre[k], axis=1).max()
        for k, (a, b) in enumerate(zip(lo, hi, strict=True))
    ])  # fmt: skip
    rows = []
    for cell in cells:
        keys, which = np.unique(np.floor(P / cell).astype(int), axis=0, return_inverse=True)
        for theta in thetas:
            approx, evals = np.zeros_like(P), np.zeros(len(P))
            for k, key in enumerate(keys):
                px = np.flatnonzero(which.ravel() == k)
                box_lo, box_hi = key * cell, key * cell + cell
                stack, leaves, reps = [0], [], []
                while stack:
                    node = stack.pop()
                    gap = np.maximum(np.maximum(box_lo - centre[node], centre[node] - box_hi), 0)
                    d = np.linalg.norm(gap) - radius[node]
                    if hi[node] - lo[node] == 1:
                        leaves.append(order[lo[node]])
                    elif hi[node] - lo[node] > 3 and d > 0 and radius[node] <= theta * d:
                        reps.append(node)
                    else:
                        stack += list(nodes[node][2])
                one = np.eye(3)
                lights = (
                    np.concatenate([pos[leaves], *(mu[n] for n in reps)]),
                    np.concatenate([color[leaves], *(one * C[n][:, None] for n in reps)]),
                    np.concatenate([inv_r2[leaves], *(inv_r2_node[n] for n in reps)]),
                )
                approx[px], evals[px] = sums(px, lights), len(lights[0])
            steps = 255 * np.abs(approx - exact).max(axis=1) * slope.max(axis=1)
            worst = {k: float(steps[kind == k].max()) for k in MATERIALS if (kind == k).any()}
            rows.append((cell, theta, evals.mean(), float(steps.max()), worst))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", default="100,1000")
    parser.add_argument("--pixels", type=int, default=300)
    parser.add_argument("--size", default="320x180")
    parser.add_argument("--cells", action="store_true", help="a practical tree, by world cells")
    args = parser.parse_args()
    size = tuple(map(int, args.size.split("x")))
    ctx = create_context()
    for count in map(int, args.counts.split(",")):
        if args.cells:
            for cell, theta, evals, steps, worst in cell_cuts(ctx, count, size):
                kinds = ", ".join(f"{k} {v:.2f}" for k, v in worst.items())
                head = f"{count} balloons, cells {cell:g}, theta {theta}"
                print(f"{head}: {evals:.0f} evaluations a pixel, max {steps:.2f} steps ({kinds})")
            continue
        for name, cuts in cut_sizes(ctx, count, size, args.pixels).items():
            stats = f"median {np.median(cuts):.0f}, mean {cuts.mean():.1f}"
            print(f"{count} balloons, {name} budget: {stats}, p90 {np.percentile(cuts, 90):.0f}")


if __name__ == "__main__":
    main()
