"""The Python package's overhead against the CLI: Fig. 2 at 0.05 s
(40 000 steps at 128×64), the CLI (`biofilm-ib run … --quiet`) and the
Python package (`Simulation(...).run(progress=False)`, and with its
progress bar) alternated round by round in one session, so that the
machine's drift falls on both alike.

    python python/benchmarks/overhead.py [--rounds 8] [--end-s 0.05] [--doc docs/PYTHON_OVERHEAD.md]

What is timed:
- CLI: the `biofilm-ib run` process, start to exit (model build, run, files).
- Python: `Simulation(scenario, out)` plus `sim.run()`, in this process
  (interpreter and imports already up, as in a notebook), without and with
  the progress bar;
- Python process: the same in a fresh `python -c` process, start to exit
  (the interpreter and `import biofilm_ib`, with numpy, counted).
Both write the same files. Each summary.json's loop time (`wall_s`) is
reported beside them. The core's effective clock (the benchmarks' multiply
chain) is read before and after.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import biofilm_ib as bf

ROOT = Path(__file__).resolve().parents[2]


def mhz():
    """The effective clock (MHz) from the benchmarks' multiply chain."""
    return 1000 * bf._core.effective_clock_ghz()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--end-s", type=float, default=0.05)
    ap.add_argument("--doc", type=Path)
    ap.add_argument("--cli", default=os.environ.get("BIOFILM_IB_BIN", str(ROOT / "target/release/biofilm-ib")))
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bf-overhead-"))
    times = {"cli": [], "python": [], "python+bar": [], "python process": []}
    loops = {k: [] for k in times}
    clock = [mhz()]
    started = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    for r in range(a.rounds):
        order = ["cli", "python", "python+bar", "python process"]
        if r % 2:
            order.reverse()
        for kind in order:
            out = tmp / f"{kind}-{r}"
            t0 = time.perf_counter()
            if kind == "cli":
                subprocess.run([a.cli, "run", "fig2-motile-strong", "--end-s", repr(a.end_s),
                                "--out", str(out), "--quiet"], check=True)
            elif kind == "python process":
                code = (
                    "import biofilm_ib as bf; "
                    f"bf.Simulation(bf.Scenario.from_preset('fig2-motile-strong'), out={str(out)!r})"
                    f".run(end_s={a.end_s!r}, progress=False)"
                )
                subprocess.run([sys.executable, "-c", code], check=True)
            else:
                sim = bf.Simulation(bf.Scenario.from_preset("fig2-motile-strong"), out=out)
                sim.run(end_s=a.end_s, progress=(kind == "python+bar"))
            times[kind].append(time.perf_counter() - t0)
            loops[kind].append(json.loads((out / "summary.json").read_text())["wall_s"])
            shutil.rmtree(out)
        print(f"round {r + 1}: " + ", ".join(f"{k} {times[k][-1]:.3f} s" for k in times), file=sys.stderr)
    clock.append(mhz())
    med = {k: statistics.median(v) for k, v in times.items()}
    # the ratio round by round (each round's runs are neighbours in time)
    ratio = {k: statistics.median([p / c for p, c in zip(times[k], times["cli"])]) for k in times}
    lines = [
        "# The Python package's overhead against the CLI",
        "",
        f"Fig. 2 (`fig2-motile-strong`) to t = {a.end_s} s at 128×64 ({round(a.end_s / 1.25e-6)} steps), "
        f"{a.rounds} rounds alternated (order reversed every other round), {started}; effective clock "
        f"{clock[0]:.0f} MHz before, {clock[1]:.0f} MHz after. Written by "
        "`python python/benchmarks/overhead.py --doc docs/PYTHON_OVERHEAD.md`.",
        "",
        "| how | median wall (s) | median ratio to the CLI, round by round | median loop time in summary.json (s) |",
        "|---|---|---|---|",
    ]
    names = {"cli": "`biofilm-ib run … --quiet` (the process)",
             "python": "`Simulation(...).run(progress=False)`",
             "python+bar": "`Simulation(...).run()` with its progress bar",
             "python process": "the same in a fresh `python -c` process (interpreter and imports counted)"}
    for k in times:
        lines.append(f"| {names[k]} | {med[k]:.3f} | {ratio[k]:.4f} | {statistics.median(loops[k]):.3f} |")
    lines += [
        "",
        "All rounds (s): " + "; ".join(f"{k}: " + ", ".join(f"{t:.3f}" for t in v) for k, v in times.items()),
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if a.doc:
        a.doc.write_text(text)
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
