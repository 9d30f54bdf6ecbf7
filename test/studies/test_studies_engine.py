"""The Dask engine: identical numbers for any worker count and for an external scheduler;
everything it starts listens on loopback only, with no dashboard."""
import logging

import numpy as np
import pytest

from flapping_ros.model.constants import PAPER
from flapping_ros.studies.engine import Engine, check_scheduler_address
from flapping_ros.studies.global_sensitivity import ConstantsModel, sobol_indices
from flapping_ros.studies.uncertainty import ConstantsDistribution, propagate
from flapping_ros.util.errors import FlappingInputError

DIST = ConstantsDistribution(('c_l_i', 'c_d_pi2_hr'), PAPER, 'independent',
                             specs={'c_l_i': ('normal', 5.0, 0.3),
                                    'c_d_pi2_hr': ('uniform', 1.75, 1.85)})
RE_F = np.array([50.0, 1.0e4])


def _study(engine):
    unc = propagate(DIST, 1.0, 1.0, RE_F, samples=6, seed=9, fold=False, engine=engine, chunk=2)
    bounds = {'c_d_pi2_hr': (1.7, 1.9), 'c_l_pi4': (0.98, 1.02)}
    sob = sobol_indices(ConstantsModel(tuple(bounds), PAPER, outputs=('tau_star', 're_f_star')),
                        bounds, n=16, seed=3, engine=engine, chunk=8)
    return unc, sob


def _same(a, b):
    (ua, sa), (ub, sb) = a, b
    for name in ('samples', 'strouhal', 're_u', 'tau_prime', 're_f_star'):
        x, y = getattr(ua, name), getattr(ub, name)
        assert np.array_equal(x, y, equal_nan=True), name
    assert sa.indices == sb.indices


def _listening_addresses():
    import os

    import psutil

    me = psutil.Process(os.getpid())
    found = []
    for proc in [me] + me.children(recursive=True):
        try:
            found += [c.laddr.ip for c in proc.net_connections(kind='inet')
                      if c.status == psutil.CONN_LISTEN]
        except psutil.Error:
            pass
    return found


@pytest.fixture(scope='module')
def serial():
    return _study(None)


@pytest.mark.slow
def test_one_and_two_workers_and_an_external_cluster_agree(serial):
    from distributed import LocalCluster

    assert np.all(np.isfinite(serial[0].strouhal[:, 1]))  # Re_f = 1e4: flight in every sample
    with Engine(workers=1) as one:
        _same(serial, _study(one))
    with Engine(workers=2) as two:
        info = two.client.scheduler_info()
        assert two.client.scheduler.address.startswith('tcp://127.0.0.1:')
        assert len(info['workers']) == 2
        assert all(addr.startswith('tcp://127.0.0.1:') for addr in info['workers'])
        # every listening socket of this process and its workers is on loopback (the
        # scheduler's small HTTP endpoint included; the dashboard itself is off)
        listening = _listening_addresses()
        assert listening and all(ip == '127.0.0.1' for ip in listening), listening
        _same(serial, _study(two))
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, host='127.0.0.1',
                           dashboard_address=None, silence_logs=logging.ERROR)
    try:
        with Engine(scheduler=cluster.scheduler_address) as external:
            _same(serial, _study(external))
    finally:
        cluster.close()


def test_unreachable_scheduler_is_one_line():
    with pytest.raises(FlappingInputError, match='cannot reach the Dask scheduler'):
        with Engine(scheduler='tcp://127.0.0.1:9'):
            pass


@pytest.mark.parametrize('bad', ['127.0.0.1:8786', 'tcp://host', 'tcp://h:0', 'udp://h:1',
                                 'tcp://h:99999'])
def test_scheduler_address_format(bad):
    with pytest.raises(FlappingInputError, match='tcp://HOST:PORT'):
        check_scheduler_address(bad)
