"""Shared fixtures: each engine's world is loaded once per test session."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import tiers
from loopback import session_config
from reaper import _children_die_with_the_tests  # noqa: F401 (autouse, every test)
from served_run import judged_run, served_run  # noqa: F401 (the gate's and the lab's tests)
from tiers import _kernel_guard  # noqa: F401 (autouse, every test)

from models.vocab import ENGINES
from sims.engines.base import Engine
from sims.task.evaluator import make_engine


def pytest_addoption(parser: pytest.Parser) -> None:
    tiers.add_option(parser)


def pytest_make_parametrize_id(config: pytest.Config, val: object, argname: str) -> str | None:
    """Encoded messages (which hold a fresh nonce and expiry) get an id of their size, so
    that every process of a parallel run collects the same test names."""
    if isinstance(val, bytes):
        return f"{argname}-{len(val)}B"
    return None


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    tiers.deselect(config, items)


@pytest.fixture(scope="session", params=ENGINES)
def engine(request: pytest.FixtureRequest) -> Iterator[Engine]:
    """One loaded engine per kind for the whole test run (every episode resets it)."""
    e = make_engine(request.param)
    yield e
    e.close()


# --- real Zenoh on loopback, real worker processes ----------------------------------

import contextlib  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402

import zenoh  # noqa: E402

from models.wire.keys import WORKER_TOKEN  # noqa: E402
from runtime.zenoh_cli import free_endpoint  # noqa: E402


@pytest.fixture
def endpoint() -> str:
    return free_endpoint()


@pytest.fixture
def endpoint2() -> str:
    """A second free loopback endpoint, for a process that listens too."""
    return free_endpoint()


@pytest.fixture
def peer(endpoint: str):
    """Open more sessions that connect to the test's endpoint: ``with peer() as s: ...``."""
    return lambda: zenoh.open(session_config(connect=[endpoint]))


@pytest.fixture
def zsession(endpoint: str) -> Iterator[zenoh.Session]:
    """A session that listens on a fresh loopback port; workers connect to it."""
    with zenoh.open(session_config(listen=[endpoint])) as session:
        yield session


class Workers:
    """Start real ``dualsim-worker`` processes and wait for their liveliness tokens."""

    def __init__(self, session: zenoh.Session, endpoint: str) -> None:
        self.session, self.endpoint = session, endpoint
        self.procs: dict[str, subprocess.Popen] = {}
        self._alive: set[str] = set()
        self._cond = threading.Condition()
        self._sub = session.liveliness().declare_subscriber(
            WORKER_TOKEN.wildcard(), self._on_token, history=True
        )

    def _on_token(self, sample: zenoh.Sample) -> None:
        worker = WORKER_TOKEN.parse(str(sample.key_expr))["worker"]
        with self._cond:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(worker)
            else:
                self._alive.discard(worker)
            self._cond.notify_all()

    def start(
        self, worker_id: str, engine: str = "mujoco", role: str = "primary"
    ) -> subprocess.Popen:
        cmd = [
            sys.executable,
            "-m",
            "sims.worker",
            "--engine",
            engine,
            "--role",
            role,
            "--id",
            worker_id,
            "-e",
            self.endpoint,
        ]
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )  # an unread pipe would block it
        self.procs[worker_id] = proc
        self.wait(lambda alive: worker_id in alive, f"worker {worker_id} to join")
        return proc

    def wait(self, predicate, what: str, timeout: float = 60.0) -> None:
        with self._cond:
            if not self._cond.wait_for(lambda: predicate(self._alive), timeout):
                raise AssertionError(f"timed out waiting for {what}")

    def close(self) -> None:
        self._sub.undeclare()
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.terminate()
        for proc in self.procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(10)
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture
def workers(zsession: zenoh.Session, endpoint: str) -> Iterator[Workers]:
    w = Workers(zsession, endpoint)
    try:
        yield w
    finally:
        w.close()


# --- a secure multi-process deployment on loopback, and the fault table --------------

from pathlib import Path  # noqa: E402

BIN = Path(sys.executable).parent


class Router:
    """A ``dualsim-router`` process with a deployment's config, on a loopback TLS port.

    ``directory`` is a deployment of :func:`write_deployment`: a bundle per identity."""

    def __init__(self, directory: Path, endpoint: str) -> None:
        self.directory, self.endpoint = directory, endpoint
        self.proc: subprocess.Popen | None = None

    def config(self, name: str) -> Path:
        """The Zenoh config of the bundle ``name`` (``worker``, ``bridge.nao``, ...)."""
        return self.directory / name / "zenoh.json5"

    def start(self) -> None:
        cmd = [
            str(BIN / "dualsim-router"),
            "-c",
            str(self.config("router")),
            "-l",
            self.endpoint,
        ]
        self.proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        )
        for line in self.proc.stderr:  # the router's own word that it is up
            if " up" in line:
                threading.Thread(target=self.proc.stderr.read, daemon=True).start()
                return
        raise AssertionError(f"router did not start (exit {self.proc.wait()})")

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def secure_router(tmp_path: Path, endpoint: str) -> Iterator[Router]:
    """The ``secure`` profile written for a loopback router (bundles for the robots
    ``nao`` and ``mock1`` and the operator ``operator``), and the router running."""
    from deploy.authority import write_deployment  # here: the red-team files run on main too

    tls = endpoint.replace("tcp/", "tls/")
    directory = tmp_path / "pki"
    write_deployment(directory, "secure", tls, [], robots=("nao", "mock1"))
    router = Router(directory, tls)
    router.start()
    try:
        yield router
    finally:
        router.stop()


@pytest.fixture
def make_router() -> Iterator:
    """``make_router(directory, endpoint)`` -> a Router (not started); all stopped at the end."""
    made: list[Router] = []

    def make(directory: Path, endpoint: str) -> Router:
        made.append(Router(directory, endpoint))
        return made[-1]

    yield make
    for router in made:
        router.stop()


#: The fault rows every test reported, gathered from the reports (so from every process
#: of a parallel run too).
FAULTS: list[dict] = []
#: Figures a test reports for the people who read the run (never asserted on).
FIGURES: list[str] = []


@pytest.fixture
def fault_table(request: pytest.FixtureRequest) -> Iterator[list[dict]]:
    """Fault tests add a row each: fault, survived, evaluations lost and duplicated,
    robot moves without a ticket. The table is printed at the end of the run."""
    rows: list[dict] = []
    yield rows
    request.node.user_properties.extend(("fault", row) for row in rows)


@pytest.fixture
def figures(request: pytest.FixtureRequest) -> Iterator[list[str]]:
    """Lines of figures a test measured on the way; printed at the end of the run."""
    lines: list[str] = []
    yield lines
    request.node.user_properties.extend(("figure", line) for line in lines)


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.when != "teardown":
        return
    for name, value in report.user_properties:
        if name == "fault":
            FAULTS.append(value)
        elif name == "figure":
            FIGURES.append(value)


def pytest_terminal_summary(terminalreporter) -> None:
    """The figures, and the fault table; ``-`` where a fault does not concern that figure
    (no evaluations in a robot fault, no robot in an evolution fault)."""
    if FIGURES:
        terminalreporter.write_sep("-", "figures measured on the way")
        for line in FIGURES:
            terminalreporter.write_line(line)
    if not FAULTS:
        return

    def cell(row: dict, key: str) -> str:
        return str(row[key]) if key in row else "-"

    def total(key: str) -> str:
        measured = [r[key] for r in FAULTS if key in r]
        return f"{sum(measured)} (over {len(measured)})"

    tr = terminalreporter
    tr.write_sep("-", "fault injection")
    tr.write_line(f"{'fault':<64} {'survived':>8} {'lost':>5} {'dup':>4} {'unticketed':>10}")
    for row in FAULTS:
        tr.write_line(
            f"{row['fault']:<64} {'yes' if row['survived'] else 'NO':>8} "
            f"{cell(row, 'lost'):>5} {cell(row, 'duplicated'):>4} "
            f"{cell(row, 'unticketed_moves'):>10}"
        )
    tr.write_line(
        f"{len(FAULTS)} faults injected, {sum(r['survived'] for r in FAULTS)} survived; "
        f"evaluations lost {total('lost')}, duplicated {total('duplicated')}; "
        f"robot moves without a ticket {total('unticketed_moves')}"
    )
