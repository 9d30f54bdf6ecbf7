"""flapping-ros calibrate / uncertainty / sensitivity: files, strict JSON, one-line errors."""
import json
import math
import subprocess

import numpy as np
import paper_reference as ref
import pytest
from helpers.processes import venv_bin

from flapping_ros.cli import main as cli
from flapping_ros.model.constants import PAPER, AeroConstants
from flapping_ros.model.stability import critical_re_f_eq_5_2


def write_coefficients(path, monkeypatch, seed=0, res=(1e3, 1e5), header=None, rows=None,
                       sigma=False, c_d_pi2_hr=2.0):
    monkeypatch.setattr(ref, 'C_L_I', 4.5)
    monkeypatch.setattr(ref, 'C_D_PI2_HR', c_d_pi2_hr)
    rng = np.random.default_rng(seed)
    lines = [header or ('alpha_deg,re,c_l,c_d' + (',sigma_c_l,sigma_c_d' if sigma else ''))]
    for re in res:
        for deg in range(0, 91, 5):
            a = math.radians(deg)
            row = f'{deg},{re:g},{ref.c_l(a, re) + rng.normal(0, 0.02):.8f},' \
                  f'{ref.c_d(a, re) + rng.normal(0, 0.02):.8f}'
            lines.append(row + (',0.02,0.02' if sigma else ''))
    lines += rows or []
    path.write_text('\n'.join(lines) + '\n')
    return path


def run_cli(capsys, *argv):
    try:
        code = cli.main(list(argv))
    except SystemExit as stop:
        code = stop.code
    out, err = capsys.readouterr()
    return code, out, err


def test_calibrate_json_yaml_and_figure(tmp_path, monkeypatch, capsys):
    data = write_coefficients(tmp_path / 'c.csv', monkeypatch, sigma=True)
    out = tmp_path / 'fit'
    code, stdout, err = run_cli(capsys, 'calibrate', 'coefficients', str(data), '--free',
                                'c_l_i,c_d_pi2_hr', '--out', str(out), '--json',
                                '--bootstrap', '20', '--no-progress')
    assert code == 0, err
    doc = json.loads(stdout)
    assert {'constants', 'standard_errors', 'correlation', 'free', 'residual_rms'} <= set(doc)
    assert doc['free'] == ['c_l_i', 'c_d_pi2_hr']
    assert doc['covariance_scale'] == 'measurement sigmas'
    for name, truth in (('c_l_i', 4.5), ('c_d_pi2_hr', 2.0)):
        assert abs(doc['constants'][name] - truth) < 3 * doc['standard_errors'][name]
    assert len(doc['correlation']) == 2 and doc['correlation'][0][0] == 1.0
    assert set(doc['bootstrap']['standard_errors']) == {'c_l_i', 'c_d_pi2_hr'}
    fitted = AeroConstants.from_yaml(out / 'constants.yaml')
    assert fitted.c_l_i == doc['constants']['c_l_i']
    assert fitted.c_d_0_sf == PAPER.c_d_0_sf
    assert (out / 'residuals.png').read_bytes()[:4] == b'\x89PNG'
    assert not list(out.glob('.tmp-*'))
    assert json.loads((out / 'fit.json').read_text())['free'] == doc['free']


@pytest.mark.slow
def test_fitted_constants_feed_solve_and_uncertainty(tmp_path, monkeypatch, capsys):
    """The YAML goes into `solve --constants`, the fit into `uncertainty --from-fit`.
    (C_D^{pi/2,HR} = 1.9 here: at 2.0 = 2 C_L^{pi/4} the plate never takes off, Re_f* = inf.)"""
    data = write_coefficients(tmp_path / 'c.csv', monkeypatch, c_d_pi2_hr=1.9)
    out = tmp_path / 'fit'
    code, _, err = run_cli(capsys, 'calibrate', 'coefficients', str(data), '--free',
                           'c_l_pi4,c_d_pi2_hr', '--out', str(out), '--no-progress')
    assert code == 0, err
    fitted = AeroConstants.from_yaml(out / 'constants.yaml')
    solved = subprocess.run([venv_bin('flapping-ros'), 'solve', '-M', '1', '-A', '1',
                             '--re-f', '1000', '--json', '--constants',
                             str(out / 'constants.yaml')],
                            capture_output=True, text=True, timeout=120)
    assert solved.returncode == 0, solved.stderr
    assert json.loads(solved.stdout)['re_f_star_eq_5_2'] == \
        pytest.approx(critical_re_f_eq_5_2(constants=fitted), rel=1e-12)
    unc = tmp_path / 'unc'
    code, stdout, err = run_cli(capsys, 'uncertainty', '--from-fit', str(out / 'fit.json'),
                                '--samples', '4', '--n-re-f', '2', '--re-f-min', '1e3',
                                '--re-f-max', '1e5', '--no-fold', '--workers', '1',
                                '--no-progress', '--out', str(unc), '--json')
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc['samples'] == 4 and doc['varied'] == ['c_l_pi4', 'c_d_pi2_hr']
    assert len(doc['bands']['strouhal']['q50']) == 2
    bands = (unc / 'bands.csv').read_text().splitlines()
    assert bands[0] == 'output,re_f,q02_5,q16,q50,q84,q97_5'
    assert len((unc / 'samples.csv').read_text().splitlines()) == 5
    assert (unc / 'uncertainty.png').stat().st_size > 1000


@pytest.mark.slow
def test_sensitivity_global_runs_and_draws_beside_fig5(tmp_path, capsys):
    ranges = tmp_path / 'r.yaml'
    ranges.write_text('c_d_pi2_hr: [1.75, 1.85]\nc_l_i: [4.5, 5.5]\n')
    code, stdout, err = run_cli(capsys, 'sensitivity', '--global', '--ranges', str(ranges),
                                '--samples', '2', '--no-fold', '--workers', '1',
                                '--no-progress', '--out', str(tmp_path), '--json')
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc['names'] == ['c_d_pi2_hr', 'c_l_i'] and doc['evaluations'] == 8
    assert set(doc['indices']) == {'st_star', 'tau_star', 're_f_star'}
    assert doc['indices']['re_f_star']['ST'][1] == pytest.approx(0.0, abs=1e-6)
    assert set(doc['local_scores']) == {'re_f_star', 'tau_star', 'st_star'}
    assert (tmp_path / 'sobol.png').stat().st_size > 1000


BAD_ROWS = [
    ('alpha_deg,re,c_l', None, 'missing column'),
    ('alpha_deg,re,c_l,c_d,extra', None, 'unknown column'),
    (None, ['10,1000,nan,0.5'], 'not finite'),
    (None, ['10,-1000,0.5,0.5'], 'must be > 0'),
    (None, ['10,1000,0.5,-0.5'], 'must be >= 0'),
    (None, ['95,1000,0.5,0.5'], 'outside [0, 90]'),
    (None, ['10,1000,0.5'], 'values, the header has'),
]


@pytest.mark.parametrize('header, rows, match', BAD_ROWS)
def test_bad_csv_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, header, rows, match):
    data = write_coefficients(tmp_path / 'c.csv', monkeypatch, header=header, rows=rows,
                              res=(1e3,))
    code, out, err = run_cli(capsys, 'calibrate', 'coefficients', str(data), '--out',
                             str(tmp_path / 'o'), '--no-progress')
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and match in err, err
    assert err.startswith('flapping-ros calibrate: error:')


def test_fewer_points_than_free_constants(tmp_path, capsys):
    data = tmp_path / 'c.csv'
    data.write_text('alpha_deg,re,c_l,c_d\n10,1000,0.6,0.5\n40,1000,0.9,1.2\n')
    code, _, err = run_cli(capsys, 'calibrate', 'coefficients', str(data), '--free',
                           'c_l_i,c_d_i,c_l_pi4', '--out', str(tmp_path / 'o'))
    assert code == 2 and len(err.strip().splitlines()) == 1 and 'at least' in err


def test_unknown_constant_and_unreachable_scheduler(tmp_path, monkeypatch, capsys):
    data = write_coefficients(tmp_path / 'c.csv', monkeypatch, res=(1e3,))
    code, _, err = run_cli(capsys, 'calibrate', 'coefficients', str(data), '--free',
                           'c_l_i,c_l_zz', '--out', str(tmp_path / 'o'))
    assert code == 2 and 'unknown constant' in err and len(err.strip().splitlines()) == 1
    dist = tmp_path / 'd.yaml'
    dist.write_text('c_l_i: {normal: [5, 0.1]}\n')
    code, _, err = run_cli(capsys, 'uncertainty', '--distribution', str(dist), '--scheduler',
                           'tcp://127.0.0.1:9', '--out', str(tmp_path / 'u'), '--no-progress')
    assert code == 2 and 'cannot reach the Dask scheduler' in err
    assert len(err.strip().splitlines()) == 1


def test_flight_csv_needs_exactly_one_target(tmp_path, capsys):
    data = tmp_path / 'f.csv'
    data.write_text('mass,amplitude,re_f,u_prime,strouhal\n1,1,1e5,10,0.2\n')
    code, _, err = run_cli(capsys, 'calibrate', 'flight', str(data), '--out', str(tmp_path))
    assert code == 2 and 'exactly one' in err


FLIGHT_ROWS = ((1.0, 1.0, 1.0e5), (2.0, 0.5, 1.0e4), (1.0, 2.0, 3.0e3))


def _solve_ivp_strouhal(mass, amplitude, re_f, c, strokes=12):
    """St of the periodic orbit by solve_ivp (reference_run, the paper's tolerances): started
    at the fixed point of the return map and integrated for ``strokes`` strokes, so the orbit
    is solve_ivp's own; U' is the last stroke's mean speed and must have settled."""
    from flapping_ros.model.integrate import reference_run
    from flapping_ros.model.return_map import terminal_state

    v0 = terminal_state(mass, amplitude, re_f, constants=c).branch.speed_at_stroke_start
    run = reference_run(mass, amplitude, re_f, float(strokes), v0=v0, constants=c,
                        t_eval=np.arange(strokes - 2, strokes + 1, dtype=float))
    u_last, u_before = np.diff(run.y[0])[::-1]
    assert abs(u_last - u_before) < 1e-6 * u_last  # settled far below the 0.1 % noise
    return 2.0 * amplitude / u_last


@pytest.mark.slow
def test_calibrate_flight_csv_through_the_cli(tmp_path, capsys):
    """Free-flight St from solve_ivp at C_L^I = 4.5 with seeded 0.1 % noise (and that sigma)
    is fitted back through `calibrate flight --json` within 3 standard errors."""
    true = PAPER.replace(c_l_i=4.5)
    rng = np.random.default_rng(4)
    lines = ['mass,amplitude,re_f,strouhal,sigma']
    for m, a, r in FLIGHT_ROWS:
        st = _solve_ivp_strouhal(m, a, r, true)
        lines.append(f'{m},{a},{r},{st * (1 + 1e-3 * rng.normal()):.12g},{1e-3 * st:.6g}')
    data = tmp_path / 'flight.csv'
    data.write_text('\n'.join(lines) + '\n')
    out = tmp_path / 'fit'
    code, stdout, err = run_cli(capsys, 'calibrate', 'flight', str(data), '--free', 'c_l_i',
                                '--out', str(out), '--json', '--no-progress')
    assert code == 0, err
    doc = json.loads(stdout)
    assert {'constants', 'standard_errors', 'correlation', 'free', 'residual_rms'} <= set(doc)
    assert doc['free'] == ['c_l_i'] and doc['correlation'] == [[1.0]]
    assert doc['covariance_scale'] == 'measurement sigmas'
    se = doc['standard_errors']['c_l_i']
    assert 0 < se < 0.1
    assert abs(doc['constants']['c_l_i'] - 4.5) < 3 * se
    assert AeroConstants.from_yaml(out / 'constants.yaml').c_l_i == doc['constants']['c_l_i']
    assert (out / 'residuals.png').read_bytes()[:4] == b'\x89PNG'


FLIGHT_HEADER = 'mass,amplitude,re_f,strouhal'
BAD_FLIGHT = [
    ('mass,amplitude,strouhal', ['1,1,0.2'], 'missing column(s) re_f'),
    (FLIGHT_HEADER, ['1,1,nan,0.2'], 'not finite'),
    (FLIGHT_HEADER, ['1,-1,1e4,0.2'], 'must be > 0'),
    (FLIGHT_HEADER, ['1,1,1e4,-0.2'], 'must be'),
    (FLIGHT_HEADER + ',extra', ['1,1,1e4,0.2,3'], 'unknown column'),
]


@pytest.mark.parametrize('header, rows, match', BAD_FLIGHT)
def test_bad_flight_csv_is_one_line_and_exit_2(tmp_path, capsys, header, rows, match):
    data = tmp_path / 'f.csv'
    data.write_text('\n'.join([header] + rows) + '\n')
    code, out, err = run_cli(capsys, 'calibrate', 'flight', str(data), '--out',
                             str(tmp_path / 'o'), '--no-progress')
    assert code == 2 and out == ''
    assert len(err.strip().splitlines()) == 1 and match in err, err
    assert err.startswith('flapping-ros calibrate: error:')


@pytest.mark.parametrize('free, match', [('c_l_i,c_d_i', 'at least'),
                                         ('c_l_zz', 'unknown constant')])
def test_flight_too_few_rows_or_unknown_constant(tmp_path, capsys, free, match):
    data = tmp_path / 'f.csv'
    data.write_text(FLIGHT_HEADER + '\n1,1,1e4,0.2\n')
    code, _, err = run_cli(capsys, 'calibrate', 'flight', str(data), '--free', free, '--out',
                           str(tmp_path / 'o'), '--no-progress')
    assert code == 2 and len(err.strip().splitlines()) == 1 and match in err, err


def test_negative_seed_is_one_line(tmp_path, capsys):
    code, _, err = run_cli(capsys, 'sensitivity', '--global', '--seed', '-1', '--out',
                           str(tmp_path))
    assert code == 2 and len(err.strip().splitlines()) == 1 and '--seed' in err, err
