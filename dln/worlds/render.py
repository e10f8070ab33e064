"""Top-down picture of a scenario (matplotlib, Agg backend): map, obstacles (true shapes),
static people by group, walking people with their looping routes, recorded people with their
paths in the episode, the robot's start (with heading) and goal, and the robot's shortest
route around everything static.

    from dln.worlds import render
    render.render_scenario(scenario_dict, "out.png")
"""
import math

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt                     # noqa: E402
from matplotlib import patches                      # noqa: E402
from matplotlib import patheffects                  # noqa: E402
from matplotlib.lines import Line2D                 # noqa: E402
import numpy as np                                  # noqa: E402

from dln.worlds import generator                    # noqa: E402

GROUP_COLORS = ["#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"]
WALK_COLORS = ["#d62728", "#ff7f0e", "#2ca02c", "#1f77b4", "#e6ab02", "#a6761d"]
HALO = [patheffects.withStroke(linewidth=2.5, foreground="white")]


def _box_corners(o):
    cx, cy = o["center"]
    hx, hy = o["size"][0] / 2, o["size"][1] / 2
    c, s = math.cos(o.get("yaw", 0.0)), math.sin(o.get("yaw", 0.0))
    return [(cx + c * u - s * v, cy + s * u + c * v)
            for u, v in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]


def _arrow(ax, a, b, color):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.hypot(*(b - a)) < 0.3:
        return
    m = a + 0.55 * (b - a)
    d = (b - a) / np.hypot(*(b - a)) * 0.25
    ax.annotate("", xy=m + d, xytext=m - d, zorder=6,
                arrowprops=dict(arrowstyle="-|>", color=color, lw=1.2, mutation_scale=13))


RECORDED_COLOR = "#8c564b"


def _draw_recorded(ax, recorded):
    """Recorded people: each one's path in the episode (thin line, an arrow at its end), a disc
    where it stands at t = 0 or a ring where it appears later. Returns how many are there at
    t = 0."""
    at_start = 0
    for p in recorded:
        a = np.asarray(p["trajectory"], dtype=np.float64)
        ax.plot(a[:, 1], a[:, 2], "-", color=RECORDED_COLOR, lw=0.9, alpha=0.55, zorder=4)
        if len(a) >= 2:
            _arrow(ax, a[-2, 1:], a[-1, 1:] + 3.0 * (a[-1, 1:] - a[-2, 1:]), RECORDED_COLOR)
        if a[0, 0] <= 0.0:
            at_start += 1
            ax.add_patch(patches.Circle(a[0, 1:], generator.PERSON_RADIUS, fc=RECORDED_COLOR, ec="black",
                                        lw=0.8, zorder=5))
        else:
            ax.add_patch(patches.Circle(a[0, 1:], 0.12, fc="white", ec=RECORDED_COLOR, lw=1.0, zorder=5))
    return at_start


def render_scenario(scn, out_path, dpi=110, show_route=True, overlay=None, subtitle=None):
    """Draws scenario `scn` (a dict in the scenario schema) to a PNG at out_path.
    overlay(ax), if given, draws more (e.g. an episode's trajectory) before saving."""
    grid = generator.load_map(scn["map"])
    W, H = grid.width_m, grid.height_m
    ox, oy = grid.origin
    fig_w = 10.0
    fig, ax = plt.subplots(figsize=(fig_w, fig_w * H / W * 0.92 + 0.9), dpi=dpi)
    shade = np.where(np.flipud(grid.free), 250, 55).astype(np.uint8)
    ax.imshow(shade, cmap="gray", vmin=0, vmax=255, origin="upper",
              extent=[ox, ox + W, oy, oy + H], interpolation="nearest", zorder=0)

    if show_route:
        route = generator.robot_route(scn)
        if route is not None:
            ax.plot(route[:, 0], route[:, 1], ":", color="#4a90d9", lw=1.6, zorder=2)

    for o in scn.get("obstacles", []) or []:
        if o["type"] == "box":
            ax.add_patch(patches.Polygon(_box_corners(o), closed=True, fc="#f2a541",
                                         ec="#7a4a00", lw=1.0, zorder=3))
        else:
            ax.add_patch(patches.Circle(o["center"], o["radius"], fc="#f2a541",
                                        ec="#7a4a00", lw=1.0, zorder=3))

    people = scn.get("people", []) or []
    recorded = [p for p in people if "trajectory" in p]
    people = [p for p in people if "trajectory" not in p]
    at_start = _draw_recorded(ax, recorded)
    groups = {}
    for p in people:
        if p.get("static"):
            groups.setdefault(p.get("group", -1), []).append(p["start"])
    for gid, members in sorted(groups.items()):
        col = GROUP_COLORS[gid % len(GROUP_COLORS)] if gid >= 0 else "#555555"
        for m in members:
            ax.add_patch(patches.Circle(m, generator.PERSON_RADIUS, fc=col, ec="black",
                                        lw=0.8, zorder=5))
        c = np.mean(np.asarray(members), axis=0)
        ax.text(c[0], c[1] + 0.75, "g%d" % gid if gid >= 0 else "s", color=col,
                ha="center", va="bottom", fontsize=8, fontweight="bold", zorder=7,
                path_effects=HALO)

    k = 0
    for i, p in enumerate(people):
        if p.get("static"):
            continue
        col = WALK_COLORS[k % len(WALK_COLORS)]
        k += 1
        pts = generator.walking_polyline(p)
        ax.plot(pts[:, 0], pts[:, 1], "-", color=col, lw=1.6, alpha=0.85, zorder=4)
        for a, b in zip(pts[:-1], pts[1:]):
            _arrow(ax, a, b, col)
        for w in p["waypoints"]:
            ax.plot(w[0], w[1], "x", color=col, ms=6, mew=1.5, zorder=5)
        ax.add_patch(patches.Circle(p["start"], generator.PERSON_RADIUS, fc=col, ec="black",
                                    lw=0.8, zorder=5))
        speed = p.get("speed", 0.0)
        ax.text(p["start"][0] + 0.35, p["start"][1] + 0.35,
                "p%d %s" % (i, ("%.2g m/s" % speed) if speed else "sim speed"),
                color=col, fontsize=7, fontweight="bold", zorder=7, path_effects=HALO)

    sx, sy, syaw = scn["start"]
    ax.add_patch(patches.Circle((sx, sy), generator.ROBOT_RADIUS, fc="#4a90d9", ec="#0b3d91",
                                lw=1.5, alpha=0.9, zorder=8))
    ax.annotate("", xy=(sx + 1.0 * math.cos(syaw), sy + 1.0 * math.sin(syaw)), xytext=(sx, sy),
                zorder=9, arrowprops=dict(arrowstyle="-|>", color="#0b3d91", lw=2.0,
                                          mutation_scale=16))
    gx, gy = scn["goal"]
    ax.plot(gx, gy, marker="*", ms=18, color="#2ca02c", mec="#145214", zorder=8)

    # 5 m scale bar in the lower-left corner
    bx, by = ox + 0.6, oy + 0.55
    ax.plot([bx, bx + 5.0], [by, by], "-", color="#0b3d91", lw=3, solid_capstyle="butt", zorder=9)
    ax.text(bx + 2.5, by + 0.15, "5 m", ha="center", va="bottom", fontsize=8, color="#0b3d91",
            zorder=9, path_effects=HALO)

    ax.set_xlim(ox, ox + W)
    ax.set_ylim(oy, oy + H)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, color="#b0b0b0", lw=0.4, alpha=0.5)
    ax.set_axisbelow(False)

    n_static = sum(1 for p in people if p.get("static"))
    n_walk = len(people) - n_static
    dist = math.hypot(gx - sx, gy - sy)
    title = scn.get("name") or "%s seed %d" % (scn.get("suite", "scenario"), scn["seed"])
    if recorded:
        what = "%d recorded people (%s, %d there at t = 0)" % (
            len(recorded), scn.get("recorded_mode", "replay"), at_start)
    else:
        what = "%d obstacles, %d static people in %d group%s, %d walking" % (
            len(scn.get("obstacles", []) or []), n_static, len(groups), "" if len(groups) == 1 else "s", n_walk)
    ax.set_title("%s   (map %s, seed %d)\n%s, start-goal %.1f m, time limit %.0f s"
                 % (title, grid.name, scn["seed"], what, dist, scn.get("time_limit", 90.0)),
                 fontsize=10)
    handles = [
        Line2D([], [], marker="o", ls="", mfc="#4a90d9", mec="#0b3d91", ms=9, label="robot start"),
        Line2D([], [], marker="*", ls="", color="#2ca02c", mec="#145214", ms=12, label="goal"),
        Line2D([], [], ls=":", color="#4a90d9", lw=1.6, label="robot route (inflated)"),
    ]
    if recorded:
        handles += [
            Line2D([], [], marker="o", ls="-", color=RECORDED_COLOR, mec="black", ms=7,
                   label="recorded person at t = 0 + path"),
            Line2D([], [], marker="o", ls="-", color=RECORDED_COLOR, mfc="white", ms=6,
                   label="appears later (o) + path"),
        ]
    else:
        handles += [
            Line2D([], [], marker="s", ls="", mfc="#f2a541", mec="#7a4a00", ms=8, label="obstacle"),
            Line2D([], [], marker="o", ls="", mfc=GROUP_COLORS[0], mec="black", ms=7,
                   label="static person (group)"),
            Line2D([], [], marker="o", ls="-", color=WALK_COLORS[0], mec="black", ms=7,
                   label="walking person + loop"),
        ]
    if overlay is not None:
        handles += overlay(ax) or []
    if subtitle:
        ax.set_title(ax.get_title() + "\n" + subtitle, fontsize=10)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=6,
              fontsize=7.5, frameon=False, handletextpad=0.3, columnspacing=1.0)
    fig.tight_layout()
    fig.savefig(out_path, dpi=dpi)
    plt.close(fig)
    return out_path


def episode_tracks(bag_path):
    """(robot [N, 2], people {id: [M, 2]}, local plans [(t, [5, 2])]) of an episode bag, map frame
    (true poses from sim/state; local plans from local_plan, when recorded)."""
    import rosbag
    robot, people, plans = [], {}, []
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, _ in bag.read_messages(topics=["/sim/state", "/local_plan"]):
            if topic == "/sim/state":
                robot.append((msg.robot_pose.position.x, msg.robot_pose.position.y))
                for p in msg.persons:
                    people.setdefault(p.id, []).append((p.pose.position.x, p.pose.position.y))
            elif msg.poses:
                plans.append((msg.header.stamp.to_sec(),
                              np.array([(q.pose.position.x, q.pose.position.y) for q in msg.poses])))
    return np.array(robot).reshape(-1, 2), {k: np.array(v) for k, v in people.items()}, plans


def render_episode(scn, bag_path, out_path, subtitle=None, dpi=110):
    """The scenario with the episode's robot trajectory (blue, end marked), the people's
    tracks (grey) and every 20th local plan L (green), from the episode's bag."""
    robot, people, plans = episode_tracks(bag_path)

    def overlay(ax):
        for track in people.values():
            ax.plot(track[:, 0], track[:, 1], "-", color="#555555", lw=0.8, alpha=0.6, zorder=10)
        for _, pts in plans[::20]:
            ax.plot(pts[:, 0], pts[:, 1], ".-", color="#2ca02c", lw=1.0, ms=3, alpha=0.9, zorder=11)
        if len(robot):
            ax.plot(robot[:, 0], robot[:, 1], "-", color="#0b3d91", lw=2.2, zorder=12)
            ax.plot(robot[-1, 0], robot[-1, 1], "o", color="#d62728", ms=7, zorder=13)
        out = [Line2D([], [], ls="-", color="#0b3d91", lw=2.2, label="robot (end: red)"),
               Line2D([], [], ls="-", color="#555555", lw=0.8, label="people tracks")]
        if plans:
            out.append(Line2D([], [], ls="-", marker=".", color="#2ca02c", label="local plan L"))
        return out
    return render_scenario(scn, out_path, dpi=dpi, show_route=True, overlay=overlay, subtitle=subtitle)
