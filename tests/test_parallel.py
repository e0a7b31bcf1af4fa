"""Dask scale-out on a LocalCluster (loopback only): same results as serial, survives a dead worker."""

import os
import sqlite3
import threading
import time

import numpy as np
import pytest

from workbench.errors import InputError

pytest.importorskip("distributed", reason="install the dask extra: pip install '.[dask]'")

from workbench.optimize import run_study  # noqa: E402
from workbench.parallel import DaskExecutor, SerialExecutor, design_chunks, frequency_sweep  # noqa: E402
from workbench.study import load_study  # noqa: E402
from workbench.vehicle import Design  # noqa: E402
from workbench.settings import Execution, TimeFidelity

STUDY = """
[study]
name = "par"
[fidelity]
method = "time"
realizations = 3
seed = 3
[optimizer]
population = 8
generations = 8
seed = 5
stall_generations = 30
[designs_of_interest]
realizations = 4
"""


@pytest.fixture(scope="module")
def pool():
    p = DaskExecutor("local", n_workers=2)
    yield p
    p.close()


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    path = tmp_path_factory.mktemp("par") / "par.toml"
    path.write_text(STUDY)
    return load_study(path)


@pytest.fixture(scope="module")
def serial(study, tmp_path_factory):
    return run_study(study, out=tmp_path_factory.mktemp("serial"), progress=False)


def test_chunks_are_aligned():
    chunks = design_chunks(20, 2)
    assert [(c.start, c.stop) for c in chunks] == [(0, 12), (12, 20)]
    assert all(c.start % 4 == 0 for c in design_chunks(37, 3))


def test_dask_study_equals_serial(pool, study, serial, tmp_path):
    par = run_study(study, out=tmp_path / "dask", progress=False, pool=pool)
    # Same numbers bit for bit: each design is computed in the same batch composition as serially.
    assert np.array_equal(par.front_X, serial.front_X) and np.array_equal(par.front_F, serial.front_F)


def test_frequency_sweep_equals_serial(pool):
    rng = np.random.default_rng(0)
    X = Design().to_array() * rng.uniform(0.7, 1.3, (40, 6))
    assert np.array_equal(frequency_sweep(X, pool), frequency_sweep(X, SerialExecutor()))


def test_a_worker_dies_mid_study(pool, study, serial, tmp_path):
    out = tmp_path / "killed"
    result = {}

    def run():
        result["r"] = run_study(study, out=out, progress=False, pool=pool)

    thread = threading.Thread(target=run)
    thread.start()
    deadline = time.time() + 120
    killed = False
    while time.time() < deadline and thread.is_alive() and not killed:
        try:
            with sqlite3.connect(out / "archive.sqlite") as db:
                if db.execute("SELECT COUNT(*) FROM generations").fetchone()[0] >= 2:
                    worker = sorted(pool.client.scheduler_info()["workers"])[0]
                    try:
                        pool.client.run(os._exit, 1, workers=[worker])
                    except Exception:  # noqa: BLE001 - the worker is gone before it can answer
                        pass
                    killed = True
        except sqlite3.Error:
            pass
        time.sleep(0.05)
    thread.join(timeout=300)
    assert killed, "the study finished before a worker could be killed"
    assert "r" in result, "the study did not complete after the worker died"
    assert np.array_equal(result["r"].front_X, serial.front_X)
    with sqlite3.connect(out / "archive.sqlite") as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def test_realization_batches_on_dask_equal_serial(pool):
    # 300 realizations are three periodic blocks of 128; six designs at chunk 2 and one
    # realization are three recurrence blocks. The blocks do not depend on the pool: bit for bit.
    from workbench.evaluation import evaluate
    X = Design().to_array() * np.random.default_rng(4).uniform(0.7, 1.3, (6, 6))
    for designs, realizations, chunk in ((X[:1], 300, 64), (X, 1, 2)):
        fidelity = TimeFidelity(realizations=realizations, seed=9)
        serial_ev = evaluate(designs, fidelity=fidelity, execution=Execution(chunk=chunk))
        dask_ev = evaluate(designs, fidelity=fidelity, execution=Execution(pool=pool, chunk=chunk))
        assert dask_ev.engine == serial_ev.engine
        for name in serial_ev.metrics.__dataclass_fields__:
            assert np.array_equal(getattr(dask_ev.metrics, name), getattr(serial_ev.metrics, name)), name


def test_a_study_on_a_tls_cluster_equals_serial(study, serial, tmp_path):
    # Encrypted and authenticated scale-out: a LocalCluster on loopback with temporary TLS
    # credentials (Dask's Security.temporary) gives the serial front bit for bit.
    pool = DaskExecutor("local-tls", n_workers=2)
    try:
        assert pool.address.startswith("tls://127.0.0.1:")
        par = run_study(study, out=tmp_path / "tls", progress=False, pool=pool)
    finally:
        pool.close()
    assert np.array_equal(par.front_X, serial.front_X) and np.array_equal(par.front_F, serial.front_F)


def test_plain_tcp_beyond_loopback_is_warned_about(monkeypatch):
    # The warning comes before any connection; the client is replaced so that no traffic leaves
    # this machine (only loopback is ever contacted in these tests).
    import distributed

    from workbench import InputError
    from workbench.parallel import SecurityWarning, _loopback

    def refuse(*args, **kwargs):
        raise OSError("not contacted in a test")
    monkeypatch.setattr(distributed, "Client", refuse)
    with pytest.warns(SecurityWarning, match="neither encrypted nor authenticated"):
        with pytest.raises(InputError, match="--dask"):
            DaskExecutor("tcp://192.0.2.7:8786")  # TEST-NET-1: never routed
    assert _loopback("tcp://127.0.0.1:8786") and _loopback("tcp://localhost:8786") and _loopback("tcp://[::1]:1")
    assert not _loopback("tcp://192.0.2.7:8786")


def test_a_mission_study_on_dask_equals_serial(pool, tmp_path):
    """The screened mission study (shrunk): designs × conditions × realizations on the workers give the
    serial front, verified hypervolume and per-condition objectives, bit for bit."""
    from test_conditions import shrunk_mission
    mission = load_study(shrunk_mission("mission-surrogate.toml", tmp_path))
    serial = run_study(mission, out=tmp_path / "serial", progress=False, log=lambda m: None)
    dask = run_study(mission, out=tmp_path / "dask", progress=False, log=lambda m: None, pool=pool)
    np.testing.assert_array_equal(dask.front_F, serial.front_F)
    assert dask.hypervolume["verified"] == serial.hypervolume["verified"]
    assert dask.front_conditions == serial.front_conditions


@pytest.mark.parametrize("address, named", [
    ("tls://127.0.0.1:1", "--dask-tls"),  # a tls:// scheduler without credentials (was a TypeError)
    ("tcp://127.0.0.1:8786x", "PORT from 1 to 65535"),  # not a port (was a ValueError)
    ("tcp://127.0.0.1:0", "PORT from 1 to 65535"), ("tcp://127.0.0.1", "PORT from 1 to 65535"),
    ("udp://127.0.0.1:8786", "tcp://HOST:PORT"),
])
def test_a_bad_scheduler_address_is_refused_by_name(address, named):
    from workbench.parallel import executor
    with pytest.raises(InputError, match="--dask") as info:
        executor(address)
    assert named in str(info.value)


def test_a_peer_that_does_not_speak_dask_is_named_not_a_crash():
    # Something on the address that is not a Dask scheduler: distributed read its bytes as a frame length
    # (a MemoryError of exbibytes, or a ValueError). A loopback server answering garbage, bounded in time.
    import socket
    import threading
    from workbench.parallel import executor
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    server.settimeout(30)

    def answer():
        for _ in range(4):
            try:
                peer, _ = server.accept()
            except OSError:
                return
            with peer:
                peer.sendall(b"\xff" * 64)
    threading.Thread(target=answer, daemon=True).start()
    try:
        with pytest.raises(InputError, match="does not speak Dask's protocol"):
            executor(f"tcp://127.0.0.1:{server.getsockname()[1]}")
    finally:
        server.close()
