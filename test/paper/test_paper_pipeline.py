"""The paper pipeline as a library (flapping_ros.paper.pipeline, no command line), and the
paper's values it compares with, against a transcription of the paper's Table 1 and text."""
import os
import subprocess
import sys

import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.paper.pipeline import PaperConfig, PaperRun, format_summary
from flapping_ros.paper.reference_values import PAPER_VALUES

#: Table 1 of Pomerenk & Ristroph (current study, previous studies, references), tau'* = 2.5
#: (section 5, M = A = 1) and the lower edge Re_f = 18 of the hysteresis window (section 4).
TABLE_1 = {
    're_f_star': (25, [('20 to 55', 'Vandenberghe'), ('15 to 50', 'Alben')]),
    'st_star': (0.2, [('0.2 to 0.4', 'Taylor'), ('0.21 to 0.25', 'Nudds'),
                      ('0.15 to 0.2', 'Alben')]),
    'tau_star': (2.5, []),
    'hysteresis_lower_edge': (18, []),
}


def test_reference_values_are_the_papers():
    assert set(PAPER_VALUES) == set(TABLE_1)
    for name, (value, previous) in TABLE_1.items():
        assert PAPER_VALUES[name]['paper'] == value, name
        got = PAPER_VALUES[name]['previous']
        assert [v for v, _ in got] == [v for v, _ in previous], name
        assert all(ref.startswith(author) for (_, ref), (_, author) in zip(got, previous)), name


def test_pipeline_runs_without_the_command_line(tmp_path):
    summary = PaperRun(PaperConfig(out=str(tmp_path / 'out'), figures=('table1',)),
                       log=lambda text: None).run()
    # eq. 5.2: Re_f* = C_D^{pi/2,LR} / (4 (2 C_L^{pi/4} - C_D^{pi/2,HR})) = 20 / (4 x 0.2)
    expected = PAPER.c_d_pi2_lr / (4 * (2 * PAPER.c_l_pi4 - PAPER.c_d_pi2_hr))
    assert expected == pytest.approx(25.0)
    assert summary['headline']['re_f_star'] == pytest.approx(expected, rel=1e-6)
    assert sorted(os.path.basename(f) for f in summary['files']) == \
        ['paper_results.json', 'table1.csv', 'table1.md']
    table = (tmp_path / 'out' / 'table1.md').read_text(encoding='utf-8').splitlines()
    rows = [[cell.strip() for cell in line.strip('|').split('|')] for line in table[2:]]
    paper_column = [row[2] for row in rows if row[2]]
    assert paper_column == ['25', '0.2', '2.5']
    assert [row[3] for row in rows if row[3]] == \
        [v for key in ('re_f_star', 'st_star') for v, _ in TABLE_1[key][1]]
    text = format_summary(summary)
    assert 'paper*: 25' in text and 'paper*: 2.5' in text and 'paper*: 0.2' in text


def test_pipeline_imports_no_command_line_module():
    code = ('import sys, flapping_ros.paper.pipeline; '
            'print(sorted(m for m in sys.modules if m.startswith("flapping_ros.cli")))')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == '[]'
