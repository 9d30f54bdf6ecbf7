"""Figures of a recording's analysis (matplotlib Figure objects, no pyplot; no ROS import).

* ``velocity.png``: v_x' against t' with the half-stroke averages, segments shaded and labelled.
* ``early_growth.png``: |U'| on a log axis against t' with each segment's fitted exponential
  (the paper's Fig. 3b inset: the slope is 1/tau').
* ``strouhal.png``: St against Re_f for every settled segment, the model's prediction for each,
  and the model's St(Re_f) curve for each (M, A) of the recording (return_map.terminal_state).
"""
import math
import os

import numpy as np

from flapping_ros.util.figure_files import save_figure

#: Re_f values of the model curve in the St figure (one batched return-map solve).
CURVE_POINTS = 24


def _figure_and_axis(ax, figsize):
    """(Figure, Axes): those of ``ax``, or a new Figure of ``figsize`` [inches] without pyplot
    (no global state and no backend choice: a notebook shows it, files need no display)."""
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure
    figure = Figure(figsize=figsize)
    return figure, figure.subplots()


def _colors():
    import matplotlib
    return matplotlib.rcParams['axes.prop_cycle'].by_key()['color']


def _finish(figure, path, own):
    """Tidy a figure this module made, write ``path`` (if given), return the Figure."""
    if own:
        figure.tight_layout()
    if path is not None:
        save_figure(figure, path, dpi=130)
    return figure


def _several_runs(analysis):
    return len({(r.rig, r.run) for r in analysis.results}) > len({r.rig for r in analysis.results})


def _label(result, runs=False):
    """'segment: parameters', as 'run N.segment' when the recording holds several runs."""
    index = f'run {result.run}.{result.index}' if runs else f'{result.index}'
    return f'{index}: Re$_f$={result.re_f:g}, A={result.amplitude:g}, M={result.mass:g}'


def velocity_figure(analysis, path=None, max_points=20000, *, ax=None):
    """v_x'(t') with the segments marked, on ``ax`` (default: a new Figure); writes ``path``
    if given and returns the Figure."""
    figure, axis = _figure_and_axis(ax, (9, 4.2))
    colors = _colors()
    for i, data in enumerate(analysis.segments):
        result, color = data.result, colors[i % len(colors)]
        step = max(1, len(data.t) // max(1, max_points // max(1, len(analysis.segments))))
        axis.plot(data.t[::step], data.vx[::step], color=color, lw=0.6, alpha=0.6)
        axis.plot(data.strokes.midpoints, data.strokes.mean_speed, '.', color=color, ms=2.5,
                  label=_label(result, _several_runs(analysis))
                  + ('' if result.settled else ' (not settled)'))
        axis.axvspan(result.t_start, result.t_end, color=color, alpha=0.08, lw=0)
        axis.axvline(result.t_start, color='0.5', lw=0.6, ls=':')
    axis.set_xlabel("t' = t f (flapping periods)")
    axis.set_ylabel("v$_x$' (chords per period)")
    axis.set_title("Forward speed: samples (lines) and half-stroke averages U' (dots)")
    axis.legend(fontsize=7, loc='best')
    return _finish(figure, path, ax is None)


def early_growth_figure(analysis, path=None, *, ax=None):
    """Log-linear |U'| against t' with the fitted exponential of every segment, on ``ax``
    (default: a new Figure); writes ``path`` if given and returns the Figure."""
    figure, axis = _figure_and_axis(ax, (9, 4.2))
    colors = _colors()
    for i, data in enumerate(analysis.segments):
        result, color = data.result, colors[i % len(colors)]
        speed = np.abs(data.strokes.mean_speed)
        good = np.isfinite(speed) & (speed > 0)
        axis.semilogy(data.strokes.midpoints[good], speed[good], '.', color=color, ms=3,
                      label=_label(result, _several_runs(analysis)))
        fit = data.fit
        if fit.tau_prime is not None and math.isfinite(fit.tau_prime):
            tt = np.linspace(fit.t_from, fit.t_to, 50)
            axis.semilogy(tt, np.exp(fit.intercept + tt / fit.tau_prime), '-', color='k',
                          lw=1.2)
            axis.annotate(f"tau'={fit.tau_prime:.3g}", (tt[-1], np.exp(
                fit.intercept + tt[-1] / fit.tau_prime)), fontsize=7,
                xytext=(4, 0), textcoords='offset points')
        axis.axvline(result.t_start, color='0.5', lw=0.6, ls=':')
    axis.set_xlabel("t' (flapping periods)")
    axis.set_ylabel("|U'| (half-stroke average)")
    axis.set_title("Early exponential growth or decay; black lines: fits giving tau'")
    axis.legend(fontsize=7, loc='best')
    return _finish(figure, path, ax is None)


def model_curve(mass, amplitude, constants, re_f_values):
    """The model's terminal St at each Re_f (from v_x'(0) = 0.01; inf where stationary)."""
    from flapping_ros.model.return_map import terminal_states_batch
    return np.asarray(terminal_states_batch(mass, amplitude, np.asarray(re_f_values, float),
                                            constants=constants).strouhal, dtype=float)


def strouhal_figure(analysis, path=None, progress=None, curve_points=CURVE_POINTS, *, ax=None):
    """St against Re_f: measured (settled segments), predicted, and the model curve, on
    ``ax`` (default: a new Figure); writes ``path`` if given and returns the Figure."""
    from flapping_ros.model.stability import critical_re_f
    figure, axis = _figure_and_axis(ax, (6.5, 4.5))
    flights = [d for d in analysis.segments if d.result.state == 'flight' and d.result.settled]
    groups = {}
    for data in analysis.segments:
        key = (data.result.mass, data.result.amplitude, data.constants)
        groups.setdefault(key, []).append(data)
    re_all = [d.result.re_f for d in analysis.segments]
    low = max(20.0, min(re_all) / 3.0)
    high = min(1e5, max(max(re_all) * 3.0, 10 * low))
    if curve_points:
        grid = np.geomspace(low, high, curve_points)
        for n, (mass, amplitude, constants) in enumerate(groups):
            if progress is not None:
                progress(f'model St curve for M = {mass:g}, A = {amplitude:g} '
                         f'({curve_points} values of Re_f)')
            st = model_curve(mass, amplitude, constants, grid)
            fly = np.isfinite(st)
            axis.semilogx(grid[fly], st[fly], '-', lw=1, color=f'C{n}',
                          label=f'model, M={mass:g}, A={amplitude:g}')
        critical = {critical_re_f(constants=constants) for _, _, constants in groups}
        for value in critical:
            if low <= value <= high:
                axis.axvline(value, color='0.5', ls=':', lw=1)
                axis.annotate('Re$_f^*$', (value, 0.98), xycoords=('data', 'axes fraction'),
                              fontsize=7, ha='left', va='top')
    for data in flights:
        r = data.result
        axis.semilogx([r.re_f], [r.strouhal], 'o', color='k', ms=6)
        axis.annotate(f'{r.run}.{r.index}' if _several_runs(analysis) else str(r.index),
                      (r.re_f, r.strouhal), fontsize=7, xytext=(4, 4),
                      textcoords='offset points')
        if r.model_strouhal is not None and math.isfinite(r.model_strouhal):
            axis.semilogx([r.re_f], [r.model_strouhal], 'x', color='C3', ms=8)
    axis.plot([], [], 'o', color='k', label='recorded (settled segments)')
    axis.plot([], [], 'x', color='C3', label='model, same segment')
    axis.set_xlabel('Re$_f$')
    axis.set_ylabel('St = 2A/U\'')
    axis.set_title('Strouhal number of the settled flight')
    if not flights:
        axis.text(0.5, 0.5, 'no segment settled in flight', transform=axis.transAxes,
                  ha='center')
    axis.legend(fontsize=7, loc='best')
    return _finish(figure, path, ax is None)


def write_figures(analysis, directory, progress=None, curve_points=CURVE_POINTS):
    """Write the three figures into ``directory``; returns their paths.

    Each is written completely or not at all (figure_files.save_figure); a write error is one
    FlappingInputError line naming the path.
    """
    from flapping_ros.util.errors import FlappingInputError
    try:
        os.makedirs(directory, exist_ok=True)
    except OSError as error:
        raise FlappingInputError(f'cannot create the figure directory {directory}: '
                                 f'{error.strerror}; choose --out-dir') from None
    paths = [os.path.join(directory, name)
             for name in ('velocity.png', 'early_growth.png', 'strouhal.png')]
    velocity_figure(analysis, paths[0])
    early_growth_figure(analysis, paths[1])
    strouhal_figure(analysis, paths[2], progress, curve_points)
    return paths
