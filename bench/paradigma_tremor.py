"""ParaDigMa's tremor pipeline on one wrist recording, per 4 s window, as JSON.

    python bench/paradigma_tremor.py IN.npz OUT.json

Runs in-process (``windows(t, gyr, rate)``) or as a subprocess in a separate virtual environment
(``paradigma`` 1.1.2 pins pandas<3, which the project does not): this file imports only numpy,
pandas and paradigma, never the project. ``IN.npz`` holds ``t`` (s), ``gyr`` [N, 3] (rad/s, the
sensor frame) and ``rate_hz``; ``OUT.json`` is ``{"paradigma": version, "windows": [...]}`` with, per
window, ``start_s``, ``freq_peak_hz`` (ParaDigMa's peak of the summed per-axis gyro PSD in 1–25 Hz,
0.25 Hz bins), ``tremor_power`` ((deg/s)², ±0.5 Hz around the 3–7 Hz peak), ``below_tremor_power``
((deg/s)², 0.5–3 Hz), ``tremor_proba`` (the logistic regression on the MFCCs), ``tremor_logreg``,
``at_rest`` (below_tremor_power ≤ its movement threshold) and ``tremor`` (ParaDigMa's
``pred_tremor_checked``: the classifier says tremor, the peak lies in 3–7 Hz and the arm is at rest).

ParaDigMa's documented functions, in the order of its tremor tutorial: ``prepare_raw_data`` (units,
time), then ``run_tremor_pipeline`` (preprocessing: resampling to ``IMUConfig.resampling_frequency``,
which is set to the 100 Hz its classifier was trained at; feature extraction; detection).
"""

from __future__ import annotations

import json
import logging
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

RESAMPLING_HZ = 100  # the rate ParaDigMa's tremor classifier was developed at


def windows(t: np.ndarray, gyr_rad_s: np.ndarray) -> list[dict]:
    """ParaDigMa's per-window tremor results for gyro ``gyr_rad_s`` [N, 3] (rad/s) at times ``t`` (s)."""
    from paradigma.config import IMUConfig, TremorConfig
    from paradigma.constants import TimeUnit
    from paradigma.pipelines.tremor_pipeline import run_tremor_pipeline
    from paradigma.prepare_data import prepare_raw_data

    df = pd.DataFrame({"time": t - t[0], **{f"gyroscope_{a}": gyr_rad_s[:, i] for i, a in enumerate("xyz")}})
    prepared = prepare_raw_data(df, gyroscope_units="rad/s", time_input_unit=TimeUnit.RELATIVE_S)
    imu_config = IMUConfig()
    imu_config.resampling_frequency = RESAMPLING_HZ
    with tempfile.TemporaryDirectory(prefix="paradigma-") as out:
        result = run_tremor_pipeline(prepared, out, imu_config=imu_config, tremor_config=TremorConfig(),
                                     logging_level=logging.WARNING, return_intermediate=["classification"])  # fmt: skip
    if result.get("_error"):
        raise RuntimeError(f"ParaDigMa's tremor pipeline failed: {result['_error']}")
    c = result["classification"]
    return [
        {
            "start_s": round(float(r.time), 4),
            "freq_peak_hz": float(r.freq_peak),
            "tremor_power": float(r.tremor_power),
            "below_tremor_power": float(r.below_tremor_power),
            "tremor_proba": float(r.pred_tremor_proba),
            "tremor_logreg": bool(r.pred_tremor_logreg),
            "at_rest": bool(r.pred_arm_at_rest),
            "tremor": bool(r.pred_tremor_checked),
        }
        for r in c.itertuples()
    ]


def version() -> str:
    from importlib.metadata import version as v

    return v("paradigma")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    src, dst = Path(args[0]), Path(args[1])
    with np.load(src) as z:
        t, gyr = np.asarray(z["t"], float), np.asarray(z["gyr"], float)
    doc = {"paradigma": version(), "windows": windows(t, gyr)}
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(dst)
    return 0


if __name__ == "__main__":
    sys.exit(main())
