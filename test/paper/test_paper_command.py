"""`flapping-ros paper` as a user runs it: every file written, constants changeable, bad options
refused with one line."""
import json
import os
import subprocess

import paper_reference as ref
import pytest
from helpers.processes import run_group, venv_bin
from matplotlib import image
from scipy.integrate import solve_ivp

FIGURE_FILES = ('fig2_coefficients.png', 'fig3_dynamics.png', 'fig4_parameter_maps.png',
                'fig5_sensitivity.png', 'bifurcation.png')
TABLE_FILES = ('fig2_transects.csv', 'fig2_equilibria.csv', 'fig3_trajectories.csv',
               'fig3_terminal.csv', 'fig3_tau_fits.csv', 'fig3_sweeps.csv', 'fig4_maps.csv',
               'fig4_mass_amplitude.csv', 'fig4.json', 'fig5_sensitivity.csv', 'table1.csv',
               'table1.md', 'bifurcation_branches.csv', 'fold_map.csv', 'paper_results.json')


def terminal_strouhal(mass, amplitude, re_f, v0=0.01, max_periods=400):
    """St = 2A/U' of the terminal state: the paper's literal eq. 2.3 (paper_reference) from
    v_x'(0) = v0, integrated by solve_ivp at rtol 1e-11 one period at a time until U' (the
    advance over a period) changes by less than 1e-10 relative."""
    def rhs(t, y):
        return [y[1], ref.acceleration(t, y[1], mass, amplitude, re_f)]

    state, last = [0.0, v0], None
    for n in range(max_periods):
        run = solve_ivp(rhs, (n, n + 1), state, method='LSODA', rtol=1e-11, atol=1e-13)
        assert run.success, run.message
        advance = run.y[0][-1] - state[0]
        state = [run.y[0][-1], run.y[1][-1]]
        if last is not None and abs(advance - last) < 1e-10 * abs(advance):
            return 2.0 * amplitude / advance
        last = advance
    raise AssertionError(f'no terminal state within {max_periods} periods')


def paper(*args, timeout=900):
    return run_group([venv_bin('flapping-ros'), 'paper', *map(str, args)], timeout=timeout)


@pytest.fixture(scope='module')
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('paper')
    result = paper('--out', out, '--grid', 4, '--map-masses', 1, '--amplitude-range', 0.5, 2,
                   '--mass-range', 0.5, 2, '--fold-grid', 2, '--re-f-range', 10, 1e3,
                   '--mass', 0.5, '--sweep-range', 18, 27, '--sweep-step', 3, '--t-end', 6,
                   '--workers', 2, '--json')
    return out, result


@pytest.mark.slow
def test_every_figure_and_table_is_written(small_run):
    out, result = small_run
    assert result.returncode == 0, result.stderr
    for name in FIGURE_FILES:
        path = os.path.join(out, name)
        with open(path, 'rb') as stream:
            assert stream.read(8) == b'\x89PNG\r\n\x1a\n', name
        assert os.path.getsize(path) > 20_000, name
        height, width = image.imread(path).shape[:2]
        assert width > 800 and height > 500, name
    for name in TABLE_FILES:
        path = os.path.join(out, name)
        assert os.path.getsize(path) > 0, name
        if name.endswith('.csv'):
            with open(path, encoding='utf-8') as stream:
                assert len(stream.read().splitlines()) >= 2, name
    summary = json.loads(result.stdout)
    assert sorted(os.path.basename(f) for f in summary['files']) == \
        sorted(FIGURE_FILES + TABLE_FILES)
    head = summary['headline']
    assert head['re_f_star'] == pytest.approx(25.0, abs=1e-6)
    assert head['re_f_star_eq_5_2'] == pytest.approx(25.0)
    # St* at --mass 0.5, A = 1 and the default --sensitivity-re-f 1e5 and --v0 0.01.
    assert head['st_star'] == pytest.approx(terminal_strouhal(0.5, 1.0, 1e5), rel=1e-6)
    # the stepwise sweep (steps of 3) lands between the steps around the fold
    low, high = sorted(head['sweep_landing'])
    assert low < head['fold_re_f'] < high
    assert sorted(head['sweep_take_off']) == [24.0, 27.0]
    with open(os.path.join(out, 'paper_results.json'), encoding='utf-8') as stream:
        assert json.load(stream)['headline'] == head


def test_a_changed_constant_moves_the_results(tmp_path, monkeypatch):
    """"What if C_L^{pi/4} were 1.2": by --set and by a YAML file, checked against eq. 5.2."""
    yaml_file = tmp_path / 'constants.yaml'
    yaml_file.write_text('aero_constants:\n  c_l_pi4: 1.2\n')
    expected = 20.0 / (4 * (2 * 1.2 - 1.8))
    monkeypatch.setattr(ref, 'C_L_PI4', 1.2)
    st_star = terminal_strouhal(1.0, 1.0, 1e5)     # M = A = 1, Re_f = 1e5 (the defaults)
    monkeypatch.undo()
    results = []
    for extra in (['--set', 'c_l_pi4=1.2'], ['--constants', yaml_file]):
        result = paper('--out', tmp_path / 'out', '--figures', 'table1', '--json', *extra)
        assert result.returncode == 0, result.stderr
        results.append(json.loads(result.stdout))
    for summary in results:
        assert summary['inputs']['changed_constants'] == {'c_l_pi4': 1.2}
        assert summary['headline']['re_f_star'] == pytest.approx(expected, rel=1e-6)
        assert summary['headline']['st_star'] == pytest.approx(st_star, rel=1e-6)
    assert results[0]['headline'] == results[1]['headline']
    with open(tmp_path / 'out' / 'table1.md', encoding='utf-8') as stream:
        assert '8.333' in stream.read()


BAD = [
    (['--grid', '-3'], '--grid'),
    (['--re-f-range', '100', '10'], '--re-f-range'),
    (['--figures', 'fig9'], 'fig9'),
    (['--set', 'c_l_pi4=-1'], 'c_l_pi4'),
    (['--constants', '/nonexistent/constants.yaml'], 'no such file'),
    (['--mass', 'nan'], '--mass'),
    (['--sweep-step', '0'], '--sweep-step'),
    (['--bogus-option'], 'unrecognized'),
]


@pytest.mark.slow
def test_bad_options_get_one_line_errors(tmp_path):
    procs = [subprocess.Popen([venv_bin('flapping-ros'), 'paper', '--out', str(tmp_path / 'o'),
                               *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
             for args, _ in BAD]
    for proc, (args, needle) in zip(procs, BAD):
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 2, (args, stderr)
        lines = [line for line in stderr.splitlines() if line.strip()]
        assert len(lines) == 1, (args, stderr)
        assert lines[0].startswith('flapping-ros paper: error:'), lines[0]
        assert needle in lines[0], (args, lines[0])
        assert 'Traceback' not in stderr and stdout == ''
    assert not (tmp_path / 'o').exists()   # nothing written before the options are checked
