"""Figure of the machine's geometry: the Halbach ring, the 24 coils and their phases, a section.

Top views at γ = 0 (mover and stator frames aligned), seen from +z: the ring's segments coloured
by the axial part of their polarisation (up/down) with arrows for the tangential part; the
coils' conductor bundles coloured by phase, labelled with the phase number i = 1..8
(phase i at azimuth (i − 1)·45°, docs/assumptions.rst) and the winding sign. The section is the r–z plane through the centre of the first coil, at
the nominal air gap. Lengths in mm.

The machine is taken by duck type: a configuration's ``magnets``, ``coils`` and
``working_range`` sections (a `config.Config`), the ring's segments (`magnetics.magnet_segments`:
``phi_center``, ``phi_start``, ``phi_end``, ``r_inner``, ``r_outer``, ``polarization``) and the
coils (`magnetics.coils`: ``phase``, ``azimuth``, ``sign``, ``centerline``).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, PathPatch, Rectangle, Wedge
from matplotlib.path import Path

__all__ = ["plot_geometry", "plot_turn_sweep"]

MM = 1e3  # m → mm
_UP, _DOWN, _SIDE = "#d62728", "#1f77b4", "#d9d9d9"


def _phase_colours(n_phases: int):
    from matplotlib import colormaps

    cmap = colormaps["Dark2"]  # 8 colours, none red or blue (those mark the magnets' up/down)
    return [cmap(k) for k in range(n_phases)]


def _n_phases(coil_list) -> int:
    return 1 + max(coil.phase for coil in coil_list)


def _coil_loop(config, u: float, psi: float, n: int = 24) -> np.ndarray:
    """(K, 2) loop of the bundle filament at in-plane offset u (> 0 inwards) of a coil at azimuth ψ [m].

    Arcs of radius r_outer − u and r_inner + u end on the legs' offset lines (mitred corners), so
    joining the arcs' ends with straight lines traces the legs.
    """
    cs = config.coils
    a = 0.5 * cs.span
    pts = []
    for rho, reverse in ((cs.r_outer - u, False), (cs.r_inner + u, True)):
        lim = a - math.asin(u / rho)
        t = np.linspace(-lim, lim, n)
        if reverse:
            t = t[::-1]
        pts.append(np.column_stack([rho * np.cos(t + psi), rho * np.sin(t + psi)]))
    return np.vstack(pts)


def _bundle_patch(config, psi: float, **kw) -> PathPatch:
    half = 0.5 * config.coils.bundle_width
    outer = _coil_loop(config, -half, psi) * MM
    inner = _coil_loop(config, half, psi)[::-1] * MM  # opposite orientation: a hole
    verts = np.vstack([outer, outer[:1], inner, inner[:1]])
    codes = (
        [Path.MOVETO] + [Path.LINETO] * (len(outer) - 1) + [Path.CLOSEPOLY]
        + [Path.MOVETO] + [Path.LINETO] * (len(inner) - 1) + [Path.CLOSEPOLY]
    )  # fmt: skip
    return PathPatch(Path(verts, codes), **kw)


def _ring_view(ax, config, segments) -> None:
    br = config.magnets.remanence
    for seg in segments:
        theta = seg.phi_center
        jx, jy, jz = seg.polarization
        j_t = -math.sin(theta) * jx + math.cos(theta) * jy
        axial = jz / br
        if axial > 0.5:
            colour = _UP
        elif axial < -0.5:
            colour = _DOWN
        else:
            colour = _SIDE
        ax.add_patch(
            Wedge(
                (0, 0),
                seg.r_outer * MM,
                math.degrees(seg.phi_start),
                math.degrees(seg.phi_end),
                width=(seg.r_outer - seg.r_inner) * MM,
                facecolor=colour,
                edgecolor="k",
                lw=0.3,
            )
        )
        if abs(j_t) > 0.1 * br:
            r = 0.5 * (seg.r_inner + seg.r_outer) * MM
            length = 0.9 * r * (seg.phi_end - seg.phi_start) * np.sign(j_t)
            x, y = r * math.cos(theta), r * math.sin(theta)
            dx, dy = -length * math.sin(theta), length * math.cos(theta)
            ax.annotate(
                "",
                (x + dx / 2, y + dy / 2),
                (x - dx / 2, y - dy / 2),
                arrowprops={
                    "arrowstyle": "-|>",
                    "lw": 1.0,
                    "color": "k",
                    "mutation_scale": 9,
                    "shrinkA": 0,
                    "shrinkB": 0,
                },
            )
    ax.set_title(
        f"mover: Halbach ring, {len(segments)} segments, p = {config.magnets.pole_pairs}\n"
        f"(underside, seen from above, γ = 0; B_r = {br:g} T)",
        fontsize=9,
    )
    ax.legend(
        handles=[
            Patch(facecolor=_UP, edgecolor="k", label="axial, up (+z)"),
            Patch(facecolor=_DOWN, edgecolor="k", label="axial, down (−z)"),
            Patch(facecolor=_SIDE, edgecolor="k", label="tangential (arrow: ±e_θ)"),
        ],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=2,
        fontsize=7.5,
        frameon=False,
    )


def _coil_view(ax, config, coil_list) -> None:
    n_phases = _n_phases(coil_list)
    colours = _phase_colours(n_phases)
    r_label = 0.5 * (config.coils.r_inner + config.coils.r_outer) * MM
    for coil in coil_list:
        colour = colours[coil.phase]
        ax.add_patch(_bundle_patch(config, coil.azimuth, facecolor=colour, edgecolor="k", lw=0.3))
        line = coil.centerline * MM
        ax.plot(line[:, 0], line[:, 1], color="k", lw=0.3, ls=":")
        sign = "+" if coil.sign > 0 else "−"
        ax.text(
            r_label * math.cos(coil.azimuth),
            r_label * math.sin(coil.azimuth),
            f"{coil.phase + 1}{sign}",
            ha="center",
            va="center",
            fontsize=7,
            fontweight="bold",
        )
    r_axis = config.coils.r_outer * MM + 12
    ax.annotate("", (r_axis, 0), (0, 0), arrowprops={"arrowstyle": "-|>", "lw": 0.6, "color": "0.4"})
    ax.text(r_axis, -3, "x", fontsize=8, color="0.4", va="top")
    ax.annotate("", (0, r_axis), (0, 0), arrowprops={"arrowstyle": "-|>", "lw": 0.6, "color": "0.4"})
    ax.text(3, r_axis, "y", fontsize=8, color="0.4")
    ax.set_title(
        f"stator: {len(coil_list)} coils in {n_phases} phases (label: phase i, winding sign)\n"
        f"phase i: coils at (i − 1)·45° + q·15°, q = 0, 1, 2; {config.coils.turns} turns",
        fontsize=9,
    )
    ax.legend(
        handles=[Patch(facecolor=c, edgecolor="k", label=f"phase {k + 1}") for k, c in enumerate(colours)]
        + [Line2D([], [], color="k", lw=0.3, ls=":", label="bundle centreline")],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=3,
        fontsize=7.5,
        frameon=False,
        title="+: counter-clockwise seen from +z",
        title_fontsize=7.5,
    )


def _dimension(ax, x, z0, z1, text, *, side="right"):
    ax.annotate("", (x, z1), (x, z0), arrowprops={"arrowstyle": "<->", "lw": 0.7, "shrinkA": 0, "shrinkB": 0})
    ax.text(x + (0.8 if side == "right" else -0.8), 0.5 * (z0 + z1), text, fontsize=7.5, va="center",
            ha="left" if side == "right" else "right")  # fmt: skip


def _section_view(ax, config, colour) -> None:
    mr, cs = config.magnets, config.coils
    gap = config.working_range.nominal_gap * MM
    top = cs.top_z * MM
    w, h = cs.bundle_width * MM, cs.bundle_height * MM
    ax.add_patch(
        Rectangle((mr.r_inner * MM, gap), (mr.r_outer - mr.r_inner) * MM, mr.height * MM,
                  facecolor="#f2c9c9", edgecolor="k", lw=0.6, label="magnet ring (mover)")
    )  # fmt: skip
    ax.add_patch(
        Rectangle((cs.r_inner * MM, top - h), (cs.r_outer - cs.r_inner) * MM, h, facecolor="none",
                  edgecolor=colour, lw=0.6, ls="--", label="radial legs (behind the section)")
    )  # fmt: skip
    for r in (cs.r_inner, cs.r_outer):
        ax.add_patch(
            Rectangle((r * MM - w / 2, top - h), w, h, facecolor=colour, edgecolor="k", lw=0.6,
                      label="coil arcs, cut (conductor bundle)" if r == cs.r_inner else None)
        )  # fmt: skip
    ax.axhline(top, color="0.5", lw=0.6, ls="-.", label="z = 0: the coils' top faces (stator)")
    left = min(mr.r_inner, cs.r_inner - 0.5 * cs.bundle_width) * MM
    right = max(mr.r_outer, cs.r_outer + 0.5 * cs.bundle_width) * MM
    x_dim = right + 3
    _dimension(ax, x_dim, gap, gap + mr.height * MM, f"magnets {mr.height * MM:.0f} mm")
    _dimension(ax, x_dim, top, gap, f"air gap {gap - top:.1f} mm (nominal z)")
    _dimension(ax, x_dim, top - h, top, f"coil height {h:.0f} mm")
    ax.annotate(
        f"bundle width {w:.0f} mm", (cs.r_inner * MM, top - h), (cs.r_inner * MM + 4, top - h - 4),
        fontsize=7.5, arrowprops={"arrowstyle": "-", "lw": 0.5},
    )  # fmt: skip
    ax.set_xlim(left - 10, right + 30)
    ax.set_ylim(top - h - 7, gap + mr.height * MM + 4)
    ax.set_xlabel("r [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title(
        f"section through a coil centre (r–z plane)\nring r = {mr.r_inner * MM:.0f}–{mr.r_outer * MM:.0f} mm, "
        f"coils r = {cs.r_inner * MM:.0f}–{cs.r_outer * MM:.0f} mm (centreline)",
        fontsize=9,
    )
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=1, fontsize=7.5, frameon=False)
    ax.set_aspect("equal")


def plot_geometry(config, segments, coils, fig: Figure | None = None) -> Figure:
    """Ring, coils and phases (top views) and an r–z section with air gap and coil height [mm].

    Parameters
    ----------
    config : Config
        The machine (``magnets``, ``coils``, ``working_range``).
    segments : sequence of MagnetSegment
        The ring's segments, ``magnetics.magnet_segments(config)``.
    coils : sequence of Coil
        The coils, ``magnetics.coils(config)``.
    fig : Figure, optional
        Drawn into; a new one by default.

    Returns
    -------
    Figure
    """
    fig = fig if fig is not None else Figure(figsize=(15.0, 6.2), layout="constrained")
    axes = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1, 1, 1.15]})
    extent = max(config.magnets.r_outer, config.coils.r_outer) * MM + 18
    _ring_view(axes[0], config, segments)
    _coil_view(axes[1], config, coils)
    for ax in axes[:2]:
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
    _section_view(axes[2], config, _phase_colours(_n_phases(coils))[0])
    return fig


def plot_turn_sweep(sweep, fig: Figure | None = None) -> Figure:
    """A `magnetics.TurnSweep`: the six singular values of the scaled Γ over one electrical
    period of the turn (nominal gap), and the condition number at every gap of the sweep."""
    fig = fig if fig is not None else Figure(figsize=(10.0, 3.8))
    ax_sv, ax_k = fig.subplots(1, 2)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.16, top=0.86, wspace=0.28)
    deg = np.degrees(sweep.gamma)
    nominal = int(np.argmin(np.abs(sweep.gaps - np.median(sweep.gaps))))
    for k in range(sweep.singular_values.shape[-1]):
        ax_sv.plot(deg, sweep.singular_values[nominal, :, k], lw=1.4, label=f"σ{k + 1}")
    ax_sv.set_xlabel("turn γ [deg] (one electrical period)")
    ax_sv.set_ylabel("singular value of Γ_s [N/A]")
    ax_sv.set_ylim(bottom=0.0)
    ax_sv.set_title(
        f"σ(Γ_s) at the {1e3 * sweep.gaps[nominal]:.2g} mm gap "
        f"(torques / r_c = {1e3 * sweep.torque_radius:.0f} mm)",
        fontsize=10,
    )
    ax_sv.legend(fontsize=8, ncol=3)
    for g, gap in enumerate(sweep.gaps):
        ax_k.plot(deg, sweep.condition_number[g], lw=1.4, label=f"z = {1e3 * gap:.2g} mm")
    ax_k.set_xlabel("turn γ [deg] (one electrical period)")
    ax_k.set_ylabel("condition number κ(Γ_s) [-]")
    ax_k.set_ylim(bottom=1.0)
    ax_k.set_title("κ = σ1/σ6 at x = y = α = β = 0", fontsize=10)
    ax_k.legend(fontsize=8)
    for ax in (ax_sv, ax_k):
        ax.grid(True, lw=0.3, alpha=0.6)
    return fig
