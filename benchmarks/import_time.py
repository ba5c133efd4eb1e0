"""Wall time of ``import schoenflies`` in a fresh interpreter (best and median of N), next to
``import numpy`` alone (the floor) and, with ``--other PYTHON``, another installation (e.g.
the previous main's venv) measured alternately in the same run.

Byte-code caching is on (as in an installed wheel) even where ``PYTHONDONTWRITEBYTECODE`` is
set: the caches go to a private ``PYTHONPYCACHEPREFIX`` so no source tree is written to. The
first import of each interpreter (which writes them) is not counted.

    python benchmarks/import_time.py [-n 15] [--other /path/to/venv/bin/python]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

SNIPPET = (
    "import time; t = time.perf_counter(); import {mod}; "
    "print(time.perf_counter() - t); import sys; "
    "print(','.join(m for m in ('scipy', 'matplotlib', 'pandas', 'mujoco') if m in sys.modules))"
)


def once(python: str, mod: str, cache: str) -> tuple[float, str]:
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = cache
    out = subprocess.run(
        [python, "-c", SNIPPET.format(mod=mod)],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    ).stdout.split("\n")
    return float(out[0]), out[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("-n", type=int, default=15, help="imports per interpreter and module")
    ap.add_argument("--other", default=None, help="another python to compare (e.g. main's)")
    args = ap.parse_args()
    pythons = {"this": sys.executable}
    if args.other:
        pythons["other"] = args.other
    with tempfile.TemporaryDirectory() as tmp:
        caches = {k: os.path.join(tmp, k) for k in pythons}
        for k, py in pythons.items():  # write the byte-code caches
            once(py, "schoenflies", caches[k])
        times: dict[tuple[str, str], list[float]] = {}
        heavy: dict[str, str] = {}
        for _ in range(args.n):  # alternate, so that load changes hit every case alike
            for k, py in pythons.items():
                for mod in ("schoenflies", "numpy"):
                    t, loaded = once(py, mod, caches[k])
                    times.setdefault((k, mod), []).append(t)
                    if mod == "schoenflies":
                        heavy[k] = loaded
    load = os.getloadavg()[0]
    print(f"load average (1 min) at the end: {load:.2f} on {os.cpu_count()} cores")
    for (k, mod), ts in times.items():
        extra = f"; also imported: {heavy[k] or 'none of scipy, matplotlib, pandas, mujoco'}"
        print(
            f"{k:>5} ({pythons[k]}): import {mod:<11} best {min(ts) * 1e3:7.1f} ms, "
            f"median {statistics.median(ts) * 1e3:7.1f} ms"
            + (extra if mod == "schoenflies" else "")
        )
    if args.other:
        a, b = min(times[("this", "schoenflies")]), min(times[("other", "schoenflies")])
        print(f"import schoenflies: this / other = {a / b:.2f} (best of {args.n})")


if __name__ == "__main__":
    main()
