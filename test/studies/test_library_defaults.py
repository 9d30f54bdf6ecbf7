"""Library defaults that are safe in a notebook: one process, no progress bar, any start method."""
import inspect
import json
import subprocess
import sys
import textwrap

import pytest

from flapping_ros.paper import data as paper_data
from flapping_ros.studies import bifurcation, parameter_maps, sensitivity, stepwise_sweeps
from flapping_ros.util import progress

PARALLEL = [parameter_maps.compute_parameter_maps, bifurcation.fold_map,
            sensitivity.sensitivity_scores, stepwise_sweeps.stepwise_sweep,
            paper_data.trajectories, paper_data.terminal_curve]


@pytest.mark.parametrize('func', PARALLEL, ids=lambda f: f.__name__)
def test_studies_default_to_one_process_and_no_progress_bar(func):
    params = inspect.signature(func).parameters
    assert params['workers'].default == 1
    assert params['progress'].default is False


def test_task_maps_default_to_this_process():
    for func in (progress.map_tasks, progress.map_tasks_reporting):
        assert inspect.signature(func).parameters['workers'].default == 1


SPAWN_SCRIPT = textwrap.dedent('''
    import json
    import multiprocessing
    import sys

    import numpy as np

    from flapping_ros.studies.parameter_maps import compute_parameter_maps
    from flapping_ros.util.progress import Progress, map_tasks_reporting


    def counted(n, report):
        for _ in range(n):
            report(1)
        return n * n


    if __name__ == '__main__':
        multiprocessing.set_start_method('spawn')
        grid = dict(masses=(1.0,), amplitudes=np.array([0.5, 1.0]),
                    re_f=np.array([15.0, 2.0e3]), map_masses=np.array([1.0]),
                    map_amplitudes=np.array([1.0]), rows_per_task=1)
        two = compute_parameter_maps(workers=2, **grid).strouhal
        one = compute_parameter_maps(workers=1, **grid).strouhal
        bar = Progress(5, 'count', enabled=False)
        squares = map_tasks_reporting(counted, [(2,), (3,)], workers=2, progress=bar)
        json.dump({'same': bool(np.array_equal(one, two)),
                   'stationary': bool(np.isinf(one[0, :, 0]).all()),
                   'flight': bool(np.isfinite(one[0, :, 1]).all()), 'squares': squares,
                   'reported': bar.done, 'method': multiprocessing.get_start_method()},
                  sys.stdout)
''')


def test_process_pools_work_under_the_spawn_start_method(tmp_path):
    # No forced fork: with spawn, tasks and functions are pickled and the module re-imported.
    script = tmp_path / 'spawned.py'
    script.write_text(SPAWN_SCRIPT)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result == {'same': True, 'stationary': True, 'flight': True, 'squares': [4, 9],
                      'reported': 5, 'method': 'spawn'}
