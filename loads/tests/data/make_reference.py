#!/usr/bin/env python3
"""Reference outputs of scipy.signal.welch and pywt.cwt for krossa-loads' tests.

Run from anywhere:  python3 loads/tests/data/make_reference.py
Needs numpy, scipy and PyWavelets (pip install numpy scipy PyWavelets).
Writes welch_reference.json and cwt_pywt_reference.json next to this script. The inputs are rounded to 10 significant digits and
written as text, so Rust reads exactly the values scipy saw.

Signals (seeded, so the file is reproducible):
  long  - 4999 samples (odd length) at 500 Hz: mean 3.5, a 4.83 Hz sine of
          amplitude 2, a 61 Hz sine, and Gaussian noise of sigma 0.7.
  short - 700 samples, shorter than nperseg 2048 (scipy clips nperseg to 700).

Scalogram: pywt.cwt with 'cmor1.5-1.0' of a two-tone signal
2 cos(2 pi 4.83 t) + sin(2 pi 17 t), 12 s at 500 Hz (regenerated in Rust from
this formula), at scales s = C/(f dt) samples. pywt normalises by 1/sqrt(s)
(an L2-like convention) and discretises the wavelet through its integral, so
the file stores |coef|/sqrt(s), which is krossa's L1 magnitude up to pywt's
discretisation error (< 0.5 % where the response is not tiny).
"""

import json
import os
import sys
import warnings

import numpy as np
import pywt
import scipy
import scipy.signal

FS_HZ = 500.0


def rounded(x):
    return [float(f"{v:.10g}") for v in x]


def make_signal(n, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS_HZ
    x = (3.5 + 2.0 * np.sin(2 * np.pi * 4.83 * t + 0.3)
         + 0.5 * np.sin(2 * np.pi * 61.0 * t)
         + 0.7 * rng.standard_normal(n))
    return rounded(x)


def main():
    signals = {"long": make_signal(4999, 20261215), "short": make_signal(700, 7)}
    cases = [
        # name, signal, nperseg, noverlap (None = default), scaling
        ("long_256_default_density", "long", 256, None, "density"),
        ("long_256_200_spectrum", "long", 256, 200, "spectrum"),
        ("long_256_0_density", "long", 256, 0, "density"),
        ("long_2048_default_density", "long", 2048, None, "density"),
        ("long_2048_1500_spectrum", "long", 2048, 1500, "spectrum"),
        ("long_255_100_density", "long", 255, 100, "density"),
        ("short_2048_default_density", "short", 2048, None, "density"),
        ("short_2048_default_spectrum", "short", 2048, None, "spectrum"),
    ]
    out_cases = []
    for name, sig, nperseg, noverlap, scaling in cases:
        x = np.asarray(signals[sig])
        with warnings.catch_warnings():
            # nperseg > len(x) warns and clips: that is the behaviour pinned.
            warnings.simplefilter("ignore", UserWarning)
            f, p = scipy.signal.welch(
                x, fs=FS_HZ, window="hann", nperseg=nperseg, noverlap=noverlap,
                detrend="constant", return_onesided=True, scaling=scaling)
        out_cases.append({
            "name": name,
            "signal": sig,
            "fs_hz": FS_HZ,
            "nperseg": nperseg,
            "noverlap": noverlap,
            "scaling": scaling,
            "frequency_hz": [float(v) for v in f],
            "value": [float(v) for v in p],
        })
    doc = {
        "generator": "loads/tests/data/make_reference.py",
        "scipy": scipy.__version__,
        "numpy": np.__version__,
        "signals": signals,
        "cases": out_cases,
    }
    write_json("welch_reference.json", doc)
    write_cwt_reference()


def write_cwt_reference():
    dt_s = 1.0 / FS_HZ
    n = 6000
    t = np.arange(n) * dt_s
    x = 2.0 * np.cos(2 * np.pi * 4.83 * t) + np.sin(2 * np.pi * 17.0 * t)
    bandwidth, center = 1.5, 1.0
    frequencies_hz = [3.0, 4.0, 4.83, 6.0, 12.0, 15.0, 17.0, 20.0]
    scales = [center / (f * dt_s) for f in frequencies_hz]
    coef, f_pywt = pywt.cwt(x, scales, f"cmor{bandwidth}-{center}",
                            sampling_period=dt_s, method="fft")
    assert np.allclose(f_pywt, frequencies_hz, rtol=1e-12)
    indices = list(range(n // 4, 3 * n // 4, 50))
    magnitude = [[float(abs(coef[i][j]) / np.sqrt(scales[i])) for j in indices]
                 for i in range(len(frequencies_hz))]
    doc = {
        "generator": "loads/tests/data/make_reference.py",
        "pywt": pywt.__version__,
        "signal": "2 cos(2 pi 4.83 t) + sin(2 pi 17 t), t = j / 500, j = 0..5999",
        "dt_s": dt_s,
        "samples": n,
        "bandwidth": bandwidth,
        "center": center,
        "frequencies_hz": frequencies_hz,
        "sample_indices": indices,
        "magnitude_over_sqrt_scale": magnitude,
    }
    write_json("cwt_pywt_reference.json", doc)


def write_json(name, doc):
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), name)
    with open(path, "w") as fh:
        json.dump(doc, fh, separators=(",", ":"))
        fh.write("\n")
    print(f"wrote {path}", file=sys.stderr)


if __name__ == "__main__":
    main()
