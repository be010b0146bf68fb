"""ParaDigMa's tremor pipeline on one wrist recording, per 4 s window (bench/wrist.py, part 3).

``windows(t, gyr)`` runs ParaDigMa's documented functions in the order of its tremor tutorial:
``prepare_raw_data`` (units, time), then ``run_tremor_pipeline`` (preprocessing: resampling to
``IMUConfig.resampling_frequency``, which is set to the 100 Hz its classifier was trained at;
feature extraction; detection). Per window: ``start_s``, ``freq_peak_hz`` (ParaDigMa's peak of the
summed per-axis gyro PSD in 1–25 Hz, 0.25 Hz bins), ``tremor_power`` ((deg/s)², ±0.5 Hz around
the 3–7 Hz peak), ``below_tremor_power`` ((deg/s)², 0.5–3 Hz), ``tremor_proba`` (the logistic
regression on the MFCCs), ``tremor_logreg``, ``at_rest`` (below_tremor_power ≤ its movement
threshold) and ``tremor`` (ParaDigMa's ``pred_tremor_checked``: the classifier says tremor, the
peak lies in 3–7 Hz and the arm is at rest). paradigma comes with the project's ``bench`` extra.
"""

from __future__ import annotations

import logging
import tempfile
from importlib.metadata import version as package_version

import numpy as np
import pandas as pd
from paradigma.config import IMUConfig, TremorConfig
from paradigma.constants import TimeUnit
from paradigma.pipelines.tremor_pipeline import run_tremor_pipeline
from paradigma.prepare_data import prepare_raw_data

RESAMPLING_HZ = 100  # the rate ParaDigMa's tremor classifier was developed at


def windows(t: np.ndarray, gyr_rad_s: np.ndarray) -> list[dict]:
    """ParaDigMa's per-window tremor results for gyro ``gyr_rad_s`` [N, 3] (rad/s) at times ``t`` (s)."""
    df = pd.DataFrame({"time": t - t[0], **{f"gyroscope_{a}": gyr_rad_s[:, i] for i, a in enumerate("xyz")}})
    imu_config = IMUConfig()
    imu_config.resampling_frequency = RESAMPLING_HZ
    logger, level = logging.getLogger("paradigma"), logging.getLogger("paradigma").level
    logger.setLevel(logging.ERROR)  # its steps' notes ("differs from expected 100 Hz": it resamples)
    try:
        prepared = prepare_raw_data(df, gyroscope_units="rad/s", time_input_unit=TimeUnit.RELATIVE_S)
        with tempfile.TemporaryDirectory(prefix="paradigma-") as out:
            result = run_tremor_pipeline(prepared, out, imu_config=imu_config, tremor_config=TremorConfig(),
                                         logging_level=logging.ERROR, return_intermediate=["classification"])  # fmt: skip
    finally:
        logger.setLevel(level)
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
    return package_version("paradigma")
