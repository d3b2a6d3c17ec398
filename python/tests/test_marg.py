"""Tests of the Python module `marg` (ctest label `python`).

The C++ side of each comparison is marg-py-ref, which runs marg-eval's own code
(marg_eval::load_trial, run_filter, score_estimates) over the bundled recording."""
import os
import subprocess
import sys

import numpy as np
import pytest

import marg

DATA = os.environ.get("MARG_TEST_DATA_DIR", os.path.join(os.path.dirname(__file__), "../../tests/data"))
RECORDING = os.path.join(DATA, "broad_01_first70s.csv.gz")
REF = os.environ.get("MARG_PY_REF")
MARG_EVAL = os.environ.get("MARG_EVAL")

# marg-eval's filter name → the Python filter with the same preset.
FILTERS = {
    "agof": lambda: marg.Agof(),
    "agof-paper": lambda: marg.Agof(marg.AgofSettings.paper()),
    "agof-fixed": lambda: marg.AgofFixed(),
    "gda": lambda: marg.Gda(marg.GdaSettings.paper()),
    "gda-xio": lambda: marg.Gda(marg.GdaSettings.xio()),
    "kf": lambda: marg.Kf(marg.KfSettings.typical_mems()),
    "fqa": lambda: marg.Fqa(marg.FqaSettings.paper()),
}


@pytest.fixture(scope="module")
def rec():
    return marg.read_recording(RECORDING)


def cpp_reference(name, tmp_path):
    if not REF:
        pytest.skip("MARG_PY_REF not set (run through ctest)")
    out = tmp_path / f"{name}.f64"
    subprocess.run([REF, "est", name, RECORDING, str(out)], check=True)
    raw = np.fromfile(out, dtype="<f8")
    return raw[:-7].reshape(-1, 4), raw[-7:]


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_equal_to_cpp_bit_for_bit(name, rec, tmp_path):
    est_cpp, score_cpp = cpp_reference(name, tmp_path)
    out = FILTERS[name]().process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
    est_py = out.quat.astype(np.float64)  # the tools cast the core's float quaternion to double
    assert est_py.shape == est_cpp.shape
    assert np.array_equal(est_py, est_cpp, equal_nan=True)
    s = marg.broad_score(out.quat, rec.truth, rec.counted)
    got = [s["total"], s["heading"], s["inclination"], s["roll"], s["pitch"], s["yaw"], s["n_scored"]]
    assert got == list(score_cpp)  # exact doubles


def test_score_matches_marg_eval_output(rec):
    if not MARG_EVAL:
        pytest.skip("MARG_EVAL not set (run through ctest)")
    text = subprocess.run([MARG_EVAL, "--filter", "agof", "--csv", "--no-progress", RECORDING],
                          check=True, capture_output=True, text=True).stdout
    lines = [l for l in text.splitlines() if l and not l.startswith("#")]
    header = lines[0].split(",")
    row = dict(zip(header, lines[1].split(",")))
    out = marg.Agof().process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
    s = marg.broad_score(out.quat, rec.truth, rec.counted)
    for key in ("total", "heading", "inclination"):
        col = next(h for h in header if h.startswith(key))
        printed = row[col]
        decimals = len(printed.split(".")[1]) if "." in printed else 0
        assert f"{s[key]:.{decimals}f}" == printed, (key, s[key], printed)


def test_chunked_equals_one_call(rec):
    whole = marg.Agof().process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
    f = marg.Agof()
    half = len(rec.t) // 2
    a = f.process(rec.t[:half], rec.gyr[:half], rec.acc[:half], rec.mag[:half], rec.mag_new[:half])
    b = f.process(rec.t[half:], rec.gyr[half:], rec.acc[half:], rec.mag[half:], rec.mag_new[half:])
    assert np.array_equal(np.vstack([a.quat, b.quat]), whole.quat, equal_nan=True)
    f.reset()
    again = f.process(rec.t, rec.gyr, rec.acc, rec.mag, rec.mag_new)
    assert np.array_equal(again.quat, whole.quat, equal_nan=True)


@pytest.mark.parametrize("name", sorted(FILTERS))
def test_shapes_and_dtypes(name, rec):
    n = 500
    out = FILTERS[name]().process(rec.t[:n], rec.gyr[:n], rec.acc[:n], rec.mag[:n])
    assert out.quat.shape == (n, 4) and out.quat.dtype == np.float32
    assert out.status.shape == (n,) and out.status.dtype == np.uint8
    assert out.flags.shape == (n,) and out.flags.dtype == np.uint16
    if name == "fqa":
        assert out.bias is None
    else:
        assert out.bias.shape == (n, 3) and out.bias.dtype == np.float32
    assert out.status[0] == int(marg.UpdateStatus.Initialised)
    ok = out.status <= int(marg.UpdateStatus.Initialised)
    assert np.allclose(np.linalg.norm(out.quat[ok], axis=1), 1.0, atol=1e-5)


def test_float32_inputs_are_accepted(rec):
    n = 200
    a = marg.Agof().process(rec.t[:n], rec.gyr[:n].astype(np.float32), rec.acc[:n], rec.mag[:n])
    assert a.quat.shape == (n, 4)


def test_recording_arrays(rec):
    n = len(rec.t)
    assert rec.gyr.shape == rec.acc.shape == rec.mag.shape == (n, 3)
    assert rec.truth.shape == (n, 4) and rec.truth.dtype == np.float64
    assert rec.counted.dtype == np.bool_ and rec.counted.sum() > 0
    assert rec.name == "broad_01_first70s"


def test_malformed_recording_names_file_and_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z\n"
                 "0,0,0,0,0,0,9.8,20,0,-40\n"
                 "0.01,0,0,x,0,0,9.8,20,0,-40\n")
    with pytest.raises(ValueError, match=r"bad\.csv:3:"):
        marg.read_recording(str(p))
    with pytest.raises(OSError):
        marg.read_recording(str(tmp_path / "missing.csv"))


@pytest.mark.parametrize("kwargs, message", [
    ({"beta": -1.0}, r"beta: must be a finite number >= 0"),
    ({"beta": float("nan")}, r"beta: must be a finite number >= 0"),
    ({"max_dt_s": 0.0}, r"max_dt_s: must be a finite number > 0"),
    ({"beta": "fast"}, r"beta: expected a finite number"),
    ({"fusion": "clever"}, r"fusion: expected one of 'simplified', 'adaptive'"),
    ({"tangent_step": 2}, r"tangent_step: expected True or False"),
    ({"betta": 1.0}, r"unknown setting 'betta' \(valid: .*beta"),
    ({"beta": 1e300}, r"does not fit a float"),
])
def test_bad_settings_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        marg.AgofSettings(**kwargs)
    with pytest.raises(ValueError, match=message):
        marg.Agof(**kwargs)


def test_settings_attributes_checked_and_cpp_names():
    s = marg.AgofSettings.paper()
    s.beta = 0.5
    assert s.beta == 0.5
    with pytest.raises(ValueError, match="zeta"):
        s.zeta = -1
    assert "rest_gyro_rad_s" in marg.AgofSettings.keys
    assert marg.Agof(s, zeta=0.01).settings.zeta == pytest.approx(0.01)
    with pytest.raises(ValueError, match="gyro_noise_rad_s_sqrt_hz"):
        marg.Kf(gyro_noise_rad_s_sqrt_hz=0)
    with pytest.raises(ValueError, match="field: expected one of 'paper', 'xio'"):
        marg.Gda(field="nope")
    with pytest.raises(ValueError, match="singularity_margin_rad"):
        marg.Fqa(singularity_margin_rad=-0.1)


def test_fixed_core_refuses_what_it_does_not_implement():
    with pytest.raises(ValueError, match="fusion='adaptive'"):
        marg.AgofFixed(fusion="adaptive")
    with pytest.raises(ValueError, match="mag_lp_tau_s > 0"):
        marg.AgofFixed(mag_lp_tau_s=0.5)
    with pytest.raises(ValueError, match="outside the fixed-point formats"):
        marg.AgofFixed(max_dt_s=2.0)


def test_bad_arrays_raise_value_error(rec):
    f = marg.Agof()
    n = 10
    with pytest.raises(ValueError, match=r"gyr must have shape \(N, 3\)"):
        f.process(rec.t[:n], rec.gyr[:n - 1], rec.acc[:n], rec.mag[:n])
    with pytest.raises(ValueError, match=r"t must have shape \(N,\)"):
        f.process(rec.gyr[:n], rec.gyr[:n], rec.acc[:n], rec.mag[:n])
    with pytest.raises(ValueError, match=r"mag_new must have shape"):
        f.process(rec.t[:n], rec.gyr[:n], rec.acc[:n], rec.mag[:n], np.zeros(3))
    t = rec.t[:n].copy()
    t[4] = np.nan
    with pytest.raises(ValueError, match=r"t\[4\] is not finite"):
        f.process(t, rec.gyr[:n], rec.acc[:n], rec.mag[:n])
    with pytest.raises(ValueError, match=r"est must have shape \(N, 4\)"):
        marg.broad_score(np.zeros((n, 3)), rec.truth[:n])
    with pytest.raises(ValueError, match=r"truth must have shape \(N, 4\) with N = 10"):
        marg.broad_score(np.zeros((n, 4)), rec.truth[:n + 1])


def test_example_script_scores_and_plots(tmp_path):
    examples = os.environ.get("MARG_PY_EXAMPLES")
    if not examples:
        pytest.skip("MARG_PY_EXAMPLES not set (run through ctest)")
    pytest.importorskip("matplotlib")
    png = tmp_path / "trial.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, os.path.join(examples, "score_broad.py"), RECORDING, "--png", str(png)],
                         check=True, capture_output=True, text=True, env=env).stdout
    assert "total" in out and png.stat().st_size > 0
