"""Figures of the report, drawn with matplotlib (Agg) and returned as inline SVG text.

The SVG has its text converted to paths (``svg.fonttype = "path"``), so the report needs no font
or any other external resource.  Each function takes the certificate's plain data.
"""

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

__all__ = ["labelled", "svg_of", "fig_reach_sets", "fig_input_bounds", "fig_states", "fig_inputs", "fig_campaign", "fig_regions"]

plt.rcParams.update({"svg.fonttype": "path", "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})


def labelled(name, unit):
    """An axis label: ``theta [rad]``, or the name alone when the unit is unknown."""
    return f"{name} [{unit}]" if unit else name


def _units(units, key, count):
    values = list((units or {}).get(key) or [])
    return values + [""] * (count - len(values))


def svg_of(fig):
    buf = io.StringIO()
    fig.savefig(buf, format="svg", bbox_inches="tight")
    plt.close(fig)
    text = buf.getvalue()
    return text[text.index("<svg"):]


#: the codes of a slice's grid points (``regions["slice_codes"]``) and their colours in the zoom
SLICE_COLOURS = (("1", "certified", "tab:green"), ("2", "undecided", "tab:orange"), ("0", "not certified", "0.9"))
#: the zoom row is drawn when the region's box hull spans less than this share of X in an axis
ZOOM_BELOW = 0.5
#: the zoom shows the region's box hull widened by this factor (the slice's finer grid)
ZOOM_MARGIN = 1.15
_REGION = r"$\mathcal{X}_0$"


def _slice_of(regions, a, b):
    for sl in regions.get("slices") or []:
        if list(sl.get("pair", [])) == [a, b]:
            return sl
    return None


def _codes(sl):
    return np.array([list(r) for r in sl["certified"]])


def _slice_counts(sl):
    """``{code: count}`` over a slice's whole grid."""
    codes = _codes(sl)
    return {c: int(np.count_nonzero(codes == c)) for c, _, _ in SLICE_COLOURS}


def _draw_slice(ax, sl, gid):
    """The certified points of a slice (code ``"1"``) as a filled region, undecided ones (``"2"``)
    as crosses; returns the legend handles."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    x, y = np.asarray(sl["x"], dtype=float), np.asarray(sl["y"], dtype=float)
    codes = _codes(sl)
    handles = []
    cert = (codes == "1").astype(float)
    if cert.any():
        cs = ax.contourf(x, y, cert, levels=[0.5, 1.5], colors=["tab:green"], alpha=0.45, zorder=1)
        cs.set_gid(gid)
        ax.contour(x, y, cert, levels=[0.5], colors=["darkgreen"], linewidths=0.9, zorder=2)
        handles.append(Patch(facecolor="tab:green", alpha=0.45, edgecolor="darkgreen",
                             label=f"certified region {_REGION} = {{x ∈ X : T(x) ∈ Z0}} (slice)"))
    iy, ix = np.nonzero(codes == "2")
    if len(ix):
        ax.plot(x[ix], y[iy], "x", color="tab:orange", ms=3, zorder=3, gid=gid.replace("certified", "undecided"))
        handles.append(Line2D([], [], ls="", marker="x", color="tab:orange", label="undecided (rigorous test)"))
    return handles


def _zoom_limits(regions, a, b):
    """The zoom of a pair: the region's box hull ``X0_hull`` widened by ``ZOOM_MARGIN`` (clipped
    to X), or None when that hull spans ``ZOOM_BELOW`` of X or more in both axes (no zoom needed)."""
    hull, X = regions.get("X0_hull"), regions["X"]
    if not hull:
        return None
    out, small = [], False
    for i in (a, b):
        lo, hi = float(X["lower"][i]), float(X["upper"][i])
        c, r = 0.5 * (hull["lower"][i] + hull["upper"][i]), 0.5 * ZOOM_MARGIN * (hull["upper"][i] - hull["lower"][i])
        if not r > 0:
            return None
        small |= hull["upper"][i] - hull["lower"][i] < ZOOM_BELOW * (hi - lo)
        out.append((max(lo, c - r), min(hi, c + r)))
    return out if small else None


def _draw_zoom(ax, sl, regions, a, b, limits, gid):
    """A slice near the operating point, each grid point a cell coloured by its code (certified,
    undecided, not certified: every cell a point of the rigorous test), with X0 and the region's
    box hull; the cells are rasterized (a few thousand of them)."""
    from matplotlib.colors import ListedColormap
    x, y = np.asarray(sl["x"], dtype=float), np.asarray(sl["y"], dtype=float)
    codes = _codes(sl)
    value = np.full(codes.shape, float(len(SLICE_COLOURS) - 1))      # "not certified" unless told
    for k, (c, _, _) in enumerate(SLICE_COLOURS):
        value[codes == c] = k
    (xl, xh), (yl, yh) = limits
    # the grid points of the zoom and one more each side (their cells reach into it)
    jx = np.flatnonzero((x >= xl) & (x <= xh))
    iy = np.flatnonzero((y >= yl) & (y <= yh))
    jx = np.arange(max(jx[0] - 1, 0), min(jx[-1] + 2, len(x))) if len(jx) else np.arange(len(x))
    iy = np.arange(max(iy[0] - 1, 0), min(iy[-1] + 2, len(y))) if len(iy) else np.arange(len(y))
    mesh = ax.pcolormesh(x[jx], y[iy], value[np.ix_(iy, jx)], shading="nearest", vmin=-0.5,
                         vmax=len(SLICE_COLOURS) - 0.5, cmap=ListedColormap([c for _, _, c in SLICE_COLOURS]),
                         rasterized=True, zorder=1)
    mesh.set_gid(gid)
    for key, kw in (("X0_hull", dict(edgecolor="0.35", lw=1.0, ls="--")),
                    ("X0", dict(edgecolor="darkgreen", lw=1.4, ls="-", hatch="////"))):
        box = regions.get(key)
        if box:
            lo, hi = box["lower"], box["upper"]
            ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False, zorder=4, **kw))
    ax.set_xlim(xl, xh)
    ax.set_ylim(yl, yh)
    ax.grid(False)
    _count_text(ax, sl)


def _count_text(ax, sl):
    """The slice's grid and how the rigorous test classified its points, in the lower left."""
    count = _slice_counts(sl)
    ax.text(0.02, 0.02, f"rigorous test on the {len(sl['x'])} × {len(sl['y'])} grid of the slice:\n{count['1']} "
            f"certified, {count['2']} undecided, {count['0']} not certified", transform=ax.transAxes, fontsize=7,
            va="bottom", ha="left", zorder=5, bbox=dict(boxstyle="round", facecolor="white", alpha=0.85, lw=0.5))


def _zoom_legend(fig, ncol):
    from matplotlib.patches import Patch
    handles = [Patch(facecolor=colour, edgecolor="0.6", lw=0.5, label=f"grid point {label}")
               for _, label, colour in SLICE_COLOURS]
    handles += [Patch(fill=False, edgecolor="darkgreen", lw=1.4, hatch="////",
                      label=f"largest box X0 inside {_REGION}"),
                Patch(fill=False, edgecolor="0.35", lw=1.0, ls="--",
                      label=f"box hull X0_hull ⊇ {_REGION} (its projection)")]
    fig.legend(handles=handles, loc="upper center", ncol=ncol, fontsize=7, bbox_to_anchor=(0.5, 0.03), frameon=False)


def _slice_title(names, n, a, b):
    others = [names[i] for i in range(n) if i not in (a, b)]
    if others:
        return f"{names[a]}–{names[b]} slice through the operating point ({' = '.join(others)} = 0)"
    return f"{names[a]}–{names[b]}: the region itself (two states, no slice)"


def fig_regions(regions, pairs=((0, 1), (2, 3)), units=None):
    """The certified region: X, the hull of Ω = T⁻¹(Z) (the states the controller can meet), the
    certified X0 and the paper's printed X0 (when the plant file gives it), in 2-D projections.

    With a start region (``regions["slices"]``, the tube scheme) also the certified region
    𝒳0 = {x ∈ X : T(x) ∈ Z0} filled, in slices through the operating point (the other
    coordinates 0); the boxes all contain the origin, so their slices are their projections.
    When the region is small against X (:func:`_zoom_limits`) a second row shows each slice near
    the operating point, every grid point a cell coloured by the rigorous membership test; the
    counts of the test's classes are written in the panel (the zoom's, else the slice's)."""
    n = len(regions["X"]["lower"])
    pairs = [p for p in pairs if max(p) < n] or [(0, min(1, n - 1))]
    sliced = bool(regions.get("slices"))
    slices = {p: _slice_of(regions, *p) if sliced else None for p in pairs}
    zooms = {p: _zoom_limits(regions, *p) if slices[p] else None for p in pairs}
    if not any(zooms.values()):
        zooms = dict.fromkeys(pairs)
    rows = 2 if any(zooms.values()) else 1
    fig, axes = plt.subplots(rows, len(pairs), figsize=(5.2 * len(pairs), 4.2 * rows), squeeze=False)
    x0_style = (dict(edgecolor="tab:green", lw=1.4, ls="-", facecolor="none", hatch="////", fill=False) if sliced else
                dict(edgecolor="tab:green", lw=1.6, ls="-", facecolor="tab:green", alpha=0.25, fill=True))
    style = [("X", "X (state constraint)", dict(edgecolor="0.3", lw=1.2, ls="-")),
             ("Omega", "hull of Ω = T⁻¹(Z)", dict(edgecolor="tab:blue", lw=1.0, ls="--")),
             ("printed_X0", "X0 printed by the paper (not certified)", dict(edgecolor="tab:red", lw=1.0, ls=":")),
             ("X0", f"largest certified box X0 inside {_REGION}" if sliced else "certified X0", x0_style)]
    names = regions.get("states") or [f"x{i + 1}" for i in range(n)]
    xu = _units(units, "states", n)
    legend = {}
    for col, (a, b) in enumerate(pairs):
        ax, sl, zoom = axes[0][col], slices[(a, b)], zooms[(a, b)]
        handles = _draw_slice(ax, sl, f"certified-region-x{a + 1}-x{b + 1}") if sl else []
        for key, label, kw in style:
            box = regions.get(key)
            if not box:
                continue
            lo, hi = box["lower"], box["upper"]
            opts = dict(fill=False)
            opts.update(kw)
            ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], label=label, zorder=4, **opts))
        if sl and rows == 1:
            _count_text(ax, sl)
        if zoom:
            (xl, xh), (yl, yh) = zoom
            ax.add_patch(Rectangle((xl, yl), xh - xl, yh - yl, fill=False, edgecolor="k", lw=0.6, ls=(0, (1, 2)),
                                   zorder=5, label="zoomed below"))
        X = regions["X"]
        ax.set_xlim(1.08 * X["lower"][a], 1.08 * X["upper"][a])
        ax.set_ylim(1.08 * X["lower"][b], 1.08 * X["upper"][b])
        boxes, labels = ax.get_legend_handles_labels()
        if sliced:                                              # one legend above the panels
            for h in handles + boxes:
                legend.setdefault(h.get_label(), h)
        else:
            ax.legend(boxes, labels, loc="upper right", fontsize=7)
        ax.set_title(_slice_title(names, n, a, b) if sl else f"{names[a]}–{names[b]} projection")
        if rows == 2:
            zax = axes[1][col]
            if zoom:
                _draw_zoom(zax, sl, regions, a, b, zoom, f"region-cells-x{a + 1}-x{b + 1}")
                what = "slice near" if n > 2 else "near"
                zax.set_title(f"{names[a]}–{names[b]} {what} the operating point: one cell per grid point")
            else:
                zax.set_axis_off()
        for axis in ([ax, axes[1][col]] if rows == 2 and zoom else [ax]):
            axis.set_xlabel(labelled(names[a], xu[a]))
            axis.set_ylabel(labelled(names[b], xu[b]))
    if sliced:
        fig.tight_layout(rect=(0, 0.03 if rows == 2 else 0, 1, 0.93 if rows == 2 else 0.86))
        fig.legend(handles=list(legend.values()), loc="upper center", ncol=3, fontsize=7, frameon=False,
                   bbox_to_anchor=(0.5, 1.0))
    if rows == 2:
        _zoom_legend(fig, 5 if len(pairs) > 1 else 2)
    return svg_of(fig)


def fig_reach_sets(traj, pairs=((0, 1), (2, 3)), units=None):
    """Paper Fig. 1: reach sets X_{k+j|k} along a trajectory (2-D projections) and the true states."""
    chains = traj["chains"]
    x = np.asarray(traj["x"])
    n = x.shape[1]
    pairs = [p for p in pairs if max(p) < n] or [(0, min(1, n - 1))]
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.2 * len(pairs), 4.2), squeeze=False)
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for ax, (a, b) in zip(axes[0], pairs):
        for c_idx, chain in enumerate(chains):
            k = chain["k"]
            for j, (lo, hi) in enumerate(zip(chain["lower"], chain["upper"])):
                ax.add_patch(Rectangle((lo[a], lo[b]), hi[a] - lo[a], hi[b] - lo[b], fill=False,
                                       edgecolor=colors[c_idx % 3], alpha=0.35 + 0.6 * (j == 0),
                                       lw=0.8, label=f"X(k+j|k), k = {k}" if j == 1 else None))
        ax.plot(x[:, a], x[:, b], "k.-", ms=3, lw=0.8, label="true state x_k")
        names = traj.get("states", [f"x{i + 1}" for i in range(n)])
        xu = _units(units, "states", n)
        ax.set_xlabel(labelled(names[a], xu[a]))
        ax.set_ylabel(labelled(names[b], xu[b]))
        ax.legend(loc="best", fontsize=7)
        ax.set_title("reach sets along the trajectory")
    return svg_of(fig)


def fig_input_bounds(data, units=None):
    """Paper Fig. 2: on a box S of states, the set V(x) = b(x) + R(x) U at sampled x (SISO),
    the local inner box V̲(S) and the global one V_inner_global."""
    lo = np.asarray(data["samples_lower"])
    hi = np.asarray(data["samples_upper"])
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    idx = np.argsort(lo)
    ax.vlines(np.arange(lo.size), lo[idx], hi[idx], color="0.6", lw=0.6, label="V(x) at sampled x in S")
    if data.get("local") is not None:
        ax.axhspan(data["local"][0], data["local"][1], color="tab:green", alpha=0.25, label="local inner V(S)")
    if data.get("global") is not None:
        ax.axhspan(data["global"][0], data["global"][1], color="tab:blue", alpha=0.25, label="global V_inner_global")
    ax.set_xlabel("sampled states of S (sorted)")
    ax.set_ylabel(labelled("v", _units(units, "v", 1)[0]))
    ax.set_title(f"inner input bounds on S = {data['box_text']}")
    ax.legend(loc="best", fontsize=7)
    return svg_of(fig)


def fig_states(traj, units=None):
    """Paper Fig. 3: the states z_k = T(x_k) and their estimates ẑ_k; the true x."""
    t = np.asarray(traj["t"])
    z = np.asarray(traj["z"])
    zh = np.asarray(traj["z_hat"])
    x = np.asarray(traj["x"])
    n = z.shape[1]
    zu, xu = _units(units, "z", n), _units(units, "states", n)
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 4.4), squeeze=False)
    for i in range(n):
        ax = axes[0][i]
        ax.plot(t, z[:len(t), i], "k-", lw=1, label="z (true)")
        ax.plot(t, zh[:len(t), i], "r.", ms=2.5, label="z estimate")
        ax.set_title(labelled(f"z{i + 1}", zu[i]))
        if i == 0:
            ax.legend(fontsize=7)
        ax2 = axes[1][i]
        ax2.plot(t, x[:len(t), i], "b-", lw=1)
        ax2.set_title(labelled(traj.get("states", [f"x{j + 1}" for j in range(n)])[i], xu[i]))
        ax2.set_xlabel("t [s]")
    fig.tight_layout()
    return svg_of(fig)


def fig_inputs(traj, units=None):
    """Paper Fig. 4: v with the local bounds V_{k|k} and V_inner_global; u with U."""
    t = np.asarray(traj["t"])
    v = np.asarray(traj["v"])
    u = np.asarray(traj["u"])
    m = v.shape[1]
    vu, uu = _units(units, "v", m), _units(units, "inputs", m)
    Vl = np.asarray(traj["V_lower"])
    Vh = np.asarray(traj["V_upper"])
    fig, axes = plt.subplots(2, m, figsize=(6.0 * m, 4.6), squeeze=False)
    for i in range(m):
        ax = axes[0][i]
        ax.fill_between(t, Vl[:, i], Vh[:, i], step="post", color="tab:green", alpha=0.2, label="local V(k|k)")
        g = traj.get("V_global")
        if g is not None:
            ax.axhline(g[0][i], color="tab:blue", ls="--", lw=0.8, label="V_inner_global")
            ax.axhline(g[1][i], color="tab:blue", ls="--", lw=0.8)
        ax.step(t, v[:, i], where="post", color="k", lw=1, label="v")
        ax.set_title(labelled(f"v{i + 1}", vu[i]) + " and its bounds")
        ax.legend(fontsize=7)
        ax2 = axes[1][i]
        ax2.step(t, u[:, i], where="post", color="k", lw=1, label="u")
        ax2.axhline(traj["U"][0][i], color="r", ls="--", lw=0.8, label="U")
        ax2.axhline(traj["U"][1][i], color="r", ls="--", lw=0.8)
        names = traj.get("inputs") or [f"u{j + 1}" for j in range(m)]
        ax2.set_title(labelled(names[i], uu[i]) + " applied to the plant")
        ax2.set_xlabel("t [s]")
        ax2.legend(fontsize=7)
    fig.tight_layout()
    return svg_of(fig)


def fig_campaign(campaign):
    """Campaign overview: the step of entry into the terminal invariant set per run, and the
    fallbacks to the verified candidate per run when there were any (an empty panel is left out:
    the caller says that no fallback occurred)."""
    runs = campaign.get("summaries", [])
    idx = np.arange(len(runs))
    fb = [r.get("fallbacks", 0) for r in runs]
    entry = [r.get("stability_entry_step") if r.get("stability_entry_step") is not None else np.nan for r in runs]
    panels = [("step of entry into the terminal invariant set", entry, "tab:blue", "step")]
    if any(fb):
        panels.insert(0, ("fallbacks to the verified candidate, per run", fb, "tab:orange", "fallbacks"))
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.2), squeeze=False)
    for ax, (title, values, color, ylabel) in zip(axes[0], panels):
        ax.bar(idx, values, color=color)
        ax.set_title(title)
        ax.set_xlabel("run")
        ax.set_ylabel(ylabel)
    fig.tight_layout()
    return svg_of(fig)
