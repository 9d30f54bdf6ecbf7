"""The paper's figures (and the bifurcation figure beyond it), with matplotlib.

Each ``plot_*`` function draws on a :class:`matplotlib.figure.Figure` (a new one, or the
``fig``/``ax`` given), saves it atomically when a ``path`` is given, and returns the Figure.
No pyplot and no backend choice here: the figures do not touch pyplot's global state, so a
notebook shows them inline and the command line writes PNG files with any backend.
Plotting only: the numbers come from :mod:`paper_data`, :mod:`parameter_maps`,
:mod:`sensitivity`, :mod:`bifurcation` and :mod:`hysteresis`. Colours follow the paper
(cyan to magenta over Re_f; green / cyan / purple for Re_f*, tau'*, St*).
"""
import math

import matplotlib
import numpy as np
from matplotlib import colors
from matplotlib.figure import Figure
from matplotlib.patches import Arc, FancyArrowPatch, Rectangle

from flapping_ros.model.coefficients import normal_drag, skin_friction_drag
from flapping_ros.model.constants import CONSTANT_SYMBOLS, PAPER

DPI = 150
RE_F_CMAP = matplotlib.colormaps['cool']
SENSITIVITY_COLOURS = {'re_f_star': '#2ca02c', 'tau_star': '#17becf', 'st_star': '#9467bd'}


def _re_colour(value, lo=1.0, hi=5.0):
    return RE_F_CMAP(np.clip((math.log10(value) - lo) / (hi - lo), 0.0, 1.0))


def _label(ax, letter):
    ax.text(-0.14, 1.04, f'({letter})', transform=ax.transAxes, fontsize=11,
            fontweight='bold', va='bottom')


def _log_edges(centres):
    """Cell edges for pcolormesh on a log axis: geometric midpoints, ends extrapolated."""
    centres = np.asarray(centres, dtype=float)
    if centres.size == 1:
        return centres[0] * np.array([0.8, 1.25])
    logc = np.log(centres)
    mid = 0.5 * (logc[1:] + logc[:-1])
    return np.exp(np.concatenate([[2 * logc[0] - mid[0]], mid, [2 * logc[-1] - mid[-1]]]))


def _power_of_ten(value):
    exponent = math.log10(value)
    if abs(exponent - round(exponent)) < 1e-9:
        return f'10^{{{int(round(exponent))}}}'
    return f'{value:g}'


def _legend(ax, **options):
    """A legend only if something is labelled (degenerate constants can leave nothing)."""
    if ax.get_legend_handles_labels()[1]:
        ax.legend(**options)


def _mark_re_f_star(ax, value, label=None, text=False):
    """Dotted vertical line at Re_f* (nothing if the stationary state never loses stability)."""
    if not (math.isfinite(value) and value > 0):
        return
    ax.axvline(value, color='0.4', ls=':', lw=1, label=label)
    if text:
        ax.text(value, 0.95, rf' $Re_f^* = {value:.2f}$', transform=ax.get_xaxis_transform(),
                fontsize=8)


def _save(fig, path):
    """Write the figure completely or not at all (figure_files.save_figure)."""
    from flapping_ros.util.figure_files import save_figure
    return save_figure(fig, path, dpi=DPI)


def _finish(fig, path):
    """Save ``fig`` to ``path`` (if given) and return it."""
    if path is not None:
        _save(fig, path)
    return fig


def _new_figure(fig, figsize):
    """``fig``, or a new constrained-layout Figure of ``figsize`` [inches] (no pyplot)."""
    return Figure(figsize=figsize, layout='constrained') if fig is None else fig


# --- Fig. 2 -------------------------------------------------------------------------------
def _schematic(ax):
    ax.set_xlim(-1.6, 1.6)
    ax.set_ylim(-1.5, 1.5)
    ax.set_aspect('equal')
    ax.axis('off')
    ax.plot([-0.6, 0.6], [0, 0], color='0.2', lw=5, solid_capstyle='butt')
    direction = np.array([1.0, -1.4]) / np.hypot(1.0, 1.4)   # downstroke, flying forward

    def arrow(vec, colour, text, offset=(0.05, 0.05), origin=(0.0, 0.0)):
        start = np.asarray(origin)
        ax.add_patch(FancyArrowPatch(start, start + vec, arrowstyle='-|>', mutation_scale=14,
                                     color=colour, lw=1.8))
        ax.text(*(start + vec + np.asarray(offset)), text, color=colour, fontsize=11)

    arrow(1.1 * direction, 'k', r'$\mathbf{v}$', (0.05, -0.15))
    arrow(np.array([1.1 * direction[0], 0]), '0.45', r'$v_x$', (0.03, 0.05))
    arrow(np.array([0, 1.1 * direction[1]]), '0.45', r'$v_y$', (-0.3, -0.1))
    lift = 1.0 * np.array([-direction[1], direction[0]])
    arrow(lift, 'tab:blue', 'lift', (0.05, 0.0))
    arrow(-0.7 * direction, 'tab:red', 'drag', (-0.45, 0.05))
    angle = math.degrees(math.atan2(direction[1], direction[0]))
    ax.add_patch(Arc((0, 0), 0.8, 0.8, theta1=angle, theta2=0, color='k'))
    ax.text(0.45, -0.28, r'$\alpha$', fontsize=12)
    ax.text(-1.55, 1.25, 'downstroke: plate heaves down,\nflies forward (+x)', fontsize=8)


def plot_fig2(maps, transect, ratio_curves, *, constants=PAPER, path=None, fig=None):
    """Fig. 2: (a) sketch, (b, c) C_L and C_D maps, (d, e) transects, (f) C_L/C_D vs alpha.

    ``ratio_curves``: list of (Re, alpha array, ratio array, equilibrium angles).
    Draws on ``fig`` (default: a new 14 x 8.2 in Figure), writes ``path`` if given, and
    returns the Figure.
    """
    c = constants
    fig = _new_figure(fig, (14, 8.2))
    axes = fig.subplots(2, 3)
    ax = axes[0, 0]
    _schematic(ax)
    _label(ax, 'a')
    deg = np.degrees(maps.alpha)
    for ax, field, name, letter in ((axes[0, 1], maps.lift, r'$C_L(\alpha, Re)$', 'b'),
                                    (axes[0, 2], maps.drag, r'$C_D(\alpha, Re)$', 'c')):
        mesh = ax.pcolormesh(deg, maps.re, field, shading='nearest', cmap='viridis')
        ax.set_yscale('log')
        ax.set_xlabel(r'attack angle $\alpha$ [deg]')
        ax.set_ylabel(r'Reynolds number $Re$')
        ax.set_xticks([0, 15, 30, 45, 60, 75, 90])
        fig.colorbar(mesh, ax=ax, label=name)
        _label(ax, letter)
    stall = (math.degrees(c.alpha_s - c.delta_s), math.degrees(c.alpha_s + c.delta_s))
    tdeg = np.degrees(transect['alpha'])
    re_t = transect['re']
    for ax, key, letter, forms in (
            (axes[1, 0], 'lift', 'd',
             (r'$C_L^I \sin\alpha$', r'$C_L^{\pi/4} \sin 2\alpha$')),
            (axes[1, 1], 'drag', 'e',
             (r'$C_D^0 + C_D^I \sin^2\alpha$', r'$C_D^{\pi/2} \sin^2\alpha$'))):
        ax.axvspan(*stall, color='0.85', zorder=0, label='stall')
        ax.plot(tdeg, transect[key], 'k', lw=2, label=f'eq. 2.4, $Re = {_power_of_ten(re_t)}$')
        ax.plot(tdeg, transect[key + '_attached'], '--', color='m', lw=1.2, label=forms[0])
        ax.plot(tdeg, transect[key + '_separated'], ':', color='m', lw=1.6, label=forms[1])
        ax.set_xlim(0, 90)
        ax.set_xticks([0, 15, 30, 45, 60, 75, 90])
        ax.set_xlabel(r'attack angle $\alpha$ [deg]')
        ax.set_ylabel(r'$C_L$' if key == 'lift' else r'$C_D$')
        ax.axvline(math.degrees(c.alpha_s), color='tab:blue', ls='--', lw=0.8)
        ax.text(math.degrees(c.alpha_s) + 1, 0.02, r'$\alpha_S$', color='tab:blue',
                transform=ax.get_xaxis_transform())
        _label(ax, letter)
    axes[1, 0].set_ylim(0, 1.1 * max(c.c_l_pi4, np.max(transect['lift'])))
    axes[1, 0].axhline(c.c_l_pi4, color='tab:blue', ls='--', lw=0.8)
    axes[1, 0].text(47, c.c_l_pi4 * 1.02, r'$C_L^{\pi/4}$', color='tab:blue')
    cd90 = float(normal_drag(re_t, constants=c))
    cd0 = float(skin_friction_drag(re_t, constants=c))
    axes[1, 1].set_ylim(0, 1.15 * max(cd90, np.max(transect['drag'])))
    axes[1, 1].axhline(cd90, color='tab:blue', ls='--', lw=0.8)
    axes[1, 1].text(62, cd90 * 1.02, r'$C_D^{\pi/2}(Re)$', color='tab:blue')
    axes[1, 1].axhline(cd0, color='tab:blue', ls='--', lw=0.8)
    axes[1, 1].text(62, cd0 + 0.05, r'$C_D^{0}(Re)$', color='tab:blue')
    _legend(axes[1, 0], fontsize=7, loc='upper right')
    _legend(axes[1, 1], fontsize=7, loc='upper left')
    ax = axes[1, 2]
    for re, alpha, ratio, eq in ratio_curves:
        colour = _re_colour(re)
        ax.plot(np.degrees(alpha), ratio, color=colour, lw=1.4,
                label=f'$Re = 10^{{{math.log10(re):.0f}}}$')
        if len(eq):
            ax.plot(np.degrees(eq), 1.0 / np.tan(eq), 'o', mfc='none', mec=colour, ms=7, mew=1.5)
    alpha = np.linspace(1e-3, 0.5 * math.pi, 400)
    ax.plot(np.degrees(alpha), 1.0 / np.tan(alpha), 'k--', lw=1.2, label=r'$\cot\alpha$')
    ax.axvspan(*stall, color='0.85', zorder=0)
    ax.set_xlim(0, 90)
    ax.set_ylim(0, 6)
    ax.set_xticks([0, 15, 30, 45, 60, 75, 90])
    ax.set_xlabel(r'attack angle $\alpha$ [deg]')
    ax.set_ylabel(r'$C_L / C_D$')
    _legend(ax, fontsize=7, loc='upper right')
    _label(ax, 'f')
    return _finish(fig, path)


# --- Fig. 3 -------------------------------------------------------------------------------
def _branch_segments(diagram):
    """Split the branch curve (ordered by speed) into runs of equal stability."""
    segments, start = [], 0
    stable = diagram.stable
    for i in range(1, stable.size + 1):
        if i == stable.size or stable[i] != stable[start]:
            segments.append((slice(start, min(i + 1, stable.size)), bool(stable[start])))
            start = i
    return segments


def _draw_branches(ax, diagram, y='re_u', scale=1.0, label=True, stationary=True, lw=1.6):
    for index, (sl, stable) in enumerate(_branch_segments(diagram)):
        ax.plot(diagram.re_f[sl], getattr(diagram, y)[sl] * scale, 'k-' if stable else 'k--',
                lw=lw, zorder=3,
                label=(('stable flight branch' if stable else 'unstable flight branch')
                       if label and index < 2 else None))
    if stationary:
        r = diagram.stationary_re_f
        stable = diagram.stationary_multiplier < 1.0
        ax.plot(np.where(stable, r, np.nan), np.zeros_like(r), 'k-', lw=lw, zorder=3)
        ax.plot(np.where(~stable, r, np.nan), np.zeros_like(r), 'k--', lw=lw, zorder=3)
    fold = diagram.fold
    if fold is not None:
        value = {'re_u': fold.re_u, 'mean_speed': fold.mean_speed,
                 'strouhal': fold.strouhal}[y] * scale
        ax.plot([fold.re_f], [value], 'o', color='orange', mec='k', ms=7, zorder=4,
                label=f'fold $Re_f = {fold.re_f:.4f}$' if label else None)


def plot_fig3(traj, curve, sweep, diagram, re_f_star, *, path=None, fig=None):
    """Fig. 3: (a) x' and (b) v_x' vs t' with the early-time inset, (c) Re_U vs Re_f,
    (d) the hysteresis loop of the stepwise sweeps, (e) St and (f) tau' vs Re_f.

    Draws on ``fig`` (default: a new Figure), writes ``path`` if given, returns the Figure."""
    fig = _new_figure(fig, (15, 9))
    axes = fig.subplots(2, 3)
    ax = axes[0, 0]
    spacing = 0.0
    for i, (r, t, x) in enumerate(zip(traj.re_f, traj.t, traj.x)):
        ax.plot(x + spacing, t, color=_re_colour(r), lw=1.6,
                label=f'$Re_f = 10^{{{math.log10(r):.0f}}}$')
        spacing = np.nanmax(x + spacing) + 20.0
    ax.set_xlabel(r"position $x'$ (curves shifted apart)")
    ax.set_ylabel(r"time $t'$")
    _legend(ax, fontsize=8, loc='upper left')
    _label(ax, 'a')
    ax = axes[0, 1]
    for r, t, v in zip(traj.re_f, traj.t, traj.v):
        ax.plot(t, v, color=_re_colour(r), lw=1.2)
    ax.set_xlabel(r"time $t'$")
    ax.set_ylabel(r"speed $v_x'$")
    _label(ax, 'b')
    inset = ax.inset_axes([0.17, 0.55, 0.26, 0.4])
    for r, t, v, fit in zip(traj.re_f, traj.t, traj.v, traj.fits):
        early = t <= 4.0
        inset.plot(t[early], np.abs(v[early]) / abs(v[0]), color=_re_colour(r), lw=1.0)
        tt = np.linspace(0, min(fit.t_to, 4.0), 20)
        inset.plot(tt, np.exp(fit.intercept + tt / fit.tau_prime) / abs(v[0]), 'k:', lw=0.9)
    inset.set_yscale('log')
    inset.set_xlabel(r"$t'$", fontsize=8)
    inset.set_ylabel(r"$v_x'/v_x'(0)$", fontsize=7, labelpad=1)
    inset.tick_params(labelsize=7)
    inset.set_title('early times, log scale; dotted: fits', fontsize=7)
    # (c) Re_U against Re_f
    ax = axes[0, 2]
    flying = np.isfinite(curve.strouhal) & (curve.re_u > 0)
    ax.loglog(curve.re_f[flying], curve.re_u[flying], 'o-', color='m', ms=3, lw=1,
              label='terminal state from $v_x\'(0) = 0.01$')
    rest = np.isinf(curve.strouhal)
    if rest.any():
        floor = 0.5 * np.min(curve.re_u[flying]) if flying.any() else 1.0
        ax.loglog(curve.re_f[rest], np.full(rest.sum(), floor), 'v', color='c', ms=4,
                  label='stationary ($Re_U = 0$)')
    if flying.any():
        st_star = curve.strouhal[flying][-1]
        ax.loglog(curve.re_f, 2 * curve.re_f / st_star, 'k:', lw=0.9,
                  label=rf'$Re_U = 2 Re_f / St^*$, $St^* = {st_star:.3f}$')
    _mark_re_f_star(ax, re_f_star)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r'flight Reynolds number $Re_U$')
    _legend(ax, fontsize=8)
    _label(ax, 'c')
    # (d) hysteresis
    ax = axes[1, 0]
    if diagram is not None:
        _draw_branches(ax, diagram)
    if sweep is not None:
        up = [s for s in sweep.up]
        down = [s for s in sweep.down]
        ax.plot([s.re_f for s in up], [s.re_u for s in up], 's-', color='m', ms=5, lw=1.2,
                label='stepwise sweep up', zorder=5)
        ax.plot([s.re_f for s in down], [s.re_u for s in down], 'o-', color='c', ms=4, lw=1.2,
                label='stepwise sweep down', zorder=6)
        lo = min(s.re_f for s in up)
        hi = max(s.re_f for s in up)
        ax.set_xlim(lo - 0.5, hi + 0.5)
        top = max([s.re_u for s in up + down] + [1.0])
        ax.set_ylim(-0.05 * top, 1.1 * top)
    _mark_re_f_star(ax, re_f_star, text=True)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r'flight Reynolds number $Re_U$')
    _legend(ax, fontsize=7, loc='upper left')
    _label(ax, 'd')
    # (e) St against Re_f
    ax = axes[1, 1]
    ax.semilogx(curve.re_f[flying], curve.strouhal[flying], 'o-', color='m', ms=3, lw=1)
    if flying.any():
        ax.axhline(curve.strouhal[flying][-1], color='k', ls='--', lw=0.9,
                   label=rf"$St^* = St(Re_f = {_power_of_ten(curve.re_f[-1])}) = "
                         rf"{curve.strouhal[flying][-1]:.3f}$")
    _mark_re_f_star(ax, re_f_star)
    ax.set_ylim(0, 1.0)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r'Strouhal number $St = 2Re_f/Re_U$')
    _legend(ax, fontsize=8)
    _label(ax, 'e')
    # (f) tau' against Re_f
    ax = axes[1, 2]
    tau = np.array(curve.tau_prime, dtype=float)
    jump = np.nonzero(np.sign(tau[:-1]) != np.sign(tau[1:]))[0]
    re_plot = np.insert(curve.re_f, jump + 1, np.nan)
    tau = np.insert(tau, jump + 1, np.nan)
    ax.plot(re_plot, tau, '-', color='m', lw=1.4, label="exact (Floquet)")
    ax.plot(curve.fit_re_f, curve.fit_tau_prime, 'o', mfc='none', mec='k', ms=6,
            label="line fit to $\\ln v_x'$ of runs (paper's method)")
    ax.set_xscale('log')
    ax.set_yscale('symlog', linthresh=1.0)
    _mark_re_f_star(ax, re_f_star, label=rf'$Re_f^* = {re_f_star:.2f}$')
    ax.axhline(curve.tau_prime[-1], color='k', ls='--', lw=0.9,
               label=rf"$\tau'^* = {curve.tau_prime[-1]:.3f}$")
    ax.axhline(0, color='0.6', lw=0.6)
    ax.set_ylim(-1e3, 1e3)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r"growth (+) / decay (-) time $\tau'$ [periods]")
    _legend(ax, fontsize=7, loc='lower right')
    _label(ax, 'f')
    return _finish(fig, path)


# --- Fig. 4 -------------------------------------------------------------------------------
def plot_fig4(maps, fold_map=None, *, path=None, fig=None):
    """Fig. 4: (a) St and (b) tau' over (Re_f, A) per M; (c) Re_f*(M, A); (d) A tau'*/M;
    (e, beyond the paper) the fold Re_f over (M, A).

    Draws on ``fig`` (default: a new Figure), writes ``path`` if given, returns the Figure."""
    n_m = maps.masses.size
    cols = max(n_m, 3)
    fig = _new_figure(fig, (4.6 * cols, 11.5))
    axes = fig.subplots(3, cols, squeeze=False)
    st_cmap = matplotlib.colormaps['plasma_r'].copy()
    st_cmap.set_over('#0b0b5e')   # St -> infinity (stationary): dark blue, as in the paper
    st_cmap.set_bad('0.6')        # no fixed point found
    st = np.where(np.isinf(maps.strouhal), 1e9, maps.strouhal)
    st_norm = colors.LogNorm(vmin=0.15, vmax=1.0)
    tau_norm = colors.SymLogNorm(linthresh=1.0, vmin=-1e3, vmax=1e3, base=10)
    for j in range(cols):
        for i in (0, 1):
            if j >= n_m:
                axes[i, j].axis('off')
    for j, m in enumerate(maps.masses):
        ax = axes[0, j]
        mesh = ax.pcolormesh(_log_edges(maps.re_f), _log_edges(maps.amplitudes), st[j],
                             norm=st_norm, cmap=st_cmap)
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_title(f'$M = {m:g}$')
        ax.set_xlabel(r'$Re_f$')
        ax.set_ylabel(r'amplitude $A$')
        if j == 0:
            _label(ax, 'a')
        ax = axes[1, j]
        mesh2 = ax.pcolormesh(_log_edges(maps.re_f), _log_edges(maps.amplitudes),
                              maps.tau_prime[j], norm=tau_norm, cmap='RdBu_r')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_title(f'$M = {m:g}$')
        ax.set_xlabel(r'$Re_f$')
        ax.set_ylabel(r'amplitude $A$')
        if j == 0:
            _label(ax, 'b')
    fig.colorbar(mesh, ax=axes[0, :n_m].tolist(), label=r'Strouhal number $St$ '
                 '(dark blue: stationary, $St = \\infty$)', extend='max')
    fig.colorbar(mesh2, ax=axes[1, :n_m].tolist(), label=r"$\tau'$ [periods] (exact Floquet)")
    tau_name = rf"$A\tau'^*/M$ at $Re_f = {_power_of_ten(maps.tau_star_re_f)}$"
    panels = [(maps.re_f_star, r"$Re_f^*$ (sign change of $\tau'$)", 'c', (20.0, 30.0),
               'viridis'),
              (maps.tau_star_scaled, tau_name, 'd', (1.0, 3.0), 'viridis')]
    if fold_map is not None:
        panels.append((fold_map.re_f, r'fold $Re_f$ (lower hysteresis edge)', 'e',
                       (15.0, 25.0), 'viridis'))
    for j, (field, name, letter, limits, cmap) in enumerate(panels[:cols]):
        ax = axes[2, j]
        ms, amps = ((maps.map_masses, maps.map_amplitudes) if letter != 'e'
                    else (fold_map.masses, fold_map.amplitudes))
        mesh3 = ax.pcolormesh(_log_edges(ms), _log_edges(amps), np.asarray(field).T,
                              vmin=limits[0], vmax=limits[1], cmap=cmap)
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel(r'mass $M$')
        ax.set_ylabel(r'amplitude $A$')
        finite = np.asarray(field)[np.isfinite(field)]
        if finite.size:
            ax.set_title(f'{name}\nrange {finite.min():.12g} to {finite.max():.12g}',
                         fontsize=9)
        fig.colorbar(mesh3, ax=ax, label=name)
        _label(ax, letter)
    for j in range(len(panels), cols):
        axes[2, j].axis('off')
    return _finish(fig, path)


# --- Fig. 5 -------------------------------------------------------------------------------
def plot_fig5(result, *, path=None, floor=0.01, ceiling=1e3, ax=None):
    """Fig. 5: bar chart of S_{Q,p} for Re_f* (green), tau'* (cyan), St* (purple).

    Draws on ``ax`` (default: a new 11 x 4.6 in Figure), writes ``path`` if given, and
    returns the Figure."""
    from flapping_ros.studies.sensitivity import OUTPUT_SYMBOLS, OUTPUTS, PAPER_ORDER

    if ax is None:
        fig = _new_figure(None, (11, 4.6))
        ax = fig.subplots()
    else:
        fig = ax.figure
    width = 0.26
    x = np.arange(len(PAPER_ORDER))
    for k, q in enumerate(OUTPUTS):
        scores = np.array([result.score(q, p) for p in PAPER_ORDER])
        pos = x + (k - 1) * width
        shown = np.where(np.isfinite(scores), np.clip(scores, floor, ceiling), ceiling)
        ax.bar(pos[scores >= floor], shown[scores >= floor], width, bottom=0,
               color=SENSITIVITY_COLOURS[q], edgecolor='k', lw=0.5)
        ax.add_patch(Rectangle((0, 0), 0, 0, facecolor=SENSITIVITY_COLOURS[q], edgecolor='k',
                               lw=0.5, label=OUTPUT_SYMBOLS[q]))   # legend entry, even if empty
        small = scores < floor
        ax.plot(pos[small], np.full(small.sum(), 1.4 * floor), '.', color=SENSITIVITY_COLOURS[q],
                ms=9)
        for p_i in np.nonzero(~np.isfinite(scores) | (scores > ceiling))[0]:
            text = ('n/a' if np.isnan(scores[p_i]) else r'$\infty$' if np.isinf(scores[p_i])
                    else f'{scores[p_i]:.0e}')
            ax.text(pos[p_i], ceiling * 1.12, text, ha='center', fontsize=8,
                    color=SENSITIVITY_COLOURS[q])
        sides = np.abs(np.array([result.one_sided(q, p) for p in PAPER_ORDER], dtype=float))
        for col, marker in ((0, 'v'), (1, '^')):
            values = sides[:, col]
            keep = np.isfinite(values) & (values >= floor)
            ax.plot(pos[keep], np.clip(values[keep], floor, ceiling), marker, color='k', ms=4,
                    label=(f'one-sided {"-" if col == 0 else "+"}{100 * result.step:g}%'
                           if k == 0 else None))
    ax.set_yscale('log')
    ax.set_ylim(floor, ceiling * 3)
    for level in (0.1, 1.0):
        ax.axhline(level, color='0.5', ls='--', lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels([CONSTANT_SYMBOLS[p] for p in PAPER_ORDER], fontsize=11)
    ax.set_ylabel(r'sensitivity score $S_{Q,p}$')
    ax.set_title(f'two-sided $\\pm{100 * result.step:g}\\%$ perturbations, '
                 f'$M = {result.mass:g}$, $A = {result.amplitude:g}$, '
                 f'$Re_f = {_power_of_ten(result.re_f)}$; dots: $S < {floor:g}$'
                 + (r'; $\infty$: a perturbed model never takes off / has no flight state'
                    if any(not math.isfinite(result.score(q, p)) for q in OUTPUTS
                           for p in PAPER_ORDER) else ''), fontsize=10)
    ax.axvspan(-0.5, 3.5, color='0.96', zorder=0)
    ax.axvspan(5.5, 8.5, color='0.96', zorder=0)
    for xpos, text in ((1.5, 'attached flow'), (4.5, 'stall'), (7.0, 'separated flow')):
        ax.text(xpos, ceiling * 2.0, text, ha='center', fontsize=9, color='0.3')
    handles, labels = ax.get_legend_handles_labels()
    order = sorted(range(len(labels)), key=lambda i: labels[i].startswith('one-sided'))
    ax.legend([handles[i] for i in order], [labels[i] for i in order], loc='center left',
              fontsize=10)
    return _finish(fig, path)


# --- beyond the paper ---------------------------------------------------------------------
def plot_bifurcation(diagram, sweep=None, fold_map=None, *, path=None, fig=None):
    """Flight branches against Re_f: (a) Re_U, full range; (b) the hysteresis window with the
    stepwise sweeps; (c) the multiplier; (d) the fold Re_f over (M, A).

    Draws on ``fig`` (default: a new Figure), writes ``path`` if given, returns the Figure."""
    fig = _new_figure(fig, (12.5, 9.5))
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    _draw_branches(ax, diagram, stationary=False)
    ax.set_xscale('log')
    ax.set_yscale('log')
    _mark_re_f_star(ax, diagram.re_f_star,
                    label=rf'$Re_f^* = {diagram.re_f_star:.4f}$ ({diagram.criticality})')
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r'flight Reynolds number $Re_U$')
    ax.set_title(f'$M = {diagram.mass:g}$, $A = {diagram.amplitude:g}$: half-stroke map '
                 'fixed points', fontsize=10)
    _legend(ax, fontsize=8, loc='upper left')
    _label(ax, 'a')
    ax = axes[0, 1]
    _draw_branches(ax, diagram, y='mean_speed', label=True)
    if sweep is not None:
        ax.plot([s.re_f for s in sweep.up], [s.mean_speed if s.state != 'stationary' else 0
                                              for s in sweep.up], 's', color='m', ms=6,
                mfc='none', label='stepwise sweep up (brute force)')
        ax.plot([s.re_f for s in sweep.down], [s.mean_speed if s.state != 'stationary' else 0
                                                for s in sweep.down], 'o', color='c', ms=4,
                label='stepwise sweep down (brute force)')
    window = diagram.hysteresis_window
    if window is not None:
        ax.axvspan(*window, color='orange', alpha=0.15, label='bistable window')
    _mark_re_f_star(ax, diagram.re_f_star)
    star = diagram.re_f_star if math.isfinite(diagram.re_f_star) else None
    lo = diagram.fold.re_f if diagram.fold is not None else (star or 10.0)
    hi = star if star is not None and star > lo else 2 * lo
    left, right = lo - 0.3 * (hi - lo) - 1, hi + 0.6 * (hi - lo) + 1
    if sweep is not None:
        left = min(left, min(s.re_f for s in sweep.up) - 0.5)
        right = max(right, max(s.re_f for s in sweep.up) + 0.5)
    ax.set_xlim(left, right)
    sel = (diagram.re_f <= ax.get_xlim()[1])
    top = float(np.max(diagram.mean_speed[sel])) if sel.any() else 1.0
    if sweep is not None:
        top = max([top] + [s.mean_speed for s in sweep.up + sweep.down
                           if s.state != 'stationary' and math.isfinite(s.mean_speed)])
    ax.set_ylim(-0.05 * top, 1.15 * top)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r"mean flight speed $U'$ [chords per period]")
    _legend(ax, fontsize=7, loc='upper left')
    _label(ax, 'b')
    ax = axes[1, 0]
    for sl, stable in _branch_segments(diagram):
        ax.plot(diagram.re_f[sl], diagram.multiplier[sl], 'k-' if stable else 'k--', lw=1.4)
    ax.plot(diagram.stationary_re_f, diagram.stationary_multiplier, color='c', lw=1.4,
            label=r'stationary state $\lambda_0$ (Floquet)')
    ax.axhline(1.0, color='0.5', lw=0.8)
    ax.set_xscale('log')
    ax.set_xlim(10, max(1e2, np.max(diagram.re_f) if diagram.re_f.size else 1e2))
    ax.set_ylim(0.6, 1.4)
    ax.set_xlabel(r'flapping Reynolds number $Re_f$')
    ax.set_ylabel(r"half-stroke multiplier $P'(v^*)$ (stable $< 1$)")
    _legend(ax, fontsize=8)
    _label(ax, 'c')
    ax = axes[1, 1]
    if fold_map is not None:
        mesh = ax.pcolormesh(_log_edges(fold_map.masses), _log_edges(fold_map.amplitudes),
                             fold_map.re_f.T, cmap='viridis')
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlabel(r'mass $M$')
        ax.set_ylabel(r'amplitude $A$')
        fig.colorbar(mesh, ax=ax, label=r'fold $Re_f$ (lowest $Re_f$ with a flight state)')
        finite = fold_map.re_f[np.isfinite(fold_map.re_f)]
        if finite.size:
            ax.set_title(f'fold $Re_f$ from {finite.min():.4f} to {finite.max():.4f} '
                         '(depends on $A/M$ only)', fontsize=9)
    else:
        ax.axis('off')
    _label(ax, 'd')
    return _finish(fig, path)
