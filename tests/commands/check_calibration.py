#!/usr/bin/env python3
"""Checks of e2e_calibration.sh: the node's replies against the chip errors it was given."""
import sys

HARD = (25.0, -40.0, 15.0)
A = ((1.08, 0.05, -0.04), (0.05, 0.92, 0.03), (-0.04, 0.03, 1.05))  # soft_iron as given, symmetric
GYRO_DPS = (8.0, -7.0, 6.0)
ACC_OFF = (0.3, -0.3, 0.3)

failures = []


def check(ok, what):
    print(("ok:   " if ok else "FAIL: ") + what)
    if not ok:
        failures.append(what)


def replies(path):
    out = {}
    for line in open(path):
        parts = line.split()
        # "<seconds> ok|nack <id> ..."
        out[int(parts[2])] = (parts[1], parts[3:])
    return out


def fields(words):
    return {k: v for k, _, v in (w.partition("=") for w in words if "=" in w)}


def vec(s):
    return [float(x) for x in s.split(",")]


guided_path, half_path, cal_score, uncal_score, clean_score = sys.argv[1:6]
g = replies(guided_path)
# Request ids are the script's line numbers (comment on line 1).
GYRO, ACC_STOP, MAG_STOP, STORE, INFO = 2, 5, 9, 10, 11
for rid, name in ((GYRO, "cal gyro"), (ACC_STOP, "cal acc stop"), (MAG_STOP, "cal mag stop"), (STORE, "cal store"),
                  (INFO, "info")):
    check(rid in g and g[rid][0] == "ok", f"{name} acknowledged: {' '.join(g.get(rid, ('?', []))[1])}")
if failures:
    sys.exit(1)

bias = vec(fields(g[GYRO][1])["bias_dps"])
err = max(abs(b - t) for b, t in zip(bias, GYRO_DPS))
check(err <= 0.05, f"gyro bias {bias} °/s within 0.05 °/s of {GYRO_DPS} (error {err:.4f})")

off = vec(fields(g[ACC_STOP][1])["offset_m_s2"])
err = max(abs(o - t) for o, t in zip(off, ACC_OFF))
check(err <= 0.02, f"accelerometer offset {off} m/s² within 0.02 of {ACC_OFF} (error {err:.4f})")

f = fields(g[MAG_STOP][1])
hard = vec(f["hard_uT"])
err = max(abs(h - t) for h, t in zip(hard, HARD))
check(err <= 0.5, f"hard iron {hard} µT within 0.5 µT of {HARD} (error {err:.3f})")
s = vec(f["soft"])
S = [s[0:3], s[3:6], s[6:9]]
# S undoes A up to a scale (det S = 1): S·A = c·I within 1 %.
M = [[sum(S[i][k] * A[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
c = (M[0][0] + M[1][1] + M[2][2]) / 3.0
err = max(abs(M[i][j] / c - (1.0 if i == j else 0.0)) for i in range(3) for j in range(3))
check(err <= 0.01, f"soft iron: S·A = c·I within 1 % (largest deviation {100 * err:.3f} %)")
check(fields(g[INFO][1]).get("cal") == "stored", "info after cal store: cal=stored")


def heading(path):
    cols = open(path).read().strip().split(",")
    return float(cols[3])  # mean,estimate,total,heading,...


hc, hu, h0 = heading(cal_score), heading(uncal_score), heading(clean_score)
print(f"heading RMSE: error-free chips {h0:.4f}°, chip errors calibrated {hc:.4f}°, uncalibrated {hu:.4f}°")
check(abs(hc - h0) <= 0.3, f"calibrated heading within 0.3° of error-free chips (difference {hc - h0:+.4f}°)")

h = replies(half_path)
stop = h.get(3)
check(stop is not None and stop[0] == "nack" and stop[1][:1] == ["failed"] and "under-covered" in " ".join(stop[1])
      and "missing" in " ".join(stop[1]),
      f"half tumble refused naming what is missing: {' '.join(stop[1]) if stop else '(no reply)'}")
sys.exit(1 if failures else 0)
