"""Plot functions are notebook-safe: no backend switch, no pyplot, an optional ax, a Figure back."""
import json
import subprocess
import sys

from matplotlib.figure import Figure

from flapping_ros.paper.figures import plot_fig5
from flapping_ros.studies.sensitivity import OUTPUTS, PAPER_ORDER, SensitivityResult


def test_importing_the_figure_modules_keeps_the_chosen_backend_and_pyplot_unloaded():
    code = ('import json, sys, matplotlib; matplotlib.use("svg"); '
            'import flapping_ros.paper.figures, flapping_ros.recording.figures, '
            'flapping_ros.studies.figures; '
            'print(json.dumps([matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules]))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert json.loads(out) == ['svg', False]


def _result():
    nominal = {q: 1.0 + k for k, q in enumerate(OUTPUTS)}
    minus = {q: {p: nominal[q] * (1 - 0.01 * (i + 1)) for i, p in enumerate(PAPER_ORDER)}
             for q in OUTPUTS}
    plus = {q: {p: nominal[q] * (1 + 0.02 * (i + 1)) for i, p in enumerate(PAPER_ORDER)}
            for q in OUTPUTS}
    return SensitivityResult(0.1, nominal, minus, plus, 1.0, 1.0, 1.0e5)


def test_plot_draws_on_the_given_axes_and_returns_its_figure(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    figure = Figure()
    ax = figure.subplots()
    assert plot_fig5(_result(), ax=ax) is figure
    bars = [len(container) for container in ax.containers]
    assert bars == [len(PAPER_ORDER)] * len(OUTPUTS)        # one bar per (Q, p) on this ax
    assert list(tmp_path.iterdir()) == []                      # no path: nothing written


def test_plot_with_a_path_writes_a_png_and_still_returns_the_figure(tmp_path):
    target = tmp_path / 'fig5.png'
    figure = plot_fig5(_result(), path=target)
    assert isinstance(figure, Figure)
    assert target.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
