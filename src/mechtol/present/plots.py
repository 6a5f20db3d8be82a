"""matplotlib figures (Agg backend, PNG at 150 dpi through :func:`mechtol.present.files.save_figure`).

Functions here draw; they never compute an analysis and never write files.
"""

from __future__ import annotations

import numpy as np

__all__ = ["linkage", "loop_panels", "point_errors", "projections", "band", "curves", "frame", "pareto", "histogram",
           "close"]


def _pyplot():
    """matplotlib.pyplot on the Agg backend, imported with the first figure: a command that draws
    nothing does not pay its 0.3 s."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def close(fig) -> None:
    """Release a figure drawn here (pyplot keeps every open figure)."""
    _pyplot().close(fig)


def linkage(links, *, bodies=(), pivots=(), points=(), paths=(), title="", unit="", sliders=(), joints=(),
            guides=()):
    """Draw a planar linkage.

    Parameters
    ----------
    links : list of (label, (x0, y0), (x1, y1))
        Binary links as line segments.
    bodies : list of (label, [(x, y), ...])
        Rigid bodies with more than two joints, drawn as filled polygons.
    pivots : list of (x, y)
        Ground pivots.
    points : list of (label, (x, y))
        Labelled points (a coupler point).
    paths : list of (label, xs, ys) or (label, xs, ys, style)
        Curves (a coupler curve); style a dict of matplotlib keyword arguments.
    title : str
        The figure's title.
    unit : str
        The length unit of the axes.
    sliders : list of (x, y)
        Sliding joints, drawn as squares.
    joints : list of (label, (x, y))
        Joint names, written beside each joint.
    guides : list of ((x0, y0), (x1, y1))
        The ground's slide lines, dashed.

    Returns
    -------
    matplotlib.figure.Figure
        The drawing.
    """
    fig, ax = _pyplot().subplots(figsize=(7, 5.5))
    for (x0, y0), (x1, y1) in guides:
        ax.plot([x0, x1], [y0, y1], "--", color="0.55", lw=1.2, zorder=0)
    for label, xs, ys, *style in paths:
        ax.plot(xs, ys, **{"ls": "-", "color": "0.6", "lw": 1.2, **(style[0] if style else {})}, label=label)
    for label, poly in bodies:
        xs, ys = zip(*poly)
        ax.fill(xs, ys, color="tab:blue", alpha=0.15, lw=0)
        ax.plot(list(xs) + [xs[0]], list(ys) + [ys[0]], "-", color="tab:blue", lw=1.5)
        cx, cy = sum(xs) / len(xs), sum(ys) / len(ys)
        ax.annotate(label, (cx, cy), color="tab:blue", ha="center", va="center")
    for label, (x0, y0), (x1, y1) in links:
        ax.plot([x0, x1], [y0, y1], "-o", color="k", lw=2.5, ms=5, mfc="w")
        ax.annotate(label, ((x0 + x1) / 2, (y0 + y1) / 2), textcoords="offset points",
                    xytext=(5, 5), fontsize=9)
    for x, y in pivots:
        ax.plot(x, y, "^", color="k", ms=10)
    for x, y in sliders:
        ax.plot(x, y, "s", color="k", ms=11, mfc="w", mew=1.5)
    for label, (x, y) in joints:
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(-6, -13), fontsize=8, color="0.3",
                    ha="right")
    for label, (x, y) in points:
        ax.plot(x, y, "o", color="tab:red", ms=7)
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 6), color="tab:red")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    suffix = f" ({unit})" if unit else ""
    ax.set_xlabel("x" + suffix)
    ax.set_ylabel("y" + suffix)
    if title:
        ax.set_title(title)
    if paths:
        ax.legend(loc="best")
    return fig


_BOX_STYLES = [dict(color="tab:blue", ls="-"), dict(color="tab:green", ls="--"), dict(color="tab:purple", ls=":")]
_CONTOUR_STYLES = [dict(color="tab:red", ls="-"), dict(color="tab:orange", ls="--"), dict(color="tab:brown", ls="-.")]


def point_errors(*, title: str, unit: str = "", names=("x", "y"), boxes=(), contours=(),
                 vertices=None, optimum=None, cloud=None, extra_points=()):
    """The position error of a point, as deviations from its nominal position.

    Parameters
    ----------
    boxes : list of (label, (half_x, half_y))
        Rectangles centred on the nominal position (DLM worst case, RSS).
    contours : list of (label, points (k, 2))
        Closed curves (n-sigma ellipses).
    vertices : array (k, 2), optional
        Deviations at the vertices of the tolerance box.
    optimum : array (2,), optional
        The optimisation worst case.
    cloud : array (N, 2), optional
        Monte Carlo deviations, shown as a density.
    extra_points : list of (label, (x, y), marker)
    """
    fig, ax = _pyplot().subplots(figsize=(7, 6))
    if cloud is not None and len(cloud):
        hb = ax.hexbin(cloud[:, 0], cloud[:, 1], gridsize=70, cmap="Greys", mincnt=1, bins="log",
                       linewidths=0.0)
        fig.colorbar(hb, ax=ax, label=f"Monte Carlo samples per cell ({len(cloud):,} in all)")
    for k, (label, (hx, hy)) in enumerate(boxes):
        st = _BOX_STYLES[k % len(_BOX_STYLES)]
        ax.plot([-hx, hx, hx, -hx, -hx], [-hy, -hy, hy, hy, -hy], lw=1.8, label=label, **st)
    for k, (label, pts) in enumerate(contours):
        st = _CONTOUR_STYLES[k % len(_CONTOUR_STYLES)]
        ax.plot(pts[:, 0], pts[:, 1], lw=1.6, label=label, **st)
    if vertices is not None:
        ax.plot(vertices[:, 0], vertices[:, 1], "o", color="k", ms=4.5, mfc="w",
                label=f"vertex analysis ({len(vertices)} vertices)")
    if optimum is not None:
        ax.plot(optimum[0], optimum[1], "*", color="tab:red", ms=15, mec="k", label="optimisation (IPOPT)")
    for label, (x, y), marker in extra_points:
        ax.plot(x, y, marker, ms=9, label=label)
    ax.plot(0, 0, "+", color="k", ms=12, mew=1.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    suffix = f" ({unit})" if unit else ""
    ax.set_xlabel(f"Δ{names[0]}{suffix}")
    ax.set_ylabel(f"Δ{names[1]}{suffix}")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return fig


#: the three orthogonal projections of a spatial point's errors: (i, j) output pairs
PROJECTIONS = ((0, 1), (0, 2), (1, 2))


def projections(*, title: str, unit: str = "", names=("x", "y", "z"), boxes=(), contours=(), vertices=None,
                optimum=None, cloud=None, extra_points=()):
    """A spatial point's position error seen along each axis: three panels, (x, y), (x, z), (y, z).

    Parameters
    ----------
    boxes : list of (label, (half_x, half_y, half_z))
        Boxes centred on the nominal position (DLM worst case, RSS).
    contours : list of (label, [points of the (x, y), (x, z), (y, z) outlines])
        Closed curves in each panel (the n-sigma ellipsoid's shadows).
    vertices, cloud : array (k, 3), optional
        Deviations at the vertices; Monte Carlo deviations, shown as a density.
    optimum : array (3,), optional
    extra_points : list of (label, (x, y, z), marker)
    """
    fig, axes = _pyplot().subplots(1, 3, figsize=(15, 5.2))
    suffix = f" ({unit})" if unit else ""
    for p, (ax, (i, j)) in enumerate(zip(axes, PROJECTIONS)):
        if cloud is not None and len(cloud):
            ax.hexbin(cloud[:, i], cloud[:, j], gridsize=60, cmap="Greys", mincnt=1, bins="log", linewidths=0.0)
        for k, (label, half) in enumerate(boxes):
            st = _BOX_STYLES[k % len(_BOX_STYLES)]
            hx, hy = half[i], half[j]
            ax.plot([-hx, hx, hx, -hx, -hx], [-hy, -hy, hy, hy, -hy], lw=1.6, label=label, **st)
        for k, (label, outlines) in enumerate(contours):
            st = _CONTOUR_STYLES[k % len(_CONTOUR_STYLES)]
            ax.plot(outlines[p][:, 0], outlines[p][:, 1], lw=1.5, label=label, **st)
        if vertices is not None:
            ax.plot(vertices[:, i], vertices[:, j], "o", color="k", ms=3.5, mfc="w",
                    label=f"vertex analysis ({len(vertices)} vertices)")
        if optimum is not None:
            ax.plot(optimum[i], optimum[j], "*", color="tab:red", ms=13, mec="k", label="optimisation (IPOPT)")
        for label, point, marker in extra_points:
            ax.plot(point[i], point[j], marker, ms=8, label=label)
        ax.plot(0, 0, "+", color="k", ms=10, mew=1.4)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(f"Δ{names[i]}{suffix}")
        ax.set_ylabel(f"Δ{names[j]}{suffix}")
    handles, labels = axes[0].get_legend_handles_labels()
    if cloud is not None and len(cloud):
        handles.append(_pyplot().Rectangle((0, 0), 1, 1, color="0.5"))
        labels.append(f"Monte Carlo ({len(cloud):,} samples, density)")
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=8, frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    return fig


def value_bands(values, curves, *, title: str, input_label: str, n: float = 3.0):
    """Quantities along a sweep, one row each: the nominal value (left) and its n-sigma error with
    the DLM worst case and a Monte Carlo check (right; the error is too small to see beside the value).

    ``curves``: (name, nominal, band, worst case, unit, check) per row, ``band`` the n-sigma
    half-width, ``check`` (values, errors, standard errors, samples) or None."""
    rows = len(curves)
    fig, axes = _pyplot().subplots(rows, 2, figsize=(10, 1.9 * rows + 0.9), sharex=True, squeeze=False)
    for (left, right), (name, nominal, band_, worst, unit, check) in zip(axes, curves):
        left.plot(values, nominal, "-", color="tab:blue", lw=1.6)
        left.set_ylabel(f"{name} ({unit})" if unit else name, fontsize=8)
        right.plot(values, band_, "-", color="tab:orange", lw=1.6, label=f"DLM, {n:g}σ")
        right.plot(values, worst, "--", color="tab:gray", lw=1.2, label="DLM worst case")
        if check is not None:
            cv, ce, cs, samples = check
            right.errorbar(cv, ce, yerr=2 * np.asarray(cs), fmt="o", color="tab:red", ms=4, capsize=2,
                           label=f"Monte Carlo ({samples:,}, ±2 SE)")
        right.set_ylabel(f"{n:g}σ error ({unit})" if unit else f"{n:g}σ error", fontsize=8)
        right.set_ylim(0, max(np.nanmax(band_), np.nanmax(worst)) * 1.15 or 1)
        for ax in (left, right):
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=7)
    axes[0, 1].legend(loc="best", fontsize=7)
    axes[0, 0].set_title("nominal", fontsize=9)
    axes[0, 1].set_title(f"{n:g}σ error", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel(input_label)
        ax.set_xlim(np.min(values), np.max(values))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def band(values, error, *, title: str, input_label: str, unit: str = "", n: float = 3.0,
         check=None, label: str | None = None, more=(), quantity: str = "maximum normal error"):
    """The n-sigma maximum normal error along a sweep, with an optional Monte Carlo check.

    ``check`` is (values, errors, standard_errors, samples); ``more`` other curves,
    (label, values, errors, style) with style a dict of matplotlib keyword arguments.
    """
    fig, ax = _pyplot().subplots(figsize=(8, 4.5))
    ax.plot(values, error, "-", color="tab:blue", lw=1.8, label=label or f"DLM, {n:g}σ {quantity}")
    for name, x, y, style in more:
        ax.plot(x, y, label=name, **{"lw": 1.5, **style})
    if check is not None:
        cv, ce, cs, samples = check
        ax.errorbar(cv, ce, yerr=2 * np.asarray(cs), fmt="o", color="tab:red", ms=5, capsize=3,
                    label=f"Monte Carlo (the same {samples:,} samples at each position, ±2 standard errors)")
    ax.set_xlabel(input_label)
    label = quantity if quantity == "maximum normal error" else f"{n:g}σ {quantity}"
    ax.set_ylabel(f"{label}{f' ({unit})' if unit else ''}")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    hi = max(np.nanmax(error), np.nanmax(check[1]) if check is not None else -np.inf,
             *(np.nanmax(y) for _, _, y, _ in more))
    ax.set_ylim(0, hi * 1.15 if hi > 0 else 1)
    ax.set_xlim(np.min(values), np.max(values))
    return fig


def first_passage(values, mean, sigma, lower, upper, *, positions, pointwise, levels, title: str,
                  input_label: str, unit: str = "", n: float = 3.0, mc_pointwise=None, mc_first_passage=None):
    """Above, a quantity's first-order n-sigma band along a sweep against the limits it must stay within;
    below, the share outside at each position (first order; Monte Carlo's dots) and the share that
    has left the band by each position (Monte Carlo's steps), with the cycle probabilities ``levels``,
    (label, value, style), as horizontal lines (log scale)."""
    fig, (top, bottom) = _pyplot().subplots(2, 1, figsize=(8, 7.5), sharex=True,
                                             gridspec_kw={"height_ratios": [1, 1.4]})
    top.fill_between(values, mean - n * sigma, mean + n * sigma, color="tab:blue", alpha=0.25,
                     label=f"first-order {n:g}σ band")
    top.plot(values, mean, color="tab:blue", lw=1.2)
    for level in (lower, upper):
        if np.isfinite(level):
            top.axhline(level, color="tab:red", lw=1.5, ls="--")
    top.plot([], [], color="tab:red", ls="--", label="limit")
    top.set_ylabel(f"deviation{f' ({unit})' if unit else ''}")
    top.set_title(title)
    top.grid(True, alpha=0.3)
    top.legend(loc="best", fontsize=8)
    floor = []
    bottom.plot(values, pointwise, color="tab:blue", lw=1.6, label="outside at this position (first order)")
    floor.append(np.nanmax(pointwise))
    if mc_pointwise is not None:
        bottom.plot(positions, np.where(mc_pointwise > 0, mc_pointwise, np.nan), "o", color="tab:blue", ms=3,
                    label="outside at this position (Monte Carlo)")
        bottom.step(positions, np.where(mc_first_passage > 0, mc_first_passage, np.nan), where="post",
                    color="black", lw=1.6, label="left the band by this position (Monte Carlo)")
    for label, value, style in levels:
        if value is not None and value > 0:
            bottom.axhline(value, label=label, **{"lw": 1.2, **style})
            floor.append(value)
    bottom.set_yscale("log")
    top_p = max(floor) if floor else 1.0
    bottom.set_ylim(top_p / 300, min(1.0, top_p * 3))
    bottom.set_xlabel(input_label)
    bottom.set_ylabel("share of mechanisms")
    bottom.grid(True, alpha=0.3, which="both")
    bottom.legend(loc="lower right", fontsize=7)
    bottom.set_xlim(np.min(values), np.max(values))
    fig.tight_layout()
    return fig


def curves(series, *, title: str, xlabel: str, ylabel: str, logy: bool = False, note: str | None = None):
    """Lines and markers against one x axis.

    ``series`` is a list of (label, x, y, style) with style a dict of matplotlib
    keyword arguments (``{"ls": "", "marker": "o"}`` for points).
    """
    fig, ax = _pyplot().subplots(figsize=(7.5, 4.8))
    for label, x, y, style in series:
        ax.plot(x, y, label=label, **{"lw": 1.8, **style})
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if note:    # the note rides in the legend, which "best" keeps off the data
        ax.plot([], [], " ", label=note)
    ax.legend(loc="best", fontsize=8)
    return fig


def frame(initial, deformed, elements, *, title: str, unit: str = "", equal: bool = True):
    """A beam FE model: elements undeformed (grey) and deformed (black), nodes as dots. ``equal``:
    at true scale; False draws a slender frame (a flexure 100 times longer than it deflects) on axes
    of their own scales, which the title should say."""
    fig, ax = _pyplot().subplots(figsize=(7, 6.5) if equal else (8, 3.6))
    for k, (xy, style) in enumerate(((initial, dict(color="0.65", lw=1.2, ls="--")),
                                     (deformed, dict(color="k", lw=1.6)))):
        for n, (a, b) in enumerate(elements):
            ax.plot([xy[a, 0], xy[b, 0]], [xy[a, 1], xy[b, 1]],
                    label=(("undeformed", "deformed")[k] if n == 0 else None), **style)
    ax.plot(deformed[:, 0], deformed[:, 1], ".", color="tab:blue", ms=2.5, label="nodes")
    if equal:
        ax.set_aspect("equal")
    _plane(ax, unit, title)
    return fig


_SERIES = ("tab:gray", "tab:blue", "tab:orange", "tab:green")


def pareto(panels, *, title: str, top: int = 12):
    """Contributions to each output's variance as grouped horizontal bars, largest first.

    ``panels`` is a list of (output, sources, series) with series a list of (label, shares,
    intervals or None) in [0, 1]: the DLM's first-order shares, the Sobol first-order and
    total indices (with their intervals as error bars). Sources are ordered by the last series
    (the total index), at most ``top`` of them.
    """
    fig, axes = _pyplot().subplots(1, len(panels), figsize=(5.2 * len(panels), 0.45 * top + 1.8), squeeze=False)
    for ax, (output, sources, series) in zip(axes[0], panels):
        order = np.argsort(-np.nan_to_num(np.asarray(series[-1][1], dtype=float)))[:top][::-1]
        height = 0.8 / len(series)
        for k, (label, shares, ci) in enumerate(series):
            shares = np.asarray(shares, dtype=float)[order]
            pos = np.arange(len(order)) + (k - (len(series) - 1) / 2) * height
            err = None
            if ci is not None:
                ci = np.asarray(ci, dtype=float)[order]
                err = np.abs(np.stack([shares - ci[:, 0], ci[:, 1] - shares]))
            ax.barh(pos, 100 * shares, height=height, color=_SERIES[k % len(_SERIES)], label=label,
                    xerr=None if err is None else 100 * err, error_kw={"elinewidth": 0.8, "capsize": 2})
        ax.set_yticks(np.arange(len(order)), [sources[j] for j in order])
        ax.set_xlabel("share of the variance (%)")
        ax.set_title(output)
        ax.grid(True, axis="x", alpha=0.3)
        ax.set_xlim(left=min(0.0, ax.get_xlim()[0]))
    axes[0][0].legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def histogram(edges, counts, *, title: str, xlabel: str, lsl=None, usl=None, curves=()):
    """A histogram (bin ``edges``, ``counts``) as a density, the spec limits as vertical lines and
    model densities over it: ``curves`` a list of (label, x, pdf, style)."""
    edges, counts = np.asarray(edges, dtype=float), np.asarray(counts, dtype=float)
    widths = np.diff(edges)
    density = counts / max(counts.sum(), 1) / widths
    fig, ax = _pyplot().subplots(figsize=(7.5, 4.6))
    ax.bar(edges[:-1], density, width=widths, align="edge", color="0.8", edgecolor="0.6", lw=0.3,
           label=f"Monte Carlo ({int(counts.sum()):,} samples)")
    for label, x, pdf, style in curves:
        ax.plot(x, pdf, label=label, **{"lw": 1.6, **style})
    ax.set_yscale("log")
    if np.any(density > 0):
        top = density.max()
        ax.set_ylim(max(density[density > 0].min() * 0.3, top * 1e-7), top * 8)
    for limit, name in ((lsl, "LSL"), (usl, "USL")):
        if limit is not None:
            ax.axvline(limit, color="tab:red", ls="--", lw=1.4)
            ax.text(limit, 0.97, f" {name}", color="tab:red", va="top", transform=ax.get_xaxis_transform())
    ax.set_xlabel(xlabel)
    ax.set_ylabel("probability density (log)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def measurements(panels, *, title: str, unit: str = ""):
    """One panel per measured column: its histogram as a density and the fitted density over it;
    ``panels`` a list of (name, values, x, fitted pdf, label of the fit, drawing's nominal)."""
    cols = 2 if len(panels) > 1 else 1
    rows = -(-len(panels) // cols)
    fig, axes = _pyplot().subplots(rows, cols, figsize=(8, 3.2 * rows), squeeze=False)
    for ax, (name, values, x, pdf, label, nominal) in zip(axes.ravel(), panels):
        ax.hist(values, bins=min(20, max(6, len(values) // 5)), density=True, color="0.8", edgecolor="0.55",
                lw=0.4, label=f"{len(values)} measured")
        if pdf is not None:
            ax.plot(x, pdf, color="tab:blue", lw=1.6, label=label)
        ax.axvline(nominal, color="tab:red", ls="--", lw=1.2, label="drawing")
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(f"{name}{f' ({unit})' if unit else ''}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


def loop_panels(polylines, names, labels, *, points=(), title: str = "", unit: str = ""):
    """Vector loops, one panel each: a loop's vectors end to end from the origin (``polylines``, (n + 1)
    x 2 arrays), each named at its middle.

    Parameters
    ----------
    polylines : list of numpy.ndarray
        Each loop's points, its vectors laid end to end from the origin.
    names : list of str
        The loops' names (each panel's title).
    labels : list of list of str
        Each loop's vectors' names, in the order written.
    points : list of list of (label, (x, y))
        The labelled points (a coupler point) drawn in each panel.
    title : str
        The figure's title.
    unit : str
        The length unit of the axes.

    Returns
    -------
    matplotlib.figure.Figure
        The drawing.
    """
    n = len(polylines)
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = _pyplot().subplots(rows, cols, figsize=(4.6 * cols, 4.2 * rows + 0.5), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        pts, colour = polylines[k], _SERIES[(k + 1) % len(_SERIES)]
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=colour, lw=2.2, ms=5, mfc="w")
        for label, a, b in zip(labels[k], pts[:-1], pts[1:]):
            if np.hypot(*(b - a)) > 0:
                ax.annotate(label, (a + b) / 2, textcoords="offset points", xytext=(4, 4), fontsize=9)
        ax.plot(0, 0, "^", color="k", ms=10)
        for label, (x, y) in (points[k] if k < len(points) else ()):
            ax.plot(x, y, "o", color="tab:red", ms=7)
            ax.annotate(label, (x, y), textcoords="offset points", xytext=(6, 6), color="tab:red")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        suffix = f" ({unit})" if unit else ""
        ax.set_xlabel("x" + suffix)
        ax.set_ylabel("y" + suffix)
        ax.set_title(f"loop {names[k]}, from the origin", fontsize=10)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def _plane(ax, unit, title):
    """Grid, x and y labels in ``unit``, title and legend of a drawing in the plane."""
    ax.grid(True, alpha=0.3)
    suffix = f" ({unit})" if unit else ""
    ax.set_xlabel("x" + suffix)
    ax.set_ylabel("y" + suffix)
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
