"""A subject's identified tremor: the document of ``processed/tremor/<subject>.json`` (docs/tremor.md).

``subject_tremor(subject, raw_dir, imu_dir, ori_dir, params, source)`` reads the subject's
full-rate joint angles (``pipeline.tremor.angles``: the reference stage's calibration and
decomposition of the fused orientations, or ``*.truth.csv``), checks every recording is long and
fast enough (a DataError naming it otherwise), scales the model's anatomy to the subject's body
(``pipeline.tremor.body``) and identifies the tremor (``pipeline.tremor.identify``; parameters
``tremor``, ``reference``, ``sim.anatomy``, ``sim.body`` of ``params``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pipeline.config import section, typed
from pipeline.errors import ConfigError, DataError
from pipeline.imu.formats import load_subject
from pipeline.imu.reference import ReferenceConfig
from pipeline.tremor.angles import subject_recording_angles
from pipeline.tremor.body import body_matrices
from pipeline.tremor.identify import TooShort, TremorIdentificationConfig, check_recording, identify


def subject_tremor(subject: str, raw_dir: Path, imu_dir: Path, ori_dir: Path, params: dict[str, Any],
                   source: str | Path = "params.yaml") -> tuple[dict[str, Any], int]:
    """(the tremor document, the number of recordings) of ``subject`` (module docstring);
    ``raw_dir``: ``raw/<subject>``; ``imu_dir``, ``ori_dir``: the ingest and fuse outputs."""
    cfg = typed(TremorIdentificationConfig, section(params, "tremor", source), source, "tremor")
    if problems := cfg.problems():
        raise ConfigError(source, "tremor: " + "; ".join(problems))
    ref_cfg = typed(ReferenceConfig, section(params, "reference", source), source, "reference")
    ref_cfg.check(source)
    spec = load_subject(raw_dir)
    kind, recs = subject_recording_angles(subject, raw_dir, imu_dir, ori_dir, ref_cfg, spec.sample_rate_hz)
    for rec, path in recs:
        try:
            check_recording(len(rec.q_deg), rec.rate_hz, cfg)
        except TooShort as exc:
            raise DataError(path, str(exc)) from None
    body = body_matrices(spec, section(params, "sim", source), source)
    return {"subject": subject, "source": kind, **identify([r for r, _ in recs], body, cfg)}, len(recs)
