"""A committed temporary copy of the checkout, for commands that change the repository
(``dvc repro``, ``dvc exp run``) or write into it, so the tests never touch the checkout."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
# a shell without the venv: the commands must not need it on PATH. The machine's OpenBLAS
# settings are kept (OPENBLAS_CORETYPE, e.g. Haswell, chooses its kernels, and kernels round
# differently: a run under another core type than this process's differs in the last bits,
# so byte-for-byte comparisons between the two would fail on a correct result)
PLAIN_ENV = {
    "HOME": str(Path.home()),
    "PATH": "/usr/local/bin:/usr/bin:/bin",
    "DVC_NO_ANALYTICS": "1",
    "LANG": "C.UTF-8",
    **{k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")},
}


def copy_checkout(dst: Path, edit: dict[str, object] | None = None, src: Path = ROOT) -> Path:
    """A committed copy of the checkout (its tracked and untracked-but-not-ignored files, the
    DVC cache and outputs), with the venv linked and params.yaml edited by ``edit``; ``src``:
    another copy to copy from (e.g. the session's built pipeline, tests/conftest.py)."""
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard", "-z"],
        cwd=src,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split("\0")
    for f in filter(None, files):
        path = src / f
        if path.is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, dst / f)
    for d in ("results", "figures", "recordings", "build/notebooks", "report/generated"):
        if (src / d).is_dir():
            shutil.copytree(src / d, dst / d, dirs_exist_ok=True)
    if (src / "report/report.pdf").is_file():
        shutil.copy2(src / "report/report.pdf", dst / "report/report.pdf")
    if (src / ".dvc" / "cache").is_dir():  # a fresh clone has none until dvc repro ran
        shutil.copytree(src / ".dvc" / "cache", dst / ".dvc" / "cache", dirs_exist_ok=True)
    (dst / ".venv").symlink_to(ROOT / ".venv")
    if edit:
        d = yaml.safe_load((dst / "params.yaml").read_text())
        for k, v in edit.items():
            sec, key = k.split(".")
            d[sec][key] = v
        (dst / "params.yaml").write_text(yaml.safe_dump(d, sort_keys=False))
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", "init", "-q"], cwd=dst, check=True)
    subprocess.run(["git", "add", "-A"], cwd=dst, check=True)
    subprocess.run([*git, "commit", "-qm", "copy"], cwd=dst, check=True)
    return dst
