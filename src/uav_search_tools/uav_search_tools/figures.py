"""The paper's figures for any mission (matplotlib, no ROS).

map_figure: Fig. 4, the map (obstacles, targets, UAV tracks, the ground hidden
from one UAV, the ground outside a search area X_T hatched) and that UAV's Xbar_{i,k} (yellow) and target sets X_{i,j,k}
(green) at step k. curves_figure: Fig. 5, over R runs the mean and RMS band of
phi(Xbar_k), of the cone groups L** = {1..4} and L* = {5..8}, and of phi(X_k).
Each returns (figure, data): ``data`` holds the arrays drawn, for tests and
for anyone who wants the numbers.
"""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import PathPatch, Rectangle  # noqa: E402
from matplotlib.path import Path  # noqa: E402
import numpy as np  # noqa: E402
import shapely  # noqa: E402

from uav_search_world.visibility import ground_shadows  # noqa: E402

# 16 distinct colours (the 16uav-1km preset): the first 8 are the paper-sized fleets'.
UAV_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive",
               "tab:cyan", "navy", "limegreen", "magenta", "maroon", "teal", "goldenrod", "slateblue")
CURVES = (("unexplored_area", "phi(Xbar_k)", "tab:orange"),
          ("unexplored_area_low_cones", "phi(Xbar_L**,k), cones 1-4", "tab:blue"),
          ("unexplored_area_high_cones", "phi(Xbar_L*,k), cones 5-8", "tab:green"),
          ("target_set_area", "phi(X_k)", "tab:red"))
plt.rcParams["svg.hashsalt"] = "uav-search"          # the same SVG for the same mission


def colour(uav):
    return UAV_COLOURS[(int(uav) - 1) % len(UAV_COLOURS)]


def polygon_patch(geom, **style):
    """One PathPatch for a (Multi)Polygon, holes included; None when empty."""
    verts, codes = [], []
    for poly in shapely.get_parts(geom):
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            verts.extend(xy)
            codes.extend([Path.MOVETO] + [Path.LINETO] * (len(xy) - 2) + [Path.CLOSEPOLY])
    return PathPatch(Path(verts, codes), **style) if verts else None


def _add(ax, geom, gid, **style):
    patch = polygon_patch(geom, **style)
    if patch is not None:
        patch.set_gid(gid)
        ax.add_patch(patch)
    return patch


def _obstacles(ax, obstacles, **style):
    for k, (x0, y0, x1, y1, _) in enumerate(obstacles):
        r = Rectangle((x0, y0), x1 - x0, y1 - y0, **style)
        r.set_gid(f"obstacle{k}")
        ax.add_patch(r)


def _frame(ax, region, title, search_area=""):
    """Axes on the region box; with a search area X_T, the ground outside it hatched."""
    if search_area:
        outside = shapely.box(*region).difference(shapely.from_wkt(search_area))
        _add(ax, outside, "outside_area", facecolor="0.92", edgecolor="0.5", hatch="//", lw=0.8, zorder=0.5)
    ax.set_xlim(region[0], region[2])
    ax.set_ylim(region[1], region[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=10)


def map_figure(data, uav=1, step=None):
    """Fig. 4 for ``uav`` at ``step`` (default: the last step with its sets, else the last step)."""
    if step is None:
        steps = sorted(k for k, per in data.sets.items() if uav in per) or [data.records[-1]["step"]]
        step = steps[-1]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 5.6))
    content = {"step": step, "uav": uav, "obstacles": len(data.obstacles), "tracks": {}, "detected": []}
    state = data.states(uav, step)
    if len(state):
        hidden = ground_shadows(state[-1, :3], data.obstacles, data.region)
        _add(left, hidden, "occluded", facecolor="0.45", edgecolor="none", alpha=0.6)
        content["occluded_area"] = hidden.area
    _obstacles(left, data.obstacles, facecolor="0.75", edgecolor="0.3")
    for i in data.uav_ids():
        track = data.states(i, step)
        if len(track):
            left.plot(track[:, 0], track[:, 1], "-", color=colour(i), lw=1.0, gid=f"track{i}")
            left.plot(track[-1, 0], track[-1, 1], "^", color=colour(i), ms=9, label=f"UAV {i}")
            content["tracks"][i] = track
    detected = data.detected_by(step)
    target_ms = 6 if data.region[2] - data.region[0] <= 300 else 3.5       # 111 targets on 1 km (16uav-1km)
    for tid, x, y in data.targets:
        left.plot(x, y, "o", mec="k", mfc="k" if tid in detected else "none", ms=target_ms)
    content["detected"] = sorted(detected)
    left.legend(loc="upper right", fontsize=8 if len(content["tracks"]) <= 8 else 6,
                ncol=1 if len(content["tracks"]) <= 8 else 2)
    _frame(left, data.region, f"map at step {step} (t = {step * _period(data):g} s); hidden from UAV {uav}: dark",
           data.search_area)
    right_sets = data.sets.get(step, {}).get(uav)
    _obstacles(right, data.obstacles, facecolor="none", edgecolor="0.4")
    if right_sets is not None:
        xbar = shapely.union_all(right_sets["unexplored"])
        _add(right, xbar, "unexplored", facecolor="gold", edgecolor="darkgoldenrod", lw=0.5, alpha=0.8)
        for j, g in sorted(right_sets["targets"].items()):      # a few m wide: a thick edge shows them
            _add(right, g, f"target_set{j}", facecolor="limegreen", edgecolor="darkgreen", lw=2.0)
        content["unexplored_area"] = xbar.area
        content["target_sets"] = sorted(right_sets["targets"])
    for tid, x, y in data.targets:
        right.plot(x, y, ".", color="k", ms=3)
    _frame(right, data.region, f"UAV {uav}: Xbar (yellow), target sets (green)"
           + ("" if right_sets is not None else " - sets not recorded at this step"), data.search_area)
    fig.tight_layout()
    return fig, content


def _period(data):
    """T from the records' times (0.5 s, the paper's, for a one-step mission)."""
    r = data.records[:2]
    return (r[1]["time"] - r[0]["time"]) if len(r) == 2 else 0.5


def curve_stats(runs, key):
    """(time, mean, rms) of ``key`` over runs (lists of per-step records), on the
    steps every run has. RMS: root-mean-square deviation from the mean (Fig. 5)."""
    n = min(len(r) for r in runs)
    values = np.array([[rec[key] for rec in r[:n]] for r in runs], dtype=float)
    mean = values.mean(axis=0)
    return (np.array([rec["time"] for rec in runs[0][:n]]), mean,
            np.sqrt(((values - mean) ** 2).mean(axis=0)))


def curves_figure(runs, baseline=None, labels=("SM-MPC", "lawnmower"), groups=None):
    """Fig. 5 over ``runs``; with ``baseline`` runs, the same curves beside it;
    ``groups`` [(label, runs)]: one panel per group (every planner) instead."""
    if groups is None:
        groups = [(labels[0], runs)] + ([(labels[1], baseline)] if baseline else [])
    cols = min(4, len(groups))
    rows = -(-len(groups) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 4.6 * rows), sharey=True, squeeze=False)
    for ax in axes.ravel()[len(groups):]:
        ax.set_visible(False)
    data = {}
    for ax, (name, group) in zip(axes.ravel(), groups):
        data[name] = {}
        for key, label, c in CURVES:
            t, mean, rms = curve_stats(group, key)
            ax.plot(t, mean, color=c, label=label, gid=f"{name}:{key}")
            if key == "unexplored_area":
                ax.fill_between(t, mean - rms, mean + rms, color=c, alpha=0.25, lw=0)
            data[name][key] = {"time": t, "mean": mean, "rms": rms}
        ax.set_title(f"{name}: mean over {len(group)} run(s); band: RMS of phi(Xbar_k)", fontsize=10)
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("area (m^2)")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    return fig, data


def save(fig, stem, formats=("png", "svg")):
    """Write ``stem``.png and ``stem``.svg; returns the paths."""
    paths = []
    for fmt in formats:
        paths.append(f"{stem}.{fmt}")
        fig.savefig(paths[-1], dpi=110, metadata={"Date": None} if fmt == "svg" else None)
    plt.close(fig)
    return paths
