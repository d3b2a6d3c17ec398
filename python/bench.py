#!/usr/bin/env python3
"""Benchmark (not a test): Python batch throughput against the C++ loop, samples/s.

    python3 python/bench.py [BUILD_DIR] [RECORDING] [REPS]

For each filter: best of REPS passes of marg.X().process(...) over the recording (arrays in,
arrays out, conversion included), against marg-py-ref's C++ loop over the same samples
(marg-eval's run path: the core's update and the quaternion stored), both in this run."""
import os
import sys
import subprocess
import time

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
build = sys.argv[1] if len(sys.argv) > 1 else os.path.join(root, "build", "release")
recording = sys.argv[2] if len(sys.argv) > 2 else os.path.join(root, "tests", "data", "broad_01_first70s.csv.gz")
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 5
sys.path.insert(0, os.path.join(build, "python", "module"))
import marg  # noqa: E402

filters = {
    "agof": lambda: marg.Agof(),
    "agof-fixed": lambda: marg.AgofFixed(),
    "gda": lambda: marg.Gda(marg.GdaSettings.paper()),
    "kf": lambda: marg.Kf(marg.KfSettings.typical_mems()),
    "fqa": lambda: marg.Fqa(marg.FqaSettings.paper()),
}
rec = marg.read_recording(recording)
n = len(rec.t)
print(f"{os.path.basename(recording)}: {n} samples, best of {reps}")
print(f"{'filter':<12}{'python/s':>14}{'c++/s':>14}{'ratio':>8}")
for name, make in filters.items():
    best = 0.0
    for _ in range(reps):
        f = make()
        t0 = time.perf_counter()
        f.process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
        best = max(best, n / (time.perf_counter() - t0))
    ref = subprocess.run([os.path.join(build, "python", "marg-py-ref"), "bench", name, recording, str(reps)],
                         check=True, capture_output=True, text=True).stdout
    cpp = float(ref.strip())
    print(f"{name:<12}{best:>14.0f}{cpp:>14.0f}{best / cpp:>8.2f}")
