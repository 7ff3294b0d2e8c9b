import os
import tempfile

import pytest

# One private cache per test session: tests never read a developer's cache, and never write it.
os.environ.setdefault("PLANEXEC_CACHE_DIR", tempfile.mkdtemp(prefix="planexec-test-cache-"))

from planexec_env.domains.delivery import DOMAIN_FILE, RUNNING_EXAMPLE  # noqa: E402


@pytest.fixture(scope="session")
def domain_file():
    return str(DOMAIN_FILE)


@pytest.fixture(scope="session")
def example_task():
    from planexec_env.task import load_task

    return load_task(DOMAIN_FILE, RUNNING_EXAMPLE)
