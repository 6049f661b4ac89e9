"""A mission as a GIF (or MP4 where ffmpeg exists): UAVs with their FoV
footprints and trails, targets filling in black once detected, the chosen UAV's
Xbar (yellow) at the frames where its sets were recorded, and phi(Xbar_k)
beside the map with a cursor at the frame's time."""
import numpy as np
import shapely

from uav_search_agent.model.seeker import SeekerParams, footprint_corners

from .figures import _add, _frame, _obstacles, colour, plt


def frame_steps(data, every):
    return [r["step"] for r in data.records][::max(1, int(every))]


def animate(data, path, uav=1, every=10, fps=8, trail=40, seeker=SeekerParams()):
    """Write the animation to ``path`` (.gif with Pillow, .mp4 with ffmpeg); returns the frame steps."""
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
    steps = frame_steps(data, every)
    by_step = {r["step"]: r for r in data.records}
    t = np.array([r["time"] for r in data.records])
    area = np.array([r["unexplored_area"] for r in data.records])
    fig, (ax, curve) = plt.subplots(1, 2, figsize=(10, 4.6), gridspec_kw={"width_ratios": [1.1, 1]})

    def draw(n):
        k = steps[n]
        ax.clear()
        _obstacles(ax, data.obstacles, facecolor="0.75", edgecolor="0.3")
        sets = data.sets.get(k, {}).get(uav)
        if sets is not None:
            _add(ax, shapely.union_all(sets["unexplored"]), "unexplored", facecolor="gold", edgecolor="none", alpha=0.6)
        detected = data.detected_by(k)
        for tid, x, y in data.targets:
            ax.plot(x, y, "o", mec="k", mfc="k" if tid in detected else "none", ms=5)
        for i, s in sorted(by_step[k].get("uav_states", {}).items()):
            track = data.states(int(i), k)[-trail:]
            ax.plot(track[:, 0], track[:, 1], "-", color=colour(i), lw=1)
            x, y, z, heading = s
            corners = footprint_corners(x, y, z, heading, seeker)
            ax.fill(*np.asarray(corners).T, color=colour(i), alpha=0.2, lw=0)
            ax.plot(x, y, "^", color=colour(i), ms=7)
        _frame(ax, data.region, f"t = {by_step[k]['time']:g} s, detected {len(detected)}/{len(data.targets)}",
               data.search_area)
        curve.clear()
        curve.plot(t, area, color="tab:orange")
        curve.axvline(by_step[k]["time"], color="k", lw=0.8)
        curve.set_xlabel("time (s)")
        curve.set_ylabel("phi(Xbar_k) (m^2)")
        curve.grid(alpha=0.3)

    anim = FuncAnimation(fig, draw, frames=len(steps))
    writer = FFMpegWriter(fps=fps) if str(path).endswith(".mp4") else PillowWriter(fps=fps)
    anim.save(str(path), writer=writer, dpi=80)
    plt.close(fig)
    return steps
