"""Criterion benchmarks of two builds side by side, run alternately (A B, B A, ...) so that a
shared machine's load hits both alike; prints per benchmark the best of the N medians of each
build and their ratio B / A.

Build the bench binaries of both trees first, e.g. for the previous main in a detached
worktree and this tree::

    git worktree add --detach /work/wt/base main
    (cd /work/wt/base && cargo bench -p schoenflies --bench sim --bench dynamics --no-run)
    cargo bench -p schoenflies --bench sim --bench dynamics --no-run

then pass the executables cargo printed (``target/release/deps/sim-...``)::

    python benchmarks/criterion_ab.py --a BASE_SIM --b NEW_SIM [--a BASE_DYN --b NEW_DYN] -n 5
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import tempfile

LINE = re.compile(
    r"^(?P<name>\S+)\s*\n?\s*time:\s+\[(?P<lo>[\d.]+) (?P<ulo>\S+) (?P<mid>[\d.]+) (?P<umid>\S+) "
    r"(?P<hi>[\d.]+) (?P<uhi>\S+)\]",
    re.M,
)
UNIT = {"ps": 1e-12, "ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def run(binary: str, seconds: float, filter_: str | None, scratch: str) -> dict[str, float]:
    """Median time [s] of every benchmark (matching ``filter_``) of one criterion executable;
    criterion's own files go to ``scratch``, so an executable may be copied anywhere."""
    out = subprocess.run(
        [
            os.path.abspath(binary),
            "--bench",
            "--warm-up-time",
            "1",
            "--measurement-time",
            str(seconds),
            *([filter_] if filter_ else []),
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=scratch,
        env={**os.environ, "CRITERION_HOME": os.path.join(scratch, "criterion")},
    ).stdout
    return {m["name"]: float(m["mid"]) * UNIT[m["umid"]] for m in LINE.finditer(out)}


def fmt(t: float) -> str:
    for unit, scale in (("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if t >= scale:
            return f"{t / scale:8.3f} {unit}"
    return f"{t / 1e-9:8.3f} ns"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--a", action="append", required=True, help="bench executable, build A")
    ap.add_argument("--b", action="append", required=True, help="bench executable, build B")
    ap.add_argument("-n", type=int, default=3, help="alternating rounds")
    ap.add_argument("--seconds", type=float, default=3.0, help="measurement time per bench")
    ap.add_argument("--filter", help="only the benchmarks whose name matches (criterion's filter)")
    args = ap.parse_args()
    if len(args.a) != len(args.b):
        ap.error("give --a and --b in pairs")
    best: dict[str, dict[str, float]] = {"a": {}, "b": {}}
    loads = []
    with tempfile.TemporaryDirectory() as scratch:
        for k in range(args.n):
            for a, b in zip(args.a, args.b, strict=True):
                # A first in even rounds, B first in odd ones: no order bias.
                order = (("a", a), ("b", b)) if k % 2 == 0 else (("b", b), ("a", a))
                for side, exe in order:
                    for name, t in run(exe, args.seconds, args.filter, scratch).items():
                        best[side][name] = min(best[side].get(name, float("inf")), t)
                    loads.append(os.getloadavg()[0])
    print(
        f"load average (1 min) during the runs: {min(loads):.1f} to {max(loads):.1f} "
        f"on {os.cpu_count()} cores; best of {args.n} criterion medians"
    )
    print(f"{'benchmark':<44}{'A':>12}{'B':>12}{'B / A':>8}")
    for name in best["a"]:
        if name in best["b"]:
            ta, tb = best["a"][name], best["b"][name]
            print(f"{name:<44}{fmt(ta):>12}{fmt(tb):>12}{tb / ta:>8.2f}")


if __name__ == "__main__":
    main()
