"""The pipeline built once per test session, for the tests that read its outputs (the PDF,
the recordings, the results) or copy it (the README's lines)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

# before numpy is imported here and in the workers pytest-xdist starts (they inherit it):
# one BLAS thread per process, as `import icmpc` sets it (see lib/icmpc/__init__.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest

from .checkout import PLAIN_ENV, ROOT, copy_checkout

#: the pipeline's parameters, but the comparison's sweep cheaper (its default, 1,000 uniform
#: starts per task and 10 x 10 grids, is about four of the cold pipeline's six minutes)
SMALL_BUILD = {
    "comparison.volume_starts": 150,
    "comparison.grid": 6,
    "comparison.timing_states": 30,
    "comparison.batch_starts": 5_000,
    "comparison.tube_volume_lps": 40,
    "comparison.pairs": {"starts": 30, "seed": 1},
}


#: modules whose tests read the built pipeline through a fixture pytest cannot see statically
PIPELINE_MODULES = ("test_readme", "test_report_layout")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``--dist loadgroup``), the tests that use one costly session
    fixture run in one worker, which builds it once: the pipeline (a small `dvc repro`) and
    the study's small tasks."""
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if "pipeline" in names or module in PIPELINE_MODULES:
            item.add_marker(pytest.mark.xdist_group("pipeline"))
        elif "small_cases" in names:
            item.add_marker(pytest.mark.xdist_group("small_cases"))


@pytest.fixture(scope="session")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The checkout itself when its pipeline is up to date (`make report` ran: nothing is
    rebuilt), else a committed copy of it (:func:`copy_checkout`) with the comparison's sweep
    made cheaper (:data:`SMALL_BUILD`), built by `dvc repro` as `make report` runs it. The
    checkout is never written."""
    dvc = str(Path(sys.executable).parent / "dvc")
    st = subprocess.run([dvc, "status"], cwd=ROOT, env=PLAIN_ENV, capture_output=True, text=True)
    if st.returncode == 0 and "up to date" in st.stdout:
        return ROOT
    repo = copy_checkout(tmp_path_factory.mktemp("pipeline") / "repo", SMALL_BUILD)
    res = subprocess.run([dvc, "repro"], cwd=repo, env=PLAIN_ENV, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return repo


@pytest.fixture(scope="session")
def small_cases() -> list[object]:
    """The study's tasks with a short horizon (:func:`tests.test_study.small_params`), built
    once for every module that uses them (designs and tubes take seconds each)."""
    from icmpc.sections import comparison

    from .test_study import small_params

    return list(comparison.cases(small_params()))
