# One stage per report section (its notebook, executed by papermill through `icmpc notebook`,
# which checks the parameters first and prints a failure as one line) and the report stage.
# The commands call the set-up's interpreter (.venv/bin/python): no activated venv needed.
# `dvc repro` rebuilds what changed; `dvc exp run -S mpc2.horizon=30` changes one parameter.
stages:
  nominal_ic:
    cmd: .venv/bin/python -m icmpc notebook nominal_ic --out .
    deps: [notebooks/01_nominal_ic.ipynb, lib/icmpc]
    params: [shared, nominal_ic]
    outs: [figures/nominal_ic, recordings/nominal_ic.rrd, results/nominal_ic/sets.json, results/nominal_ic/timing.json, build/notebooks/01_nominal_ic.ipynb]
    metrics: [results/nominal_ic/metrics.json]
    plots:
      - results/nominal_ic/trajectory.csv: {x: t, y: e1}
  robust_ic:
    cmd: .venv/bin/python -m icmpc notebook robust_ic --out .
    deps: [notebooks/02_robust_ic.ipynb, lib/icmpc]
    params: [shared, robust_ic]
    outs: [figures/robust_ic, recordings/robust_ic.rrd, results/robust_ic/sets.json, results/robust_ic/timing.json, build/notebooks/02_robust_ic.ipynb]
    metrics: [results/robust_ic/metrics.json]
    plots:
      - results/robust_ic/trajectory.csv: {x: t, y: e1}
  improved_ic:
    cmd: .venv/bin/python -m icmpc notebook improved_ic --out .
    deps: [notebooks/03_improved_ic.ipynb, lib/icmpc]
    params: [shared, improved_ic]
    outs: [figures/improved_ic, recordings/improved_ic.rrd, results/improved_ic/sets.json, results/improved_ic/timing.json, build/notebooks/03_improved_ic.ipynb]
    metrics: [results/improved_ic/metrics.json]
    plots:
      - results/improved_ic/trajectory.csv: {x: t, y: e1}
  mpc1:
    cmd: .venv/bin/python -m icmpc notebook mpc1 --out .
    deps: [notebooks/04_mpc1.ipynb, lib/icmpc]
    params: [shared, mpc1]
    outs: [figures/mpc1, recordings/mpc1.rrd, results/mpc1/sets.json, results/mpc1/timing.json, build/notebooks/04_mpc1.ipynb]
    metrics: [results/mpc1/metrics.json]
    plots:
      - results/mpc1/trajectory.csv: {x: t, y: e1}
  mpc2:
    cmd: .venv/bin/python -m icmpc notebook mpc2 --out .
    deps: [notebooks/05_mpc2.ipynb, lib/icmpc]
    params: [shared, mpc2]
    outs: [figures/mpc2, recordings/mpc2.rrd, results/mpc2/sets.json, results/mpc2/timing.json, build/notebooks/05_mpc2.ipynb]
    metrics: [results/mpc2/metrics.json]
    plots:
      - results/mpc2/trajectory.csv: {x: t, y: e1}
  comparison:
    cmd: .venv/bin/python -m icmpc notebook comparison --out .
    deps: [notebooks/06_comparison.ipynb, lib/icmpc]
    params: [shared, comparison]
    outs: [figures/comparison, build/notebooks/06_comparison.ipynb]
    metrics: [results/comparison/metrics.json]
    plots:
      - results/comparison/trajectory.csv: {x: t, y: e1_ic}
  report:
    # the PDF from the deterministic outputs only (no timing.json); compute times come from
    # the committed benchmark results (make bench regenerates them)
    cmd: .venv/bin/python -m icmpc report
    deps:
      - report/report.tex
      - report/sections
      - lib/icmpc/report.py
      - benchmarks/results/control.json
      - figures/nominal_ic
      - figures/robust_ic
      - figures/improved_ic
      - figures/mpc1
      - figures/mpc2
      - figures/comparison
      - results/nominal_ic/metrics.json
      - results/robust_ic/metrics.json
      - results/improved_ic/metrics.json
      - results/mpc1/metrics.json
      - results/mpc2/metrics.json
      - results/comparison/metrics.json
    outs: [report/report.pdf, report/generated]
