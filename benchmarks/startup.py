"""CPU time a command costs before it does its work: the command line's start.

Run: ``python benchmarks/startup.py [--repeats N]``. Runs each command in a fresh
interpreter (the way a user runs it), ``--repeats`` times, and prints the least CPU time
(user + system) of its runs beside the target of 0.3 s, and beside the floor of this machine:
an interpreter that only imports networkx, which every command that reads a maze needs.
Printed, never asserted: timings belong here, not in the test suite.
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys

TARGET = 0.3

#: (what, the arguments to ``python``): the commands the target names, then the floor.
COMMANDS = (
    ("cellsynth --version", ["-m", "cellsynth", "--version"]),
    ("cellsynth --help", ["-m", "cellsynth", "--help"]),
    ("cellsynth simulate --help", ["-m", "cellsynth", "simulate", "--help"]),
    ("cellsynth budget circulatory", ["-m", "cellsynth", "budget", "circulatory"]),
    ("error: a mistyped command", ["-m", "cellsynth", "simulat"]),
    ("error: an unknown maze", ["-m", "cellsynth", "budget", "no-such-maze"]),
    ("error: a bad option value", ["-m", "cellsynth", "simulate", "circulatory", "--cells",
                                   "many"]),
    ("floor: import networkx", ["-c", "import networkx"]),
    ("floor: python itself", ["-c", "pass"]),
)


def cpu_seconds(args: list[str]) -> float:
    """User + system CPU seconds of one run of ``python args`` (its exit status ignored:
    the errors are meant)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, *args], capture_output=True, check=False)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each command")
    args = parser.parse_args()
    print(f"| command | CPU s (least of {args.repeats}) | of the {TARGET} s target |")
    print("| :-- | --: | --: |")
    for what, command in COMMANDS:
        best = min(cpu_seconds(command) for _ in range(args.repeats))
        print(f"| {what} | {best:.3f} | {best / TARGET:.0%} |")


if __name__ == "__main__":
    main()
