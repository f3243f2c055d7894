"""Time and peak memory of the whole tool on vascular mazes of 40 and 300 intersections.

Generates the two mazes with ``cellsynth maze vascular``, then runs ``budget``,
``compile`` (the fields encoding, proved), ``simulate`` with the model and the gate
backend (10^4 cells x 20 loops; the two histories must be identical), ``compare`` and
``chain``, each in a fresh interpreter so that its peak resident memory is its own.
Prints a Markdown table (the one in docs/performance.md) ::

    python benchmarks/large_mazes.py [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MAZES = {
    "vascular-40": ("4", "--branching", "3,3,3,2", "--targets", "C1201"),
    "vascular-300": ("5", "--branching", "3,4,4,5,2", "--targets", "C21341"),
}

# Runs cellsynth's entry point and reports this interpreter's peak resident memory.
_WRAP = ("import resource, sys\nfrom cellsynth.cli import main\ncode = main(sys.argv[1:])\n"
         "print('peak_kb', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr)\n"
         "sys.exit(code)\n")


def run(args: list[str]) -> tuple[float, float]:
    """(seconds, peak MiB) of one cellsynth command; raises if it fails."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _WRAP, *args], capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"cellsynth {' '.join(args)} failed:\n{done.stderr}")
    peak = [line for line in done.stderr.splitlines() if line.startswith("peak_kb")][-1]
    return seconds, int(peak.split()[1]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="keep the outputs here")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="cellsynth-large-"))
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, spec in MAZES.items():
        maze = out / f"{name}.json"
        run(["maze", "vascular", *spec, "--name", name, "-o", str(maze)])
        budget = json.loads(subprocess.run(
            [sys.executable, "-m", "cellsynth", "budget", str(maze), "--format", "json"],
            capture_output=True, text=True, check=True).stdout)
        steps = {
            "budget": ["budget", str(maze)],
            "compile": ["compile", str(maze), "--encoding", "fields", "-o", str(out / name)],
            "simulate model": ["simulate", str(maze), "--backend", "model", "--cells", "10000",
                               "--loops", "20", "--format", "json", "--json",
                               str(out / f"{name}-model.json")],
            "simulate gate": ["simulate", str(maze), "--backend", "gate", "--cells", "10000",
                              "--loops", "20", "--format", "json", "--json",
                              str(out / f"{name}-gate.json")],
            "compare": ["compare", str(maze), "--plot", str(out / f"{name}-rho.png")],
            "chain": ["chain", str(maze), "-o", str(out / f"{name}-chain")],
        }
        measured = {step: run(command) for step, command in steps.items()}
        model, gate = (json.loads((out / f"{name}-{b}.json").read_text())["history"]
                       for b in ("model", "gate"))
        rows.append((name, len(budget["intersections"]), budget["B"], measured,
                     model == gate))
    print("| maze | intersections | B | " + " | ".join(rows[0][3]) + " | model = gate |")
    print("| --- | --: | --: |" + " --: |" * len(rows[0][3]) + " --- |")
    for name, inters, B, measured, same in rows:
        cells = " | ".join(f"{s:.1f} s, {m:.0f} MiB" for s, m in measured.values())
        print(f"| {name} | {inters} | {B} | {cells} | {'identical' if same else 'DIFFER'} |")
    print(f"\nOutputs in {out}")


if __name__ == "__main__":
    main()
