"""Figures of the studies: calibration residuals, uncertainty bands, Sobol indices.

Each function takes an optional matplotlib Axes (or a list of them) and returns the Figure;
without one it builds a ``matplotlib.figure.Figure`` directly (no pyplot, no backend chosen,
so it is safe in a notebook). :func:`save_figure` and :func:`write_text_atomic` write atomically
(:mod:`flapping_ros.util.figure_files`), so a reader never sees a half-written file.
"""
import numpy as np

from flapping_ros.model.constants import CONSTANT_SYMBOLS
from flapping_ros.util import figure_files

OUTPUT_LABELS = {'st_star': r'$St^*$', 'tau_star': r"$\tau'^*$", 're_f_star': r'$Re_f^*$',
                 'fold_re_f': r'fold $Re_f$'}
BAND_COLOUR = '#1f77b4'
#: More distinct Re than this: residuals coloured by log10 Re instead of one series per Re.
MAX_RE_LEVELS = 8


def _axes(ax, n, figsize):
    if ax is not None:
        axes = list(np.atleast_1d(ax))
        return axes[0].figure, axes
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, constrained_layout=True)
    return fig, list(np.atleast_1d(fig.subplots(1, n)))


def save_figure(fig, path, dpi=130):
    """Write ``fig`` to ``path`` atomically (format from the suffix); returns ``path``."""
    return figure_files.save_figure(fig, path, dpi=dpi)


def plot_coefficient_residuals(problem, result, ax=None):
    """Residuals data - model of C_L and C_D against alpha [deg], one colour per Re."""
    fig, axes = _axes(ax, 2, (10, 3.8))
    d = problem.data
    raw = result.raw_residuals
    n = len(d)
    alpha_deg = np.degrees(d.alpha)
    for axis, part, label, sigma in ((axes[0], raw[:n], r'$C_L$', d.sigma_c_l),
                                     (axes[1], raw[n:], r'$C_D$', d.sigma_c_d)):
        levels = np.unique(d.re)
        if levels.size > MAX_RE_LEVELS:   # e.g. a recording: every sample has its own Re
            points = axis.scatter(alpha_deg, part, c=np.log10(d.re), s=3, cmap='viridis')
            fig.colorbar(points, ax=axis, label=r'$\log_{10} Re$')
        else:
            for re in levels:
                pick = d.re == re
                if sigma is not None:
                    axis.errorbar(alpha_deg[pick], part[pick], yerr=sigma[pick], fmt='o', ms=3,
                                  label=f'Re = {re:g}')
                else:
                    axis.plot(alpha_deg[pick], part[pick], 'o', ms=3, label=f'Re = {re:g}')
            axis.legend(fontsize=8)
        axis.axhline(0.0, color='k', lw=0.8)
        axis.set_xlabel(r'attack angle $\alpha$ [deg]')
        axis.set_ylabel(f'{label} data - model')
    axes[0].set_title(f'fitted: {", ".join(result.free) or "none"}', fontsize=9)
    return fig


def plot_flight_residuals(problem, result, ax=None):
    """Residuals data - model of U' or St against Re_f (log axis)."""
    fig, axes = _axes(ax, 1, (6, 3.8))
    d = problem.data
    axis = axes[0]
    if d.sigma is not None:
        axis.errorbar(d.re_f, result.raw_residuals, yerr=d.sigma, fmt='o')
    else:
        axis.plot(d.re_f, result.raw_residuals, 'o')
    axis.axhline(0.0, color='k', lw=0.8)
    axis.set_xscale('log')
    axis.set_xlabel(r'$Re_f$')
    axis.set_ylabel(("U'" if d.target == 'u_prime' else 'St') + ' data - model')
    axis.set_title(f'fitted: {", ".join(result.free) or "none"}', fontsize=9)
    return fig


def _band(axis, x, q, label):
    finite = np.all(np.isfinite(q), axis=0)
    axis.fill_between(x[finite], q[0, finite], q[4, finite], color=BAND_COLOUR, alpha=0.2,
                      lw=0, label='95 %')
    axis.fill_between(x[finite], q[1, finite], q[3, finite], color=BAND_COLOUR, alpha=0.4,
                      lw=0, label='68 %')
    median = np.where(np.isfinite(q[2]), q[2], np.nan)
    axis.plot(x, median, color=BAND_COLOUR, lw=1.5, label='median')
    axis.set_xscale('log')
    axis.set_xlabel(r'$Re_f$')
    axis.set_ylabel(label)


def plot_uncertainty(result, ax=None):
    """St, Re_U and tau' bands over Re_f, and histograms of Re_f* and the fold (5 panels)."""
    fig, axes = _axes(ax, 5, (18, 3.6))
    _band(axes[0], result.re_f, result.bands('strouhal'), r'$St$')
    axes[0].set_yscale('log')
    axes[0].legend(fontsize=8)
    _band(axes[1], result.re_f, result.bands('re_u'), r'$Re_U$')
    axes[1].set_yscale('log')
    _band(axes[2], result.re_f, result.bands('tau_prime'), r"$\tau'$")
    axes[2].set_yscale('symlog')
    for axis, values, label in ((axes[3], result.re_f_star, r'$Re_f^*$'),
                                (axes[4], result.fold_re_f, r'fold $Re_f$')):
        if axis is axes[4] and not result.fold_computed:
            axis.set_xlabel('fold not computed (--no-fold)')
            continue
        finite = values[np.isfinite(values)]
        if finite.size:
            axis.hist(finite, bins=min(40, max(5, finite.size // 10)), color=BAND_COLOUR)
        lost = values.size - finite.size
        axis.set_xlabel(label + (f' ({lost} samples: none)' if lost else ''))
        axis.set_ylabel('samples')
    fig.suptitle(f'{result.samples.shape[0]} samples of {", ".join(result.names)}, '
                 f'M = {result.mass:g}, A = {result.amplitude:g}', fontsize=10)
    return fig


def plot_sobol(result, local=None, ax=None):
    """Sobol S1 and ST per constant and output; beside them Fig. 5's local scores if given."""
    panels = 2 if local is not None else 1
    fig, axes = _axes(ax, panels, (7 * panels, 4.2))
    outputs = [q for q in result.outputs if q in result.indices]
    x = np.arange(len(result.names))
    width = 0.8 / max(len(outputs), 1)
    colours = {'st_star': '#9467bd', 'tau_star': '#17becf', 're_f_star': '#2ca02c',
               'fold_re_f': '#d62728'}
    axis = axes[0]
    for k, q in enumerate(outputs):
        pos = x - 0.4 + (k + 0.5) * width
        idx = result.indices[q]
        axis.bar(pos, np.clip(idx['ST'], 0, None), width, color=colours.get(q), alpha=0.35,
                 edgecolor='k', lw=0.4)
        axis.bar(pos, np.clip(idx['S1'], 0, None), width * 0.5, color=colours.get(q),
                 edgecolor='k', lw=0.4, label=OUTPUT_LABELS.get(q, q))
    axis.set_xticks(x)
    axis.set_xticklabels([CONSTANT_SYMBOLS.get(n, n) for n in result.names])
    axis.set_ylim(0, 1.05)
    axis.set_ylabel('Sobol index (narrow: first order, wide: total)')
    axis.set_title(f'global: N = {result.n}, {result.evaluations} evaluations', fontsize=9)
    axis.legend(fontsize=8)
    if local is not None:
        axis = axes[1]
        scores = local.scores()
        local_outputs = [q for q in ('re_f_star', 'tau_star', 'st_star') if q in scores]
        w = 0.8 / len(local_outputs)
        for k, q in enumerate(local_outputs):
            values = np.array([scores[q].get(n, np.nan) for n in result.names], dtype=float)
            shown = np.where(np.isfinite(values), np.clip(values, 1e-3, 1e3), 1e3)
            pos = x - 0.4 + (k + 0.5) * w
            axis.bar(pos, shown, w, color=colours[q], edgecolor='k', lw=0.4,
                     label=OUTPUT_LABELS[q])
            for j in np.nonzero(~np.isfinite(values))[0]:
                axis.text(pos[j], 1.2e3, r'$\infty$', ha='center', fontsize=8, color=colours[q])
        axis.set_yscale('log')
        axis.set_xticks(x)
        axis.set_xticklabels([CONSTANT_SYMBOLS.get(n, n) for n in result.names])
        axis.set_ylabel(r'local score $S_{Q,p}$ (Fig. 5)')
        axis.set_title(f'local: two-sided $\\pm{100 * local.step:g}\\%$', fontsize=9)
        axis.legend(fontsize=8)
    return fig
