#!/usr/bin/env python3
"""Score one BROAD trial with AGOF and plot it.

    python3 examples/python/score_broad.py TRIAL.csv[.gz] [--png OUT.png] [--set KEY=VALUE ...]

Runs marg.Agof (product default, or with --set overrides in the C++ field names) over the
recording, prints BROAD's RMSE (total, heading, inclination), and plots the total error and
the heading of the estimate and the truth over time (matplotlib; shown on screen, or saved
with --png)."""
import argparse

import numpy as np

import marg


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("recording")
    ap.add_argument("--png", help="save the plot here instead of showing it")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="an AgofSettings field, e.g. --set beta=0.1")
    args = ap.parse_args()

    overrides = {}
    for kv in args.set:
        key, _, value = kv.partition("=")
        overrides[key] = value if value in ("simplified", "adaptive") else float(value)

    rec = marg.read_recording(args.recording)
    if rec.truth is None:
        raise SystemExit(f"{args.recording}: no truth columns, nothing to score against")
    out = marg.Agof(**overrides).process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
    score = marg.broad_score(out.quat, rec.truth, rec.counted)
    print(f"{rec.name}: total {score['total']:.2f} deg, heading {score['heading']:.2f} deg, "
          f"inclination {score['inclination']:.2f} deg over {score['n_scored']} samples")

    err = marg.sample_errors(out.quat, rec.truth)
    total = np.where(rec.counted, err["total"], np.nan)

    def heading_deg(q):
        w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        return np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))

    import matplotlib
    if args.png:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(10, 6))
    ax1.plot(rec.t, heading_deg(rec.truth), label="truth", lw=1)
    ax1.plot(rec.t, heading_deg(out.quat.astype(np.float64)), label="AGOF", lw=1)
    ax1.set_ylabel("heading (deg, NWU)")
    ax1.legend(loc="upper right")
    ax2.plot(rec.t, total, lw=1)
    ax2.set_ylabel("total error (deg)")
    ax2.set_xlabel("t (s)")
    fig.suptitle(f"{rec.name}: total RMSE {score['total']:.2f} deg")
    fig.tight_layout()
    if args.png:
        fig.savefig(args.png, dpi=100)
    else:
        plt.show()


if __name__ == "__main__":
    main()
