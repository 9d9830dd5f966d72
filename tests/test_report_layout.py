"""The report's layout, read from the built report (issue 17, item 8).

- no overfull box above 1 pt in the LaTeX log (an hbox sticking into the margin, a vbox or a
  float taller than the page, e.g. a caption printed over the page number);
- no page more than a third empty: the longest run of blank pixel rows inside the text
  block (the page number below it not counted), over the text block's height, from the page
  rendered by ``pdftoppm``; the last page is exempt (the document ends where it ends).

The text block's position is not assumed: ``report.tex`` writes it to the log
(``icmpc-layout: paperheight=..., top=..., textheight=...``). The measures are checked on a
small document built here with known content; the report checked is the pipeline's built one
(``tests/conftest.py``'s ``pipeline``), or, with ``ICMPC_REPORT_DIR`` set, the ``report/``
folder it names (an ad-hoc ``icmpc report`` build).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

#: an overfull box up to this size is invisible in print (LaTeX's own \hfuzz is 0.1 pt)
MAX_OVERFULL_PT = 1.0
#: a page may be at most this share empty
MAX_EMPTY = 1.0 / 3.0
#: the resolution of the rendered pages: 1 pixel row is 0.7 mm, far below a text line
DPI = 36

_OVERFULL = re.compile(r"Overfull \\([hv])box \(([0-9.]+)pt too (?:wide|high)\)[^\n]*")
_FLOAT = re.compile(r"Float too large for page by ([0-9.]+)pt on input line (\d+)")
_LAYOUT = re.compile(
    r"icmpc-layout: paperheight=([0-9.]+)pt,\s*top=([0-9.]+)pt,\s*textheight=([0-9.]+)pt"
)
_LINE = re.compile(r"(?:detected at line|in paragraph at lines) (\d+)")


def overfull_boxes(log: str, limit: float = MAX_OVERFULL_PT) -> list[str]:
    """The overfull boxes (and floats too large for the page) above ``limit`` pt in a LaTeX
    log, each as a line naming its kind, size and the file it occurred in."""
    out = []
    for m in _OVERFULL.finditer(log):
        if float(m.group(2)) > limit:
            out.append(f"{m.group(1)}box {m.group(2)} pt ({_where(log, m.start())}): {m.group(0)}")
    for m in _FLOAT.finditer(log):
        if float(m.group(1)) > limit:
            out.append(f"float {m.group(1)} pt ({_where(log, m.start())}): {m.group(0)}")
    return out


def _where(log: str, pos: int) -> str:
    """Where the box is, as a hint: after which page (``[12``) and in or after which file
    LaTeX opened last before ``pos`` (``(./sections/x.tex``)."""
    files = re.findall(r"\((\./[^\s()]+\.tex)", log[:pos])
    pages = re.findall(r"\[(\d+)", log[:pos])
    page = f"near page {int(pages[-1]) + 1}, " if pages else ""
    return page + "in or after " + (files[-1] if files else "report.tex")


def text_block(log: str) -> tuple[float, float]:
    """(top, height) of the text block as fractions of the page height, from the line
    ``report.tex`` writes to the log."""
    m = _LAYOUT.search(log)
    if m is None:
        raise LookupError("the log has no 'icmpc-layout:' line (report.tex writes it)")
    paper, top, height = (float(g) for g in m.groups())
    return top / paper, height / paper


def _pgm(path: Path) -> np.ndarray:
    """A binary (P5) greyscale image as an array."""
    data = path.read_bytes()
    fields = re.match(rb"P5\s+(?:#[^\n]*\n\s*)*(\d+)\s+(\d+)\s+(\d+)\s", data)
    if fields is None:
        raise ValueError(f"{path} is not a binary PGM file")
    w, h, maxval = (int(x) for x in fields.groups())
    dtype = np.uint8 if maxval < 256 else np.dtype(">u2")
    return np.frombuffer(data[fields.end() :], dtype=dtype, count=w * h).reshape(h, w)


def empty_shares(pdf: Path, top: float, height: float, workdir: Path) -> list[float]:
    """Per page, the longest run of blank pixel rows inside the text block over the block's
    height (0: no blank band; 1: an empty page). A row is blank when no pixel in it is darker
    than light grey."""
    prefix = workdir / "page"
    subprocess.run(
        ["pdftoppm", "-r", str(DPI), "-gray", str(pdf), str(prefix)],
        check=True,
        capture_output=True,
    )
    out = []
    for page in sorted(workdir.glob("page-*.pgm"), key=lambda p: int(p.stem.split("-")[-1])):
        img = _pgm(page)
        rows = img.shape[0]
        lo, hi = round(top * rows), round((top + height) * rows)
        ink = (img[lo:hi] < 200).any(axis=1)
        longest = run = 0
        for has_ink in ink:
            run = 0 if has_ink else run + 1
            longest = max(longest, run)
        out.append(longest / max(hi - lo, 1))
    return out


def test_overfull_boxes_are_found_above_the_limit():
    log = (
        "(./sections/a.tex\nOverfull \\hbox (18.65509pt too wide) detected at line 20\n"
        "Overfull \\hbox (0.4pt too wide) in paragraph at lines 3--4\n)"
        "(./sections/b.tex [12]\nOverfull \\vbox (48.21419pt too high) has occurred while "
        "\\output is active []\nLaTeX Warning: Float too large for page by 3.5pt on input "
        "line 88.\n)"
    )
    found = overfull_boxes(log)
    assert [f.split(" (")[0] for f in found] == [
        "hbox 18.65509 pt",
        "vbox 48.21419 pt",
        "float 3.5 pt",
    ]
    assert "./sections/a.tex" in found[0] and "./sections/b.tex" in found[1]
    assert overfull_boxes(log, limit=50.0) == []
    assert overfull_boxes("Underfull \\hbox (badness 10000) in paragraph at lines 1--2") == []


def test_text_block_is_read_from_the_log():
    log = "icmpc-layout: paperheight=845.04684pt,\n  top=65.20209pt, textheight=714.64258pt"
    top, height = text_block(log)
    assert top == pytest.approx(65.20209 / 845.04684)
    assert height == pytest.approx(714.64258 / 845.04684)
    with pytest.raises(LookupError, match="icmpc-layout"):
        text_block("no such line")


_SAMPLE = r"""\documentclass[11pt,a4paper]{article}
\usepackage[margin=2.3cm]{geometry}
\AtBeginDocument{\typeout{icmpc-layout: paperheight=\the\paperheight,
  top=\the\dimexpr 1in+\topmargin+\headheight+\headsep\relax, textheight=\the\textheight}}
\newcommand{\block}[1]{\noindent\rule{\linewidth}{#1\textheight}\par}
\begin{document}
\block{0.98}\newpage
\block{0.3}\vspace*{0.4\textheight}\block{0.25}\newpage
\block{0.5}
\end{document}
"""


@pytest.mark.skipif(
    shutil.which("pdflatex") is None or shutil.which("pdftoppm") is None,
    reason="pdflatex and pdftoppm (TeX Live, poppler-utils: make setup installs them) are needed",
)
def test_empty_share_of_pages_with_known_blanks(tmp_path):
    """Three pages: full; ink, a 0.4-high gap, ink; half. The measure finds each gap."""
    (tmp_path / "s.tex").write_text(_SAMPLE)
    subprocess.run(
        ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "s.tex"],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    top, height = text_block((tmp_path / "s.log").read_text())
    shares = empty_shares(tmp_path / "s.pdf", top, height, tmp_path)
    assert len(shares) == 3
    assert shares[0] < 0.03
    assert shares[1] == pytest.approx(0.4, abs=0.03)
    assert shares[2] == pytest.approx(0.5, abs=0.03)


@pytest.fixture(scope="module")
def built_report(request: pytest.FixtureRequest) -> Path:
    """The built report's folder (``report/``, with ``report.log`` and ``report.pdf``)."""
    env = os.environ.get("ICMPC_REPORT_DIR")
    folder = Path(env) if env else Path(request.getfixturevalue("pipeline")) / "report"
    missing = [f for f in ("report.log", "report.pdf") if not (folder / f).is_file()]
    if missing:
        pytest.skip(
            f"no built report in {folder} ({', '.join(missing)} missing): a report restored "
            "from the DVC cache has no LaTeX log; build it with `icmpc report`"
        )
    return folder


def test_report_has_no_overfull_box(built_report):
    found = overfull_boxes((built_report / "report.log").read_text(errors="replace"))
    assert not found, "overfull boxes above 1 pt:\n" + "\n".join(found)


def test_no_report_page_is_more_than_a_third_empty(built_report, tmp_path):
    if shutil.which("pdftoppm") is None:
        pytest.skip("pdftoppm (poppler-utils: make setup installs it) is needed")
    top, height = text_block((built_report / "report.log").read_text(errors="replace"))
    shares = empty_shares(built_report / "report.pdf", top, height, tmp_path)
    empty = [(k + 1, round(s, 2)) for k, s in enumerate(shares[:-1]) if s > MAX_EMPTY]
    assert not empty, f"pages more than a third empty (page, empty share): {empty}"


ROOT = Path(__file__).resolve().parents[1]


def test_parameter_tables_shared_keys_once_and_no_raw_names():
    """The appendix's parameter tables (from this checkout's params.yaml): the shared keys in
    their own table only, a mapping one row per entry, the labels in words (no identifier
    with an underscore outside the key column), the software settings left out."""
    from icmpc import report

    shared, own = report.own_params(ROOT)
    assert set(shared) == {"dt", "x_max", "u_max"}
    table = report.shared_params_table(shared)
    assert table.count(r"\texttt{dt}") == 1
    for sec, prm in own.items():
        assert not set(prm) & set(shared), sec
        tex = report.params_table(sec, prm)
        rows = [r for r in tex.splitlines() if r.endswith(r"\\") and " & " in r][1:]
        assert rows, sec
        for row in rows:
            label, key, _ = row.split(" & ", 2)
            words = re.sub(r"\$[^$]*\$", "", label)  # the label outside its math
            assert "_" not in words, (sec, label)
            assert key.startswith(r"\texttt{"), (sec, row)
        assert "scheduler" not in tex and "workers" not in tex, sec
    cmp_tex = report.params_table("comparison", own["comparison"])
    assert r"\texttt{seed.v}" in cmp_tex and "2-D problem: speed" in cmp_tex
    assert "random seed of the speed sequence" not in cmp_tex
    assert "random seed of the speed sequence" in report.params_table("robust_ic", own["robust_ic"])
    # the comparison's references, the same as the tracking IC's: one row pointing there
    refs = ["line", "circle", "figure_eight"]
    short = report.params_table(
        "comparison", {k: v for k, v in own["comparison"].items() if k not in refs}, refs
    )
    row = next(r for r in short.splitlines() if r.startswith("the references"))
    assert "(line, circle, figure eight)" in row and r"Table~\ref{tab:params-ic_tracking}" in row
    assert r"\texttt{line.e\_max}" not in short


def test_prose_macros_name_values_in_words():
    from icmpc import report

    assert report.fmt_prose("figure_eight") == r"\text{figure eight}"
    assert (
        report.fmt_prose({"size": 2.0, "period": 40.0})
        == r"\text{size} = 2\,\text{m},\ \text{period} = 40\,\text{s}"
    )
    assert report.fmt_prose({"N": 10}) == r"\text{N} = 10"  # no unit, none printed
    assert report.fmt_prose([-5.0, 4.2]) == report.fmt_param([-5.0, 4.2])
