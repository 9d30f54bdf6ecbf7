"""``ruff check .`` on the repository is clean (ruff.toml: pycodestyle, pyflakes, import order).

The same check as ``make lint``; ruff is pinned in requirements-dev.txt and constraints.txt.
"""
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUFF = os.path.join(os.path.dirname(sys.executable), 'ruff')


def _ruff(*args, cwd=REPO):
    return subprocess.run([RUFF, 'check', '--no-cache', *args], cwd=cwd, capture_output=True,
                          text=True, timeout=120)


def test_ruff_is_clean_on_the_repository():
    result = _ruff('.')
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_with_the_project_config_finds_a_fault(tmp_path):
    # The check can fail: the repo's ruff.toml on a file with an unused import and a long line.
    (tmp_path / 'ruff.toml').write_text(open(os.path.join(REPO, 'ruff.toml')).read())
    (tmp_path / 'bad.py').write_text('import os\n' + 'x = ' + '1 + ' * 30 + '1\n')
    result = _ruff('.', cwd=tmp_path)
    assert result.returncode == 1
    assert 'F401' in result.stdout and 'E501' in result.stdout, result.stdout
