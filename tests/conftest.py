import os
import tempfile

import pytest

# One private, empty cache per test session, whatever the caller's environment says: tests
# never read a developer's (or an earlier session's) cache, so a warm cache cannot hide what a
# fresh clone meets, and they never write it. pytest-xdist's workers (make test runs -n 2)
# inherit the controller's environment and share its session cache.
_SESSION = "PLANEXEC_TEST_SESSION_CACHE"
if not (os.environ.get("PYTEST_XDIST_WORKER") and os.environ.get(_SESSION)):
    os.environ[_SESSION] = tempfile.mkdtemp(prefix="planexec-test-cache-")
os.environ["PLANEXEC_CACHE_DIR"] = os.environ[_SESSION]

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE  # noqa: E402


@pytest.fixture(scope="session")
def domain_file():
    return str(DOMAIN_FILE)


@pytest.fixture(scope="session")
def example_task():
    from planexec_env.task import load_task

    return load_task(DOMAIN_FILE, RUNNING_EXAMPLE)


@pytest.fixture
def deadline_example(tmp_path):
    """``deadline_example(t)``: the running example with its delivery to wp1 due at ``t`` (a
    TIL deletes ``(delivery_destination wp1)``), written to a file; returns its path."""
    def write(deadline) -> str:
        path = tmp_path / f"deadline_{deadline}.pddl"
        path.write_text(RUNNING_EXAMPLE.read_text().replace(
            "(delivery_destination wp1)", f"(delivery_destination wp1) (at {deadline} (not "
            "(delivery_destination wp1)))"))
        return str(path)
    return write
