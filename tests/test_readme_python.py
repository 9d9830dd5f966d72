"""The README's Python examples run as printed, building on each other as a reader runs them,
and print what they say (the shell lines are tested in tests/test_readme.py)."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_examples_run():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) >= 3, "the README's python examples are missing"
    out = io.StringIO()
    ns: dict[str, object] = {}
    with contextlib.redirect_stdout(out):
        for block in blocks:  # the blocks build on each other, as a reader runs them
            exec(compile(block, "README.md", "exec"), ns)
    text = out.getvalue()
    assert "Omega_max vertices" in text and "C_10 vertices" in text
    assert "K = [[-0.917" in text  # dlqr with Q = I, R = 1 at dt = 0.1, report sign
    run = ns["run"]
    assert abs(run.state[-1]).max() < 1e-3  # type: ignore[attr-defined]
    # the tracking IC: c starts above 0, never increases, the full error goes to 0
    trk = ns["trk"]
    c = trk.c  # type: ignore[attr-defined]
    assert c[0] > 0 and np.all(np.diff(c) <= 1e-9)
    assert abs(trk.error[-1]).max() < 1e-3  # type: ignore[attr-defined]
    assert "remainder bound w_max" in text and "regions; c(x0) = 0.89" in text
