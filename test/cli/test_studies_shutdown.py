"""A study on a local Dask cluster ends cleanly: no leaked-semaphore warning, no traceback,
no worker left behind, after a normal exit and after SIGTERM in the middle of the work."""
import signal

import psutil
import pytest
from helpers.processes import venv_bin

NOISE = ('leaked semaphore', 'resource_tracker', 'Traceback')


def _uncertainty(tmp_path, samples, progress):
    dist = tmp_path / 'd.yaml'
    dist.write_text('c_l_i: {normal: [5.0, 0.1]}\n')
    return [venv_bin('flapping-ros'), 'uncertainty', '--distribution', str(dist), '--samples',
            str(samples), '--n-re-f', '1', '--re-f-min', '1e4', '--re-f-max', '1e4',
            '--no-fold', '--workers', '2', '--out', str(tmp_path / 'u')] + \
        ([] if progress else ['--no-progress'])


def _gone(children, timeout=60):
    _, alive = psutil.wait_procs(children, timeout=timeout)
    return alive


@pytest.mark.slow
def test_normal_exit_has_no_semaphore_warning(tmp_path, launch):
    study = launch(_uncertainty(tmp_path, 16, progress=False))  # 2 tasks: the cluster starts
    assert study.wait(300) == 0, study.output
    study._reader.join(30)  # the resource tracker (if any) writes after the main process ends
    assert not [w for w in NOISE if w in study.output], study.output
    assert (tmp_path / 'u' / 'bands.csv').is_file()


@pytest.mark.slow
def test_sigterm_closes_the_cluster_without_leaks(tmp_path, launch):
    study = launch(_uncertainty(tmp_path, 64, progress=True))
    study.wait_for(r'uncertainty \[', timeout=240)  # drawn once the workers have the tasks
    children = psutil.Process(study.pid).children(recursive=True)
    assert len(children) >= 2  # the two Dask workers (and their nannies)
    study.signal(signal.SIGTERM)
    assert study.wait(120) == 143, study.output
    assert _gone(children) == []
    study._reader.join(30)
    assert not [w for w in NOISE if w in study.output], study.output
